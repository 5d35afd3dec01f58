"""Reading little-endian CDR straight from a recorded message's bytes: one cursor, one header cache.

Replay reads JointState, TaxelArray and raw Image messages from their bytes
(:mod:`vt_overlay.fast_cdr`, :class:`vt_overlay.image_io.RawImageCdr`) rather than through
rosbags' deserializer, which builds a dataclass per nested message. All of them read through
:class:`CdrReader`, so they refuse the same corrupt bytes as rosbags does (a string without its
NUL, a nanosecond field of 1e9 or more, a sequence past the end, more than 3 bytes after the
last field), each with the byte offset. :class:`HeaderCache` keeps the bytes a publisher repeats
in every message (frame id, names, pads), so that a message starting with them skips parsing them.
"""

from __future__ import annotations

import struct
from typing import Generic, TypeVar

import numpy as np

from vt_msgs_py.errors import ConversionError

_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
#: a string longer than this (a joint, pad or frame name, an encoding) is a corrupt length field.
MAX_STRING = 1 << 16
#: a serialized message may end in up to 3 bytes of padding to a 4-byte boundary (some DDS
#: implementations add it; rosbags' deserializer accepts it too)
MAX_PADDING = 3
#: where a message's fields start after its Header stamp: 4 bytes encapsulation, 8 bytes stamp
AFTER_STAMP = 12

T = TypeVar('T')


class CdrReader:
    """A cursor over one CDR little-endian payload; offsets are of the whole buffer (4-byte header
    included), alignment relative to its end, as rosbag2 stores messages.

    :param what: the message type, named in every error (``'JointState'``).
    """

    __slots__ = ('data', 'off', 'what')

    def __init__(self, data: bytes | bytearray | memoryview, what: str) -> None:
        self.data, self.off, self.what = data, 4, what

    def fail(self, problem: str, at: int | None = None) -> ConversionError:
        return ConversionError(f'{self.what} CDR: {problem} at byte {self.off if at is None else at} of {len(self.data)}')

    def align(self, size: int) -> None:
        self.off = 4 + ((self.off - 4 + size - 1) & ~(size - 1))

    def u8(self) -> int:
        if self.off >= len(self.data):
            raise self.fail('truncated')
        value = self.data[self.off]
        self.off += 1
        return value

    def u32(self) -> int:
        self.align(4)
        if self.off + 4 > len(self.data):
            raise self.fail('truncated')
        value = _U32.unpack_from(self.data, self.off)[0]
        self.off += 4
        return value

    def stamp(self) -> int:
        """A ``builtin_interfaces/Time`` as int nanoseconds (a nanosecond field of 1e9 or more is refused)."""
        self.align(4)
        if self.off + 8 > len(self.data):
            raise self.fail('truncated')
        sec, nsec = _STAMP.unpack_from(self.data, self.off)
        if nsec >= 1_000_000_000:
            raise self.fail(f'header.stamp.nanosec {nsec} is outside [0, 999999999]', self.off + 4)
        self.off += 8
        return sec * 1_000_000_000 + nsec

    def string(self, field: str = '') -> str:
        """A string; ``field``, when given, is named in the error (``'encoding: bad string length 0'``)."""
        named = f'{field}: ' if field else ''
        at = self.off = 4 + ((self.off - 4 + 3) & ~3)
        n = self.u32()
        if n == 0 or n > MAX_STRING or self.off + n > len(self.data):
            raise self.fail(f'{named}bad string length {n}', at)
        if self.data[self.off + n - 1] != 0:
            raise self.fail(f'{named}string of length {n} does not end in NUL')
        raw = bytes(self.data[self.off : self.off + n - 1])
        self.off += n
        try:
            return raw.decode()
        except UnicodeDecodeError:
            raise self.fail(f'{named}string is not UTF-8') from None

    def strings(self) -> list[str]:
        count = self.u32()
        if count > len(self.data):
            raise self.fail(f'bad sequence length {count}')
        return [self.string() for _ in range(count)]

    def doubles(self) -> np.ndarray:
        """A float64 sequence (a copy unless the buffer is immutable ``bytes``)."""
        count = self._double_count()
        out = np.frombuffer(self.data, '<f8', count, self.off)
        self.off += 8 * count
        return out if isinstance(self.data, bytes) else out.copy()

    def skip_doubles(self) -> None:
        """Step over a float64 sequence, checking that it fits."""
        count = self._double_count()  # moves the cursor past the count (and the alignment) first
        self.off += 8 * count

    def _double_count(self) -> int:
        count = self.u32()
        if count:  # an empty sequence has no elements to align (rosbags and the DDS serializers agree)
            self.align(8)
        if self.off + 8 * count > len(self.data):
            raise self.fail(f'sequence of {count} doubles runs past the end')
        return count

    def end(self) -> None:
        """Refuse bytes after the last field beyond :data:`MAX_PADDING` (rosbags takes as many)."""
        if self.off + MAX_PADDING < len(self.data):
            raise self.fail(f'{len(self.data) - self.off} bytes after the last field')


class HeaderCache(Generic[T]):
    """What a message's bytes from :data:`AFTER_STAMP` to some offset were read as, for the next
    message that starts with the same bytes (a publisher repeats its frame id and names).

    CDR strings and sequences carry their lengths, so equal bytes there mean equal fields and the
    same offset after them. Memoryviews are neither looked up nor kept (no ``startswith``).
    Lookups copy the entries first: another thread may add one meanwhile.

    :param limit: entries kept; all are dropped when it is reached (a recording has a few).
    """

    def __init__(self, limit: int = 16) -> None:
        self.limit = limit
        self._known: dict[bytes, tuple[T, int]] = {}

    def find(self, data: bytes | bytearray | memoryview) -> tuple[T, int] | None:
        """The fields and the offset after them of a known start of ``data``, else ``None``."""
        if not isinstance(data, memoryview):
            for prefix, found in list(self._known.items()):
                if data.startswith(prefix, AFTER_STAMP):
                    return found
        return None

    def keep(self, data: bytes | bytearray | memoryview, end: int, fields: T) -> None:
        """Remember that ``data[AFTER_STAMP:end]`` reads as ``fields``."""
        if isinstance(data, memoryview):
            return
        if len(self._known) >= self.limit:
            self._known.clear()
        self._known[bytes(data[AFTER_STAMP:end])] = (fields, end)
