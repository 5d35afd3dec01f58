"""The simulated pads as a serial device: sim contacts -> int16 counts -> ``vt1`` frames on a real pty.

:class:`TactileSampler` reads the current contacts (:mod:`vt_sim.contacts`) and turns them into
counts (:mod:`vt_sim.response`). :class:`PtyTactileLink` writes each sample as one ``vt1`` frame
to a pseudo-terminal made by the sensor driver's own :class:`~vt_sensor_driver.fake_device.FakeDevice`
(its pty and stable-symlink machinery; the fake's signal-model thread is never started: the
physics is the sample clock), so the real ``DriverNode`` reads, checks, stamps and normalizes the
sim's readings exactly as it would a pad's. ``device_time_us`` is the sim clock by default, so the
driver's clock-offset estimate maps each sample back to the sim instant it was computed at; the sim
node passes its own device clock instead (the node clock since start, which keeps running when
physics backlog is dropped, as a real pad's oscillator would).

Frames are encoded by :func:`vt_sensor_driver.protocols.vt1.encode_frame` (the single ``vt1``
encoder of the workspace) behind :func:`encode_sample`.

Example::

    sampler = TactileSampler(sim)
    with PtyTactileLink(pads=2, taxels=9, link='/tmp/vt_sim_pads') as link:
        link.send(sampler.sample())       # a DriverNode with port=/tmp/vt_sim_pads reads it
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from vt_sensor_driver.fake_device import FakeDevice
from vt_sensor_driver.protocols.vt1 import encode_frame, frame_size
from vt_sim.contacts import ContactExtractor
from vt_sim.model import SimRig
from vt_sim.response import MagneticResponse, ResponseConfig

_LOG = logging.getLogger('vt_sim.tactile')


@dataclasses.dataclass(frozen=True)
class TactileSample:
    """One reading of both pads.

    :param sim_time_s: the sim instant the contacts were read at, seconds.
    :param forces: ``(P, N, 3)`` kernel-weighted force on the object, newtons, pad axes.
    :param counts: ``(P, N, 3)`` int16 magnetometer counts, chip axes (what goes on the wire).
    :param saturated: a channel hit the int16 limit (the frame's flags bit 1).
    """

    sim_time_s: float
    forces: np.ndarray
    counts: np.ndarray
    saturated: bool


class TactileSampler:
    """Contacts -> counts for every pad of ``sim``.

    :param sim: the simulated rig.
    :param response: gains, resting field, noise and chip scale of the simulated pads.
    :param sigma: contact kernel width, metres (default: the taxel pitch).
    """

    def __init__(self, sim: SimRig, response: ResponseConfig | None = None, sigma: float | None = None) -> None:
        self.sim = sim
        self.extractor = ContactExtractor(sim, sigma)
        self.response = MagneticResponse(sim.rig.sensor.pads, sim.rig.sensor.taxels_per_pad, response)

    def sample(self, noise: bool = True) -> TactileSample:
        forces = self.extractor.readings()
        counts, saturated = self.response.counts(forces, noise)
        return TactileSample(self.sim.time, forces, counts, saturated)


def device_time_us(sim_time_s: float) -> int:
    """The sim clock as the ``vt1`` device clock: microseconds, wrapped to uint32."""
    return int(round(sim_time_s * 1e6)) % 2**32


def encode_sample(sample: TactileSample, seq: int, device_time_s: float | None = None) -> bytes:
    """One ``vt1`` frame for ``sample`` (saturated flag as measured).

    :param device_time_s: the device clock of the frame, seconds (default: the sample's sim time).
    """
    clock = sample.sim_time_s if device_time_s is None else device_time_s
    return encode_frame(sample.counts, seq, device_time_us(clock), saturated=sample.saturated)


class PtyTactileLink:
    """A pty that carries the sim's samples as ``vt1`` frames (see the module docstring).

    :param pads: pad count ``P`` (the driver's ``pads``).
    :param taxels: taxels per pad ``N`` (the driver's ``taxels_per_pad``).
    :param link: a stable symlink to the pty's slave, for the driver's ``port``; ``None``: use
        :attr:`path` (the ``/dev/pts/N`` name).
    """

    def __init__(self, pads: int, taxels: int, link: str | None = None) -> None:
        self.pads, self.taxels = pads, taxels
        self.device = FakeDevice('vt1', pads=pads, taxels=taxels, link=link or None, keep_ledger=False)
        self.frame_bytes = frame_size(pads, taxels)
        self.seq = 0
        #: frames written whole / frames the pty did not take whole (nobody reading: a full buffer).
        self.frames_sent = 0
        self.frames_short = 0

    @property
    def path(self) -> str:
        """What the driver opens: the link, or the slave device if there is no link."""
        return self.device.path

    def open(self) -> str:
        """Create the pty (and its link); return :attr:`path`."""
        return self.device.open()

    def send(self, sample: TactileSample, device_time_s: float | None = None) -> bool:
        """Write one frame now; ``False`` when the pty took less than the whole frame.

        :param device_time_s: the frame's device clock, seconds (default: the sample's sim time).

        A pty nobody reads fills up (about 4 KB on Linux) and then drops bytes, as a UART FIFO
        does; the driver resynchronises on the next sync and counts the loss, so a short write is
        only counted here, never retried.
        """
        frame = encode_sample(sample, self.seq, device_time_s)
        self.seq = (self.seq + 1) % 2**32
        written = self.device.write_raw(frame)
        if written < len(frame):
            self.frames_short += 1
            _LOG.debug('pty took %d of %d bytes (no reader?)', written, len(frame))
            return False
        self.frames_sent += 1
        return True

    def close(self) -> None:
        """Close the pty and remove the link (the driver sees the device vanish)."""
        self.device.stop()

    def __enter__(self) -> PtyTactileLink:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
