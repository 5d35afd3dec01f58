"""The ``csv`` text framing: one ``seq,device_time_us,v0,...,v(3PN-1)`` line per sample.

For simple firmware (``Serial.println``). Lines end with ``\\n`` (a preceding ``\\r`` is
ignored); lines starting with ``#`` are device log lines, handed to ``log_callback`` and never
parsed. Rejected and counted (docs/serial-protocol.md): a wrong number of fields
(``field_count``), a field that does not parse (``bad_field``), a non-finite value
(``non_finite``), a line longer than 4096 bytes (``line_too_long``; the rest of it is skipped up
to the next newline, without buffering it).

There is no checksum in this framing: a digit corrupted into another digit cannot be detected.
Use ``vt1`` where that matters.

Example::

    >>> parser = CsvParser(pads=1, taxels=1)
    >>> [s.readings.ravel().tolist() for s in parser.feed(b'5,1000,1,2.5,-3\\r\\n# boot\\n')]
    [[1.0, 2.5, -3.0]]
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable

import numpy as np

from vt_sensor_driver.errors import FrameError
from vt_sensor_driver.protocols.base import (
    BufferedParser,
    DiscardTracker,
    ParserStats,
    RawSample,
    check_layout,
)

MAX_LINE = 4096
#: Characters of a value at the worst case of int16 counts, with its comma (``-32768,``).
WORST_FIELD_CHARS = 7

#: Rejection reasons, as counted in ``ParserStats.rejected``.
REASONS = ('field_count', 'bad_field', 'non_finite', 'line_too_long')

_NUMBER = re.compile(rb'[ \t]*[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?[ \t]*')
_INTEGER = re.compile(rb'[ \t]*\+?\d+[ \t]*')
_NON_FINITE = re.compile(rb'[ \t]*[-+]?(?:nan|inf|infinity)[ \t]*', re.IGNORECASE)


def encode_line(
    readings: np.ndarray, seq: int, device_time_us: int, decimals: int | None = None, newline: bytes = b'\r\n'
) -> bytes:
    """Build one ``csv`` line, as firmware printing with ``Serial.println`` would.

    :param readings: ``(P, N, 3)`` readings (counts), chip axes.
    :param seq: frame counter (non-negative).
    :param device_time_us: device clock, microseconds (non-negative).
    :param decimals: print values with this many decimals; ``None`` prints integers.
    :param newline: line terminator (``b'\\r\\n'`` like println, or ``b'\\n'``).
    :raises FrameError: when seq, time or a value cannot be written as the framing requires.
    """
    array = np.asarray(readings, dtype=np.float64)
    if array.ndim != 3 or array.shape[2] != 3:
        raise FrameError(f'csv readings must have shape (P, N, 3), got {array.shape}')
    if seq < 0 or device_time_us < 0:
        raise FrameError(f'csv seq and device_time_us must be non-negative, got {seq}, {device_time_us}')
    if not np.all(np.isfinite(array)):
        raise FrameError('csv readings must be finite')
    if decimals is None:
        values = ','.join(str(int(round(v))) for v in array.ravel())
    else:
        values = ','.join(f'{v:.{decimals}f}' for v in array.ravel())
    return f'{seq},{device_time_us},{values}'.encode('ascii') + newline


def worst_case_line_bytes(pads: int, taxels: int) -> int:
    """Bytes of the longest integer ``csv`` line for a layout, without ``\r\n`` (what :data:`MAX_LINE`
    limits): 10-digit seq and time, ``-32768`` values.

    Above :data:`MAX_LINE` firmware printing int16 counts can produce lines the parser must reject
    (``line_too_long``), so the driver warns at start (docs/serial-protocol.md fixes the limit).
    """
    return 10 + 1 + 10 + 3 * pads * taxels * WORST_FIELD_CHARS


class CsvParser(BufferedParser):
    """Incremental ``csv`` parser for a configured layout (implements ``Parser``).

    :param pads: configured pad count ``P``.
    :param taxels: configured taxels per pad ``N``; a line must hold ``2 + 3·P·N`` fields.
    :param log_callback: receives each device log line (without ``#`` and newline), decoded as
        UTF-8 with replacement; the node logs them at debug level.
    """

    protocol = 'csv'

    def __init__(self, pads: int, taxels: int, log_callback: Callable[[str], None] | None = None) -> None:
        check_layout(pads, taxels)
        self.pads = pads
        self.taxels = taxels
        self.stats = ParserStats()
        self._tracker = DiscardTracker(self.stats)
        self._fields = 2 + 3 * pads * taxels
        self._log_callback = log_callback
        self._init_buffer()
        self._skipping = False  # inside an over-long line: drop bytes up to the next newline

    def reset(self) -> None:
        super().reset()
        self._skipping = False

    def feed(self, data: bytes | bytearray | memoryview) -> list[RawSample]:
        """Append ``data`` and return the samples of every line it completed."""
        buffer = self._buffer
        buffer += data
        samples: list[RawSample] = []
        pos = 0
        while True:
            newline = buffer.find(b'\n', pos)
            if newline < 0:
                if self._skipping:
                    self._tracker.discard(len(buffer) - pos)
                    pos = len(buffer)
                elif len(buffer) - pos > MAX_LINE + 1:  # + 1: a final '\r' may still be followed by '\n'
                    self._tracker.reject('line_too_long')
                    self._tracker.discard(len(buffer) - pos)
                    pos = len(buffer)
                    self._skipping = True
                break
            if self._skipping:
                self._tracker.discard(newline + 1 - pos)
                self._skipping = False
            else:
                sample = self._line(pos, newline)
                if sample is not None:
                    samples.append(sample)
            pos = newline + 1
        if pos:
            del buffer[:pos]
            self._base_offset += pos
        return samples

    def _line(self, start: int, newline: int) -> RawSample | None:
        """Parse ``buffer[start:newline]``; count and return ``None`` if it is not a sample."""
        end = newline - 1 if newline > start and self._buffer[newline - 1] == 0x0D else newline
        line = bytes(self._buffer[start:end])
        consumed = newline + 1 - start
        if end - start <= MAX_LINE and line.startswith(b'#'):
            self.stats.log_lines += 1
            if self._log_callback is not None:
                self._log_callback(line[1:].decode('utf-8', 'replace').strip())
            return None
        reason = None
        if end - start > MAX_LINE:
            reason = 'line_too_long'
        else:
            fields = line.split(b',')
            if len(fields) != self._fields:
                reason = 'field_count'
            else:
                parsed = _parse_fields(fields)
                if isinstance(parsed, str):
                    reason = parsed
        if reason is not None:
            self._tracker.reject(reason)
            self._tracker.discard(consumed)
            return None
        seq, device_time, values = parsed  # type: ignore[misc]
        self._tracker.accept()
        return RawSample(
            readings=values.reshape(self.pads, self.taxels, 3),
            seq=seq,
            device_time_us=device_time,
            saturated=False,
            offset=self._base_offset + start,
        )


def _parse_fields(fields: list[bytes]) -> tuple[int, int, np.ndarray] | str:
    """Return ``(seq, device_time_us, values)`` or the rejection reason."""
    if _INTEGER.fullmatch(fields[0]) is None:
        return 'non_finite' if _NON_FINITE.fullmatch(fields[0]) else 'bad_field'
    for field in fields[1:]:
        if _NUMBER.fullmatch(field) is None:
            return 'non_finite' if _NON_FINITE.fullmatch(field) else 'bad_field'
    device_time = float(fields[1])
    values = np.array([float(f) for f in fields[2:]], dtype=np.float64)
    if not (math.isfinite(device_time) and np.all(np.isfinite(values))):
        return 'non_finite'  # e.g. 1e999
    if device_time < 0:
        return 'bad_field'
    return int(fields[0]) % 2**32, int(round(device_time)) % 2**32, values
