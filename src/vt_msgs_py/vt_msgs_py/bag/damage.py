"""Reading past damage: a corrupt chunk skipped by its index, a corrupt summary replaced by a scan.

A recording is mostly chunks, and its summary section indexes them (start offset, length, time
span). When that index is intact, one chunk that fails its CRC or does not decompress costs only
its own messages: the next chunk is found by the index, not by the damaged chunk's length field.
Stopping there (the old behaviour) made everything after one flipped bit unreachable. The skip is
not silent: a :class:`BagCorruptChunkWarning` names the file, byte offset and log-time span, and
:class:`ReadStats` counts it for the reader's caller (a replay reports it).

The summary is only an index of the data section: when it is damaged (its CRC in the footer does
not match, or it does not parse), the data section is read front to back instead, with one
:class:`BagSummaryWarning`, up to its ``DataEnd`` record. Damage that nothing locates around (a
chunk in a file without a usable index, bad magic) still raises :class:`BagError`.
"""

from __future__ import annotations

import dataclasses
import io
import struct
import warnings
from typing import IO

from mcap.records import ChunkIndex

from vt_msgs_py.bag.crc import crc32
from vt_msgs_py.bag.records import MAGIC, BagWarning
from vt_msgs_py.errors import BagError

_FOOTER = struct.Struct('<BQQQI')  # opcode, record length, summary_start, summary_offset_start, summary_crc
_FOOTER_OPCODE = 0x02


class CorruptChunkError(BagError):
    """A chunk's records fail its CRC, its size field or decompression (the record around them is
    whole: the bytes end where its length says). Skipped when a chunk index locates the next chunk."""


class BagCorruptChunkWarning(BagWarning):
    """A chunk failed its CRC or decompression and was skipped; the chunk index located the next one."""


class BagSummaryWarning(BagWarning):
    """A file's summary section is damaged; its data section was read front to back instead."""


@dataclasses.dataclass
class ReadStats:
    """What a read recovered from (pass one to :func:`~vt_msgs_py.bag.open_bag` to see it).

    :ivar skipped_chunks: chunks skipped as corrupt (their messages are not yielded).
    :ivar skipped: ``(file, byte offset)`` of each skipped chunk.
    :ivar damaged_summaries: files whose summary was damaged and whose data section was scanned.
    """

    skipped_chunks: int = 0
    skipped: list[tuple[str, int]] = dataclasses.field(default_factory=list)
    damaged_summaries: int = 0


def summary_damage(stream: IO[bytes], size: int) -> str | None:
    """Why the summary of a complete file cannot be trusted (its CRC), or ``None``.

    The footer's ``summary_crc`` covers the summary section and the footer up to that field
    (MCAP spec); 0 means it was not computed. Reads the summary once (a few kB per thousand chunks).
    """
    stream.seek(size - len(MAGIC) - _FOOTER.size)
    opcode, length, start, _, expected = _FOOTER.unpack(stream.read(_FOOTER.size))
    if opcode != _FOOTER_OPCODE or length != _FOOTER.size - 9:
        return f'the footer record is damaged (opcode {opcode:#04x}, length {length})'
    if start == 0 or expected == 0:
        return None  # no summary, or no CRC written: nothing to check
    end = size - len(MAGIC) - 4
    if not len(MAGIC) <= start < end:
        return f'the footer puts the summary at byte {start}, outside the file ({size} bytes)'
    stream.seek(start)
    actual = crc32(stream.read(end - start))
    if actual != expected:
        return f'CRC {actual:#010x} of the summary section (from byte {start}), the footer says {expected:#010x}'
    return None


def warn_damaged_summary(name: str, problem: str, stats: ReadStats | None) -> None:
    if stats is not None:
        stats.damaged_summaries += 1
    warnings.warn(f'{name}: the summary section is damaged ({problem}); reading the data section front to back '
                  'instead, up to its end (the summary is only an index)', BagSummaryWarning, stacklevel=4)


def unreadable_indexed_chunk(name: str, index: ChunkIndex, stream: IO[bytes], problem: str) -> BagError:
    """The error for a chunk the index points at whose record itself is damaged (a flipped byte in its
    header: a length, the compression name): skippable (:class:`CorruptChunkError`) when the index's
    extent of the chunk lies inside the file, so that the next chunk is found by the index; else the
    index is not to be trusted either and the read ends (:class:`BagError`)."""
    text = f'{name}: byte {index.chunk_start_offset}: {problem}'
    try:  # by seeking, so that an in-memory stream is judged like a file
        here = stream.tell()
        size = stream.seek(0, io.SEEK_END)
        stream.seek(here)
    except (OSError, AttributeError, io.UnsupportedOperation):
        return BagError(text)
    if index.chunk_length > 0 and index.chunk_start_offset + index.chunk_length <= size:
        return CorruptChunkError(text)
    return BagError(text)


def skip_chunk(name: str, index: ChunkIndex, error: CorruptChunkError, stats: ReadStats | None) -> None:
    """Warn of (and count) an indexed chunk that cannot be read; the caller goes on with the next."""
    if stats is not None:
        stats.skipped_chunks += 1
        stats.skipped.append((name, index.chunk_start_offset))
    warnings.warn(f'{error}; skipped this chunk (bytes {index.chunk_start_offset}..'
                  f'{index.chunk_start_offset + index.chunk_length}, log time {index.message_start_time}..'
                  f'{index.message_end_time} ns) and read on from the next one, which the intact chunk index '
                  'locates', BagCorruptChunkWarning, stacklevel=4)
