"""The ``vt1`` binary framing: sync, header, int16 readings, CRC-16/CCITT-FALSE (low byte first).

Layout (docs/serial-protocol.md, all little-endian)::

    0  a5 5a   sync
    2  u8      version (1)
    3  u8      pads P
    4  u8      taxels N
    5  u8      flags (bit 0 device time valid, bit 1 saturated, others 0)
    6  u32     seq
    10 u32     device_time_us
    14 i16     readings[P][N][3]
    14+6PN u16 crc over bytes 2 .. 13+6PN

The receiver rules are followed to the letter: the header is checked as soon as its six bytes
are in (so a corrupt ``P``/``N`` never makes us wait for a long frame), a frame is accepted only
when its header is plausible *and* its CRC matches, and after any rejection the search resumes
one byte after the rejected sync, because a sync pattern inside a payload is legal.

Example::

    >>> parser = Vt1Parser(pads=1, taxels=2)
    >>> frame = bytes.fromhex('a5 5a 01 01 02 01 07 00 00 00 e8 03 00 00 64 00 38 ff 2c 01 ff ff 00 00 ff 7f c0 8e')
    >>> [s.seq for s in parser.feed(frame)]
    [7]
"""

from __future__ import annotations

import binascii
import struct

import numpy as np

from vt_sensor_driver.errors import FrameError
from vt_sensor_driver.protocols.base import (
    BufferedParser,
    DiscardTracker,
    ParserStats,
    RawSample,
    check_layout,
)

SYNC = b'\xa5\x5a'
VERSION = 1
HEADER_SIZE = 14
FLAG_TIME_VALID = 0x01
FLAG_SATURATED = 0x02
RESERVED_FLAGS = 0xFF & ~(FLAG_TIME_VALID | FLAG_SATURATED)

#: Rejection reasons, as counted in ``ParserStats.rejected``.
REASONS = ('bad_version', 'layout', 'reserved_flags', 'crc')

_HEADER = struct.Struct('<BBBBII')  # version, pads, taxels, flags, seq, device_time_us
_CRC = struct.Struct('<H')
_CRC_INIT = 0xFFFF


def frame_size(pads: int, taxels: int) -> int:
    """Bytes in one ``vt1`` frame: ``16 + 6·P·N`` (124 for 2 pads × 9 taxels)."""
    return 16 + 6 * pads * taxels


def encode_frame(
    readings: np.ndarray,
    seq: int,
    device_time_us: int | None,
    saturated: bool = False,
) -> bytes:
    """Build one ``vt1`` frame, as the firmware would send it.

    :param readings: ``(P, N, 3)`` integer counts in int16 range, chip axes.
    :param seq: frame counter; taken modulo 2**32.
    :param device_time_us: device clock in microseconds (taken modulo 2**32), or ``None`` to send
        the frame with flags bit 0 clear (time not valid).
    :param saturated: set flags bit 1.
    :raises FrameError: naming the value, when the layout or a reading does not fit the framing.
    """
    array = np.asarray(readings)
    if array.ndim != 3 or array.shape[2] != 3:
        raise FrameError(f'vt1 readings must have shape (P, N, 3), got {array.shape}')
    pads, taxels = array.shape[0], array.shape[1]
    try:
        check_layout(pads, taxels)
    except ValueError as error:
        raise FrameError(f'vt1 layout: {error}') from None
    if array.size and (array.min() < -32768 or array.max() > 32767):
        raise FrameError(f'vt1 readings must fit int16, got range [{array.min()}, {array.max()}]')
    flags = (FLAG_TIME_VALID if device_time_us is not None else 0) | (FLAG_SATURATED if saturated else 0)
    body = _HEADER.pack(VERSION, pads, taxels, flags, seq % 2**32, (device_time_us or 0) % 2**32)
    body += np.ascontiguousarray(array, dtype='<i2').tobytes()
    return SYNC + body + _CRC.pack(binascii.crc_hqx(body, _CRC_INIT))


class Vt1Parser(BufferedParser):
    """Incremental ``vt1`` parser for a configured layout (implements ``Parser``).

    :param pads: configured pad count ``P`` (1..4); frames announcing another count are rejected.
    :param taxels: configured taxels per pad ``N`` (1..64).
    """

    protocol = 'vt1'

    def __init__(self, pads: int, taxels: int) -> None:
        check_layout(pads, taxels)
        self.pads = pads
        self.taxels = taxels
        self.stats = ParserStats()
        self._tracker = DiscardTracker(self.stats)
        self._size = frame_size(pads, taxels)
        self._values = 3 * pads * taxels
        self._init_buffer()

    def feed(self, data: bytes | bytearray | memoryview) -> list[RawSample]:
        """Append ``data`` and return the frames it completed (see the module docstring)."""
        buffer = self._buffer
        buffer += data
        samples: list[RawSample] = []
        tracker = self._tracker
        size = self._size
        end = len(buffer)
        pos = 0
        while True:
            start = buffer.find(SYNC, pos)
            if start < 0:
                # Keep a trailing 0xA5: it may be the first half of the next sync.
                keep = 1 if end > pos and buffer[end - 1] == 0xA5 else 0
                tracker.discard(end - keep - pos)
                pos = end - keep
                break
            if start > pos:
                tracker.discard(start - pos)
                pos = start
            if end - start < 6:
                break  # header incomplete: wait
            version, pads, taxels, flags = buffer[start + 2], buffer[start + 3], buffer[start + 4], buffer[start + 5]
            reason = None
            if version != VERSION:
                reason = 'bad_version'
            elif pads != self.pads or taxels != self.taxels:
                reason = 'layout'
            elif flags & RESERVED_FLAGS:
                reason = 'reserved_flags'
            if reason is None:
                if end - start < size:
                    break  # plausible header: wait for the rest of the frame
                crc = buffer[start + size - 2] | (buffer[start + size - 1] << 8)
                if binascii.crc_hqx(buffer[start + 2 : start + size - 2], _CRC_INIT) == crc:
                    samples.append(self._decode(start, flags))
                    tracker.accept()
                    pos = start + size
                    continue
                reason = 'crc'
            tracker.reject(reason)
            tracker.discard(1)  # resume one byte after the rejected sync
            pos = start + 1
        if pos:
            del buffer[:pos]
            self._base_offset += pos
        return samples

    def _decode(self, start: int, flags: int) -> RawSample:
        _, _, _, _, seq, device_time = _HEADER.unpack_from(self._buffer, start + 2)
        payload = self._buffer[start + HEADER_SIZE : start + self._size - 2]  # a copy: the buffer may resize
        readings = np.frombuffer(payload, dtype='<i2', count=self._values).reshape(self.pads, self.taxels, 3)
        return RawSample(
            readings=readings.astype(np.float64),
            seq=seq,
            device_time_us=device_time if flags & FLAG_TIME_VALID else None,
            saturated=bool(flags & FLAG_SATURATED),
            offset=self._base_offset + start,
        )
