"""A fake tactile board on a real pseudo-terminal, with the faults real links have.

:class:`FakeDevice` creates a pty (``os.openpty``), optionally a stable symlink to its slave
(like udev's ``/dev/serial/by-id`` links, so a driver can follow it across reconnects), and
streams ``vt1``, ``csv`` or ``anyskin`` samples from a sample source at a fixed rate, stamping
``device_time_us`` from its own clock (optionally running ``clock_drift_ppm`` fast or slow).
:class:`Faults` injects what a noisy UART, a loose cable or a brown-out produce: bursts of
garbage between frames, single bit flips, dropped bytes, truncated frames, and a disconnect
(the pty is closed and a new one opened later) every so often.

Every frame is recorded in :attr:`FakeDevice.ledger` with its fault, its sampling instant and
its write time (``time.monotonic_ns()``), so a test knows exactly which samples a correct
driver must publish and which it must not, and a benchmark knows each byte's send time.

Example (the CLI wraps this: ``vt-sensor fake-device --link /tmp/vt_fake --rate 50``)::

    with FakeDevice('vt1', pads=2, taxels=9, rate_hz=50, link='/tmp/vt_fake') as device:
        device.start()   # a driver now reads /tmp/vt_fake
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import select
import threading
import time
import tty

import numpy as np

from vt_msgs_py.errors import VtError
from vt_sensor_driver.faults import Faults
from vt_sensor_driver.protocols.anyskin import encode_sample
from vt_sensor_driver.protocols.csv_text import encode_line
from vt_sensor_driver.protocols.vt1 import encode_frame
from vt_sensor_driver.signal_model import SampleSource, SignalModel

_LOG = logging.getLogger('vt_sensor_driver.fake_device')
_CORRUPTING = ('bit_flip', 'drop_bytes', 'truncate')


@dataclasses.dataclass
class FrameRecord:
    """What the fake did with one sample.

    :param fault: ``''`` (sent intact), ``'bit_flip'``, ``'drop_bytes'``, ``'truncate'``,
        ``'disconnected'`` (no pty open) or ``'overflow'`` (the pty buffer was full: nobody read).
    :param detail: fault position: ``(byte, bit)`` for a flip, the dropped byte indices, or the
        number of bytes sent of a truncated frame.
    :param garbage: the random bytes written just before this frame.
    :param sample_ns: ``time.monotonic_ns()`` at the sampling instant (the instant ``device_time_us``
        stands for), i.e. what an ideal stamp would be.
    :param write_ns: ``time.monotonic_ns()`` just before the frame's bytes were written.
    """

    seq: int
    device_time_us: int
    readings: np.ndarray
    sample_ns: int
    write_ns: int = 0
    fault: str = ''
    detail: tuple[int, ...] = ()
    garbage: bytes = b''

    @property
    def garbage_before(self) -> int:
        """How many noise bytes preceded this frame."""
        return len(self.garbage)


class FakeDevice:
    """Streams one protocol over a pty (see the module docstring).

    :param protocol: ``vt1``, ``csv`` or ``anyskin``.
    :param pads: pad count ``P``.
    :param taxels: taxels per pad ``N``.
    :param rate_hz: samples per second.
    :param source: sample source (default :meth:`SignalModel.demo`).
    :param faults: fault injection.
    :param seed: random seed of the fault injection.
    :param link: keep a symlink here pointing at the current pty (replaced atomically).
    :param keep_ledger: record every frame (tests, benchmarks); off for long CLI runs.
    :param start_seq: first sequence number (e.g. near 2**32 to test the wrap).
    :param start_device_time_us: first device time (e.g. near 2**32 to test the wrap).
    :param time_valid: send ``vt1`` frames with flags bit 0 set.
    :param write_timeout_s: how long a write waits for a reader that fell behind, seconds.
    :param ideal_clock: ``device_time_us`` advances by exactly one period per frame instead of
        following the host clock, so the bytes on the wire depend on the seed alone. For fault
        tests: a CRC-16 accepts one corrupted frame in 65536 by chance (an inherent limit of
        the vt1 framing), and with the same bytes every run such a collision is either always
        there or never, instead of failing one run in a few hundred.
    """

    def __init__(self, protocol: str = 'vt1', pads: int = 2, taxels: int = 9, rate_hz: float = 50.0,
                 source: SampleSource | None = None, faults: Faults | None = None, seed: int = 0,
                 link: str | None = None, keep_ledger: bool = True, start_seq: int = 0,
                 start_device_time_us: int = 0, time_valid: bool = True, write_timeout_s: float = 0.2,
                 ideal_clock: bool = False) -> None:
        if protocol not in ('vt1', 'csv', 'anyskin'):
            raise ValueError(f'protocol must be vt1, csv or anyskin, got {protocol!r}')
        if not rate_hz > 0:
            raise ValueError(f'rate_hz must be positive, got {rate_hz}')
        self.protocol, self.pads, self.taxels, self.rate_hz = protocol, pads, taxels, rate_hz
        self.source = source or SignalModel.demo(pads, taxels, seed=seed)
        self.faults = faults or Faults()
        self.link, self.keep_ledger, self.time_valid = link, keep_ledger, time_valid
        self.ideal_clock, self.write_timeout_s = ideal_clock, write_timeout_s
        self._stalled = False
        self.ledger: list[FrameRecord] = []
        self.counters: dict[str, int] = dict.fromkeys(
            ('frames', 'written_bytes', 'garbage_bursts', 'garbage_bytes', 'bit_flip', 'drop_bytes',
             'truncate', 'disconnected', 'overflow', 'disconnects', 'reopens'), 0)
        self.slave_path = ''
        self.finished = threading.Event()
        self.source_error = ''  # why the sample source stopped the stream early, if it did
        self._rng = np.random.default_rng(seed)
        self._seq0, self._time0, self._seq = start_seq, start_device_time_us, start_seq
        self._master = self._slave = -1
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._clock_origin_ns = 0
        self._index = 0  # frames the sample source has produced

    @property
    def path(self) -> str:
        """What a driver should open: the link if there is one, else the current slave."""
        return self.link or self.slave_path

    def open(self) -> str:
        """Create the pty (and link); return :attr:`path`. Bytes written now wait for a reader."""
        with self._lock:
            self._open_pty()
        return self.path

    def _open_pty(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no CR/LF translation before the driver configures the port
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        self.slave_path = os.ttyname(slave)
        if self.link:
            temporary = f'{self.link}.{os.getpid()}.tmp'
            with contextlib.suppress(FileNotFoundError):
                os.unlink(temporary)
            os.symlink(self.slave_path, temporary)
            os.replace(temporary, self.link)
        _LOG.info('fake %s device on %s%s', self.protocol, self.slave_path, f' (link {self.link})' if self.link else '')

    def _close_pty(self) -> None:
        for fd in (self._master, self._slave):
            if fd >= 0:
                os.close(fd)
        self._master = self._slave = -1
        if self.link:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.link)

    def start(self) -> None:
        """Start streaming on a thread (opens the pty first if needed)."""
        if self._master < 0:
            self.open()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name='vt-fake-device', daemon=True)
        self._thread.start()

    def stop_streaming(self, closing_frame: bool = False) -> None:
        """Stop sending, but keep the pty open (a reader can drain what was sent).

        :param closing_frame: then send one more frame with no fault injected, so that a
            faulty tail of the stream is followed by an intact frame: a parser closes its gap
            there, and a test can count gaps exactly instead of guessing what a parser holds
            pending at the end.
        """
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
        if closing_frame:
            readings = self.source(self._index, self._index / self.rate_hz)
            if readings is not None:
                self._send(np.asarray(readings, dtype=np.float64) + 0.0, inject_faults=False)
                self._index += 1

    def close(self) -> None:
        """Close the pty and remove the link (the driver sees the device vanish)."""
        with self._lock:
            self._close_pty()

    def stop(self) -> None:
        """Stop streaming and close the pty."""
        self.stop_streaming()
        self.close()

    def __enter__(self) -> FakeDevice:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def write_raw(self, data: bytes) -> int:
        """Write arbitrary bytes now (tests); returns how many the pty took."""
        with self._lock:
            return self._write(data)

    def device_time_us(self, now_ns: int) -> int:
        """The device clock at host time ``now_ns`` (monotonic), microseconds, wrapped to uint32."""
        elapsed_us = ((now_ns - self._clock_origin_ns) / 1000 * (1.0 + self.faults.clock_drift_ppm * 1e-6)
                      * self.faults.clock_scale)
        return (self._time0 + round(elapsed_us)) % 2**32

    def _run(self) -> None:
        period_ns = int(1e9 / self.rate_hz)
        start = time.monotonic_ns()
        self._clock_origin_ns = start
        next_disconnect = (start + int(self.faults.disconnect_every_s * 1e9)
                           if self.faults.disconnect_every_s else None)
        reopen_at: int | None = None
        index = self._index = 0
        while not self._stop.is_set():
            due = start + index * period_ns
            delay = (due - time.monotonic_ns()) / 1e9
            if delay > 0 and self._stop.wait(delay):
                break
            now = time.monotonic_ns()
            if next_disconnect is not None and now >= next_disconnect and reopen_at is None:
                with self._lock:
                    self._close_pty()
                self.counters['disconnects'] += 1
                reopen_at = now + int(self.faults.reconnect_after_s * 1e9)
            if reopen_at is not None and now >= reopen_at:
                with self._lock:
                    self._open_pty()
                self.counters['reopens'] += 1
                if self.faults.reset_on_reconnect:
                    self._seq, self._time0, self._clock_origin_ns = 0, 0, now
                reopen_at = None
                next_disconnect = now + int(self.faults.disconnect_every_s * 1e9)  # type: ignore[operator]
            try:
                readings = self.source(index, (due - start) / 1e9)
            except VtError as error:  # e.g. a replayed bag that turns out corrupt half-way
                _LOG.error('sample source failed at frame %d: %s; streaming stops', index, error)
                self.source_error = str(error)
                break
            if readings is None:
                break
            self._send(np.asarray(readings, dtype=np.float64) + 0.0)  # + 0.0: no -0.0 in the ledger
            index = self._index = index + 1
        self.finished.set()

    def _send(self, readings: np.ndarray, inject_faults: bool = True) -> None:
        faults, rng = (self.faults if inject_faults else Faults()), self._rng
        sample_ns = time.monotonic_ns()
        if self.ideal_clock:
            frames = (self._seq - self._seq0) % 2**32
            device_time = (self._time0 + round(frames * 1e6 / self.rate_hz)) % 2**32
        else:
            device_time = self.device_time_us(sample_ns)
        record = FrameRecord(self._seq, device_time, readings, sample_ns)
        payload = self._encode(readings, record.seq, device_time)
        self._seq = (self._seq + 1) % 2**32
        self.counters['frames'] += 1
        if faults.latency_jitter_s:
            time.sleep(float(rng.uniform(0.0, faults.latency_jitter_s)))
        with self._lock:
            if self._master < 0:
                record.fault = 'disconnected'
            else:
                if faults.garbage and rng.random() < faults.garbage:
                    garbage = rng.integers(0, 256, int(rng.integers(1, faults.garbage_max_bytes + 1)),
                                           dtype=np.uint8).tobytes()
                    record.garbage = garbage
                    self.counters['garbage_bursts'] += 1
                    self.counters['garbage_bytes'] += len(garbage)
                    self._write(garbage)
                payload = self._corrupt(payload, record, faults)
                record.write_ns = time.monotonic_ns()
                if self._write(payload) < len(payload):
                    record.fault = 'overflow'
        if record.fault:
            self.counters[record.fault] += 1
        if self.keep_ledger:
            self.ledger.append(record)

    def _encode(self, readings: np.ndarray, seq: int, device_time: int) -> bytes:
        if self.protocol == 'vt1':
            counts = np.clip(readings, -32768, 32767)
            return encode_frame(counts.astype(np.int64), seq, device_time if self.time_valid else None,
                                saturated=bool(np.any(counts != readings)))
        if self.protocol == 'csv':
            return encode_line(readings, seq, device_time)
        return encode_sample(readings)

    def _corrupt(self, payload: bytes, record: FrameRecord, faults: Faults) -> bytes:
        rng = self._rng
        draw = rng.random() if (faults.bit_flips or faults.drop_bytes or faults.truncate) else 1.0
        if draw < faults.bit_flips:
            byte, bit = int(rng.integers(0, len(payload))), int(rng.integers(0, 8))
            data = bytearray(payload)
            data[byte] ^= 1 << bit
            record.fault, record.detail = 'bit_flip', (byte, bit)
            return bytes(data)
        draw -= faults.bit_flips
        if draw < faults.drop_bytes:
            count = int(rng.integers(1, 5))
            dropped = tuple(sorted(int(i) for i in rng.choice(len(payload), size=count, replace=False)))
            record.fault, record.detail = 'drop_bytes', dropped
            return bytes(b for i, b in enumerate(payload) if i not in dropped)
        draw -= faults.drop_bytes
        if draw < faults.truncate:
            kept = int(rng.integers(1, len(payload)))
            record.fault, record.detail = 'truncate', (kept,)
            return payload[:kept]
        return payload

    def _write(self, data: bytes) -> int:
        """Write to the master; a full buffer waits up to ``write_timeout_s`` for the reader.

        Like a USB CDC device whose host is briefly busy: a reader that falls behind for a moment
        loses nothing. Once a wait has timed out (nobody is reading), later frames are dropped
        without waiting, as a UART FIFO drops, until a write goes through whole again.
        """
        if self._master < 0:
            return 0
        view, written, deadline = memoryview(data), 0, None
        while written < len(data):
            try:
                written += os.write(self._master, view[written:])
                continue
            except BlockingIOError:
                pass
            except OSError as error:  # EIO: the pty is being torn down
                _LOG.debug('write to pty failed: %s', error)
                break
            if self._stalled:
                break
            now = time.monotonic()
            deadline = deadline or now + self.write_timeout_s
            if now >= deadline:
                self._stalled = True
                break
            select.select([], [self._master], [], deadline - now)
        if written == len(data):
            self._stalled = False
        self.counters['written_bytes'] += written
        return written


def intact(ledger: list[FrameRecord]) -> list[FrameRecord]:
    """The frames a correct driver must publish: sent whole, not corrupted, not lost."""
    return [r for r in ledger if not r.fault]


def corrupted(ledger: list[FrameRecord]) -> list[FrameRecord]:
    """The frames that went out damaged (a correct ``vt1`` driver publishes none of them)."""
    return [r for r in ledger if r.fault in _CORRUPTING]
