"""Byte-level safety for reading MCAP: offsets, truncation, size limits, error texts.

mcap's ``ReadDataStream`` accepts a short read silently (only an empty one raises), which would
turn a cut-off chunk into garbage, and has no limit on a field's length. :class:`CountingReader`
sits between mcap's ``StreamReader`` and the file: it tracks the byte offset (so every error can
name it), turns a short read into :class:`Truncated` (so a crashed recording is told apart from
a corrupt one), and refuses any single read over ``record_size_limit``.
"""

from __future__ import annotations

import struct
from typing import IO

from mcap.exceptions import McapError, RecordLengthLimitExceeded

try:
    from zstandard import ZstdError
except ImportError:  # zstd chunks then fail inside mcap with UnsupportedCompressionError
    ZstdError = McapError  # type: ignore[assignment,misc]

MAGIC = b'\x89MCAP0\r\n'
# Largest record (and uncompressed chunk) we agree to load: bigger means a corrupt length field.
DEFAULT_RECORD_SIZE_LIMIT = 512 * 2**20
_READ_PIECE = 16 * 2**20
# What mcap's parsers raise on bytes that are not valid MCAP (lz4 raises RuntimeError).
CORRUPT = (McapError, struct.error, ValueError, UnicodeDecodeError, ZstdError, RuntimeError)


class BagWarning(UserWarning):
    """Something in a bag was recovered from rather than read as written."""


class BagTruncatedWarning(BagWarning):
    """A recording ends mid-record (its writer was killed); it was read up to its last complete chunk."""


class Truncated(Exception):  # noqa: N818 - a signal between reader layers, never escapes the package
    def __init__(self, offset: int) -> None:
        super().__init__(offset)
        self.offset = offset


class FieldTooLargeError(McapError):
    def __init__(self, size: int, limit: int) -> None:
        super().__init__(f'a field claims {size} bytes, over record_size_limit={limit}')


class CountingReader:
    """``read(n)`` over a binary stream that tracks the byte offset and refuses short reads.

    mcap's ``ReadDataStream`` accepts a short read silently (only an empty one raises), which
    would turn a cut-off chunk into garbage; this raises :class:`Truncated` with the offset at
    which the data ended instead, and never asks for more than ``limit`` bytes at once.
    """

    def __init__(self, raw: IO[bytes], offset: int, limit: int) -> None:
        self.raw = raw
        self.offset = offset
        self.limit = limit

    def read(self, n: int) -> bytes:
        if n > self.limit:
            raise FieldTooLargeError(n, self.limit)
        parts = []
        need = n
        while need > 0:
            piece = self.raw.read(min(need, _READ_PIECE))
            if not piece:
                raise Truncated(self.offset + n - need)
            parts.append(piece)
            need -= len(piece)
        self.offset += n
        return parts[0] if len(parts) == 1 else b''.join(parts)


def explain(exc: BaseException, limit: int) -> str:
    """mcap's error text, plus what an oversized record means."""
    if isinstance(exc, (RecordLengthLimitExceeded, FieldTooLargeError)):
        return f'{exc} (record_size_limit={limit} bytes: a larger record means a corrupt length field)'
    return str(exc) or type(exc).__name__
