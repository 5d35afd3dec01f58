"""The ``anyskin`` framing: AnySkin/ReSkin burst stream, ``C`` × float32 ``(t, x, y, z)`` + ``\\r\\n``.

For boards running the AnySkin/ReSkin firmware (MLX90393 chips in burst mode). A sample is
``16·C + 2`` bytes; ``C = P·N`` chips, pad-major, each chip one taxel. The temperature is dropped.
Floats are little-endian (the ESP32/Arduino memory order the firmware writes; AnySkin's own
reader uses the native ``@`` struct format, which only works on little-endian hosts).

The framing has no checksum, sequence number or device clock, so this parser can only
resynchronise on the trailer and reject what is visibly wrong: a sample is the ``16·C`` bytes
in front of a ``\\r\\n``, accepted when all its x, y, z are finite (``non_finite``) and within
``±limit`` (``implausible``). When the trailer is not where the previous sample said it would
be, the parser takes the first ``\\r\\n`` that can end a sample starting at the current position
and works backwards from it, so the sample right after a burst of line noise is still found.
Samples carry ``seq=None`` and ``device_time_us=None``: drops cannot be counted and stamps are
receive times.

Example::

    >>> parser = AnySkinParser(pads=1, taxels=1, limit=1000.0)
    >>> [s.readings.ravel().tolist() for s in parser.feed(b'junk' + encode_sample(np.array([[[1.0, 2.0, 3.0]]])))]
    [[1.0, 2.0, 3.0]]
"""

from __future__ import annotations

import math

import numpy as np

from vt_sensor_driver.errors import FrameError
from vt_sensor_driver.protocols.base import (
    BufferedParser,
    DiscardTracker,
    ParserStats,
    RawSample,
    check_layout,
)

TRAILER = b'\r\n'

#: Rejection reasons, as counted in ``ParserStats.rejected``.
REASONS = ('non_finite', 'implausible')


def sample_size(pads: int, taxels: int) -> int:
    """Bytes in one ``anyskin`` sample: ``16·C + 2`` with ``C = P·N`` chips."""
    return 16 * pads * taxels + 2


def encode_sample(readings: np.ndarray, temperature: float = 25.0) -> bytes:
    """Build one ``anyskin`` sample, as the AnySkin firmware would send it.

    :param readings: ``(P, N, 3)`` x, y, z per chip (the firmware's units).
    :param temperature: the ``t`` value sent for every chip (dropped by the parser).
    :raises FrameError: when the readings do not have shape ``(P, N, 3)``.
    """
    array = np.asarray(readings, dtype=np.float64)
    if array.ndim != 3 or array.shape[2] != 3:
        raise FrameError(f'anyskin readings must have shape (P, N, 3), got {array.shape}')
    chips = array.reshape(-1, 3)
    block = np.empty((chips.shape[0], 4), dtype='<f4')
    block[:, 0] = temperature
    block[:, 1:] = chips
    return block.tobytes() + TRAILER


class AnySkinParser(BufferedParser):
    """Incremental ``anyskin`` parser (implements ``Parser``).

    :param pads: configured pad count ``P``.
    :param taxels: configured taxels (chips) per pad ``N``.
    :param limit: largest plausible ``|x|``, ``|y|``, ``|z|`` (the firmware's units); larger
        values are rejected as ``implausible``.
    """

    protocol = 'anyskin'

    def __init__(self, pads: int, taxels: int, limit: float = 50000.0) -> None:
        check_layout(pads, taxels)
        if not (math.isfinite(limit) and limit > 0):
            raise ValueError(f'anyskin limit must be a positive finite number, got {limit}')
        self.pads = pads
        self.taxels = taxels
        self.limit = float(limit)
        self.stats = ParserStats()
        self._tracker = DiscardTracker(self.stats)
        self._size = sample_size(pads, taxels)
        self._chips = pads * taxels
        self._init_buffer()

    def feed(self, data: bytes | bytearray | memoryview) -> list[RawSample]:
        """Append ``data`` and return the samples it completed."""
        buffer = self._buffer
        buffer += data
        samples: list[RawSample] = []
        tracker = self._tracker
        size = self._size
        end = len(buffer)
        pos = 0
        while end - pos >= size:
            if buffer[pos + size - 2] != 0x0D or buffer[pos + size - 1] != 0x0A:
                trailer = buffer.find(TRAILER, pos + size - 2)
                if trailer < 0:
                    keep_from = end - (size - 1)  # the last size-1 bytes may still start a sample
                    tracker.discard(keep_from - pos)
                    pos = keep_from
                    break
                candidate = trailer - (size - 2)
                tracker.discard(candidate - pos)
                pos = candidate
            reason, readings = self._check(pos)
            if reason is None:
                samples.append(
                    RawSample(readings=readings, seq=None, device_time_us=None, saturated=False,
                              offset=self._base_offset + pos)
                )
                tracker.accept()
                pos += size
            else:
                tracker.reject(reason)
                tracker.discard(1)  # may be a misaligned \r\n inside float data: look one byte on
                pos += 1
        if pos:
            del buffer[:pos]
            self._base_offset += pos
        return samples

    def _check(self, start: int) -> tuple[str | None, np.ndarray]:
        block = np.frombuffer(bytes(self._buffer[start : start + self._size - 2]), dtype='<f4')
        xyz = block.reshape(self._chips, 4)[:, 1:].astype(np.float64)
        if not np.all(np.isfinite(xyz)):
            return 'non_finite', xyz
        if np.max(np.abs(xyz)) > self.limit:
            return 'implausible', xyz
        return None, xyz.reshape(self.pads, self.taxels, 3)
