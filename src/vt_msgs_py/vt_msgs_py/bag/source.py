"""One MCAP file (or stream) read in log-time order, one chunk at a time, surviving a crash.

mcap's readers either need the summary (``SeekingReader``) or sort the whole file in memory to
give log-time order (``NonSeekingReader``), and both raise on a file whose writer was killed. So
records are parsed with mcap's own ``StreamReader``/``breakup_chunk``, and this module adds:

- *order in constant memory*: the file is cut into blocks (chunks) by the summary's chunk
  indexes, or in file order when there is none, and merged by
  :func:`vt_msgs_py.bag.channels.ordered`, which holds only the chunks overlapping in time;
- *truncation*: a file that ends inside a record (no footer, last chunk partial) yields every
  message of its complete chunks and then emits exactly one :class:`BagTruncatedWarning` naming
  the file and the byte offset where the readable part ends;
- *corruption*: bad magic, a record over ``record_size_limit``, a chunk that does not
  decompress, is of an unknown compression, disagrees with its size field or fails its CRC
  (checked here, with :mod:`vt_msgs_py.bag.crc`), or an index pointing outside the file raise
  :class:`BagError` naming the file and the byte offset (messages before it have been yielded
  already), except where :mod:`vt_msgs_py.bag.damage` reads on: a bad chunk that the intact
  chunk index locates is skipped with a warning, and a damaged summary makes the data section be
  scanned instead.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import IO, NamedTuple

import lz4.frame
import zstandard
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary

from vt_msgs_py.bag import damage
from vt_msgs_py.bag.channels import Block, ChannelInfo, Definitions, ordered
from vt_msgs_py.bag.crc import crc32
from vt_msgs_py.bag.message import BagMessage
from vt_msgs_py.bag.records import (
    CORRUPT,
    DEFAULT_RECORD_SIZE_LIMIT,
    MAGIC,
    BagTruncatedWarning,
    CountingReader,
    Truncated,
    explain,
)
from vt_msgs_py.errors import BagError


class FileSummary(NamedTuple):
    """Counts and spans of one file (log times in int nanoseconds; ``None`` without messages)."""

    channels: dict[int, ChannelInfo]
    counts: dict[int, int]
    start_ns: int | None
    end_ns: int | None
    metadata: list[dict[str, str]]


class McapFile:
    """One MCAP file of a bag, or a binary stream (seekable or not) holding one.

    :param source: a path, or an open binary stream holding a whole MCAP: a seekable one is read
        from its start (using the summary), a non-seekable one (a pipe) once, front to back, and
        only one of :meth:`messages` / :meth:`summary` can then be asked of it.
    :param record_size_limit: largest record or uncompressed chunk accepted, bytes.
    :param stats: counts what was skipped (see :mod:`vt_msgs_py.bag.damage`).
    """

    def __init__(
        self, source: str | Path | IO[bytes], *, record_size_limit: int = DEFAULT_RECORD_SIZE_LIMIT,
        stats: damage.ReadStats | None = None,
    ) -> None:
        self._source = source
        self.stats = stats
        self._damaged: str | None = None  # why the summary was not used (warned once per file)
        self.name = (
            str(source) if isinstance(source, (str, Path)) else str(getattr(source, 'name', '<stream>'))
        )
        self.limit = record_size_limit

    def messages(self, topics: frozenset[str] | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order (ties in file order), optionally only on ``topics``."""
        with self._open() as stream:
            defs = Definitions(self.name)
            yield from ordered(self._blocks(stream, defs, [], topics), defs, topics, self.name)

    def summary(self) -> FileSummary:
        """Channels, message counts and time span: from the summary section if it has
        statistics, else by reading every chunk (a crashed recording, or a writer that omits them)."""
        with self._open() as stream:
            summary = self._summary(stream)
            if summary is not None and summary.statistics is not None:
                defs = Definitions(self.name)
                defs.schemas.update(summary.schemas)
                defs.channels.update(summary.channels)
                stats = summary.statistics
                has = stats.message_count > 0
                stream.seek(0)
                try:
                    metadata = [
                        dict(m.metadata) for m in SeekingReader(stream).iter_metadata() if m.name == 'rosbag2'
                    ]
                except CORRUPT as exc:
                    raise BagError(f'{self.name}: unreadable metadata record: {exc}') from None
                channels = {cid: defs.info(cid, 0) for cid in defs.channels}
                return FileSummary(
                    channels,
                    dict(stats.channel_message_counts),
                    stats.message_start_time if has else None,
                    stats.message_end_time if has else None,
                    metadata,
                )
            defs = Definitions(self.name)
            metadata_records: list[Metadata] = []
            counts: dict[int, int] = {}
            start = end = None
            for _, offset, load in self._blocks(stream, defs, metadata_records):
                for _, record in load():
                    defs.info(record.channel_id, offset)
                    counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                    start = record.log_time if start is None else min(start, record.log_time)
                    end = record.log_time if end is None else max(end, record.log_time)
            channels = {cid: defs.info(cid, 0) for cid in defs.channels}
            metadata = [dict(m.metadata) for m in metadata_records if m.name == 'rosbag2']
            return FileSummary(channels, counts, start, end, metadata)

    @contextlib.contextmanager
    def _open(self) -> Iterator[IO[bytes]]:
        if isinstance(self._source, (str, Path)):
            try:
                stream = open(self._source, 'rb')  # noqa: SIM115 - closed below, across yields
            except OSError as exc:
                raise BagError(f'{self.name}: cannot open: {exc.strerror}') from None
            with stream:
                yield stream
        else:
            yield self._source

    def _seekable(self, stream: IO[bytes]) -> bool:
        try:
            return bool(stream.seekable())
        except (AttributeError, OSError, ValueError):
            return False

    def _summary(self, stream: IO[bytes]) -> Summary | None:
        """The summary section, or ``None`` when there is none to trust (then the file is scanned)."""
        if not self._seekable(stream):
            return None
        size = stream.seek(0, io.SEEK_END)
        stream.seek(0)
        head = stream.read(len(MAGIC))
        if head != MAGIC and not (len(head) < len(MAGIC) and MAGIC.startswith(head)):
            raise BagError(f'{self.name}: byte 0: not an MCAP file (magic {head[:8]!r})')
        if size < 2 * len(MAGIC) + 29:
            return None
        stream.seek(size - len(MAGIC))
        if stream.read(len(MAGIC)) != MAGIC:
            return None  # no footer: truncated or still being written; the scan will say which
        problem = damage.summary_damage(stream, size)
        stream.seek(0)
        try:
            summary = None if problem else SeekingReader(stream, record_size_limit=self.limit).get_summary()
        except CORRUPT as exc:
            problem = f'not valid MCAP: {explain(exc, self.limit)}'
        if problem:  # the data section is scanned up to its end, and fails where it is bad
            if self._damaged is None:
                damage.warn_damaged_summary(self.name, problem, self.stats)
            self._damaged = problem
            return None
        if summary is None:
            return None
        for index in summary.chunk_indexes:
            if index.chunk_start_offset < len(MAGIC) or index.chunk_start_offset + index.chunk_length > size:
                raise BagError(
                    f'{self.name}: chunk index points at bytes {index.chunk_start_offset}..'
                    f'{index.chunk_start_offset + index.chunk_length}, outside the file ({size} bytes)'
                )
        return summary

    def _blocks(
        self,
        stream: IO[bytes],
        defs: Definitions,
        metadata: list[Metadata],
        topics: frozenset[str] | None = None,
    ) -> Iterator[Block]:
        summary = self._summary(stream)
        if summary is not None and summary.chunk_indexes:
            defs.schemas.update(summary.schemas)
            defs.channels.update(summary.channels)
            yield from self._indexed_blocks(stream, summary, defs, topics)
        else:
            if self._seekable(stream):
                stream.seek(0)
            yield from self._scanned_blocks(stream, defs, metadata)

    def _indexed_blocks(
        self, stream: IO[bytes], summary: Summary, defs: Definitions, topics: frozenset[str] | None
    ) -> Iterator[Block]:
        indexes = sorted(summary.chunk_indexes, key=lambda c: (c.message_start_time, c.chunk_start_offset))
        for index in indexes:
            # With message indexes, a chunk holding none of the wanted topics is not even read.
            ids = index.message_index_offsets
            if (
                topics is not None
                and ids
                and not any(cid in summary.channels and summary.channels[cid].topic in topics for cid in ids)
            ):
                continue
            yield index.message_start_time, index.chunk_start_offset, _Loader(self, stream, index, defs)

    def skip_chunk(self, index: ChunkIndex, error: damage.CorruptChunkError) -> list[tuple[int, Message]]:
        """An indexed chunk that cannot be read: warned of, counted, and read as empty."""
        damage.skip_chunk(self.name, index, error, self.stats)
        return []

    def read_chunk_at(
        self, stream: IO[bytes], index: ChunkIndex, defs: Definitions
    ) -> list[tuple[int, Message]]:
        """Load and unpack the chunk a chunk index points at."""
        offset = index.chunk_start_offset
        stream.seek(offset)
        reader = CountingReader(stream, offset, self.limit)
        try:
            record = next(
                iter(
                    StreamReader(
                        reader, skip_magic=True, emit_chunks=True, record_size_limit=self.limit
                    ).records
                )
            )
        except Truncated as exc:
            raise damage.unreadable_indexed_chunk(
                self.name, index, stream, f'the chunk runs past the end of the file (byte {exc.offset})') from None
        except CORRUPT as exc:
            problem = f'not a valid chunk record: {explain(exc, self.limit)}'
            if index.chunk_length > self.limit:  # the chunk is that large: the limit refuses it, nothing is corrupt
                raise BagError(f'{self.name}: byte {offset}: {problem}') from None
            raise damage.unreadable_indexed_chunk(self.name, index, stream, problem) from None
        if not isinstance(record, Chunk) or reader.offset - offset != index.chunk_length:
            what = (f'a {type(record).__name__} record' if not isinstance(record, Chunk) else
                    f'a chunk record of {reader.offset - offset} bytes where the index says {index.chunk_length}')
            raise damage.unreadable_indexed_chunk(self.name, index, stream, f'the chunk index points at {what}')
        return self._unpack(record, offset, defs)

    def _unpack(self, chunk: Chunk, offset: int, defs: Definitions) -> list[tuple[int, Message]]:
        if chunk.uncompressed_size > self.limit:
            raise BagError(
                f'{self.name}: byte {offset}: chunk claims {chunk.uncompressed_size} bytes uncompressed, '
                f'over record_size_limit={self.limit}'
            )
        try:
            records = breakup_chunk(dataclasses.replace(chunk, compression='', data=self._checked_records(chunk)))
        except CORRUPT as exc:
            raise damage.CorruptChunkError(
                f'{self.name}: byte {offset}: corrupt {chunk.compression or "uncompressed"} chunk: {exc}'
            ) from None
        out = []
        for idx, record in enumerate(records):
            if isinstance(record, (Schema, Channel)):
                defs.add(record)
            elif isinstance(record, Message):
                out.append((idx, record))
        return out

    @staticmethod
    def _checked_records(chunk: Chunk) -> bytes:
        """A chunk's records, decompressed and checked against its size and CRC (0: not recorded).

        mcap's ``breakup_chunk`` would do the same with zlib's CRC, and read a chunk of an unknown
        compression as if it were uncompressed.

        :raises McapError: unknown compression, wrong size or CRC; the decompressor's errors.
        """
        if chunk.compression == 'zstd':
            records = zstandard.decompress(chunk.data, chunk.uncompressed_size)
        elif chunk.compression == 'lz4':
            records = lz4.frame.decompress(chunk.data)
        elif chunk.compression == '':
            records = chunk.data
        else:
            raise McapError(f'unknown compression {chunk.compression!r}')
        if len(records) != chunk.uncompressed_size:
            raise McapError(f'{len(records)} bytes of records, the chunk says {chunk.uncompressed_size}')
        if chunk.uncompressed_crc != 0 and crc32(records) != chunk.uncompressed_crc:
            raise McapError(f'CRC {crc32(records):#010x} of the records, the chunk says {chunk.uncompressed_crc:#010x}')
        return records

    def _scanned_blocks(
        self, stream: IO[bytes], defs: Definitions, metadata: list[Metadata]
    ) -> Iterator[Block]:
        """Walk the records front to back (no usable summary, or not seekable)."""
        reader = CountingReader(stream, 0, self.limit)
        try:
            head = reader.read(len(MAGIC))
        except Truncated as exc:
            self._warn_truncated(0, exc.offset, 0, 0)
            return
        if head != MAGIC:
            raise BagError(f'{self.name}: byte 0: not an MCAP file (magic {head!r})')
        records = iter(
            StreamReader(reader, skip_magic=True, emit_chunks=True, record_size_limit=self.limit).records
        )
        end = reader.offset
        chunks = messages = 0
        data_end = False
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except Truncated as exc:
                self._warn_truncated(end, exc.offset, chunks, messages)
                return
            except CORRUPT as exc:
                if data_end:  # the summary section (only an index) is damaged: every message was read
                    damage.warn_damaged_summary(self.name, f'byte {end}: {explain(exc, self.limit)}', self.stats)
                    return
                raise BagError(
                    f'{self.name}: byte {end}: not a valid MCAP record: {explain(exc, self.limit)}'
                ) from None
            offset, end = end, reader.offset
            if isinstance(record, DataEnd):
                data_end = True
                if self._damaged is not None:
                    return  # what follows is the summary already found damaged
            elif isinstance(record, (Schema, Channel)):
                defs.add(record)
            elif isinstance(record, Chunk):
                items = self._unpack(record, offset, defs)
                chunks += 1
                messages += len(items)
                yield record.message_start_time, offset, _Fixed(items)
            elif isinstance(record, Message):
                messages += 1
                yield record.log_time, offset, _Fixed([(0, record)])
            elif isinstance(record, Metadata):
                metadata.append(record)
            elif isinstance(record, Footer):
                self._check_trailing_magic(reader, chunks, messages)
                return

    def _check_trailing_magic(self, reader: CountingReader, chunks: int, messages: int) -> None:
        start = reader.offset
        try:
            tail = reader.read(len(MAGIC))
        except Truncated as exc:
            self._warn_truncated(start, exc.offset, chunks, messages)
            return
        if tail != MAGIC:
            raise BagError(
                f'{self.name}: byte {start}: the footer is not followed by the MCAP magic ({tail!r})'
            )

    def _warn_truncated(self, record_start: int, end: int, chunks: int, messages: int) -> None:
        where = (
            f'the file ends at byte {end}, inside a record that starts at byte {record_start}'
            if end > record_start
            else f'the file ends at byte {end}, between records'
        )
        warnings.warn(
            f'{self.name}: truncated: {where}, with no complete footer or summary (was the recorder '
            f'killed?); read {messages} messages from {chunks} complete chunks up to byte {record_start}, '
            f'anything after it is lost',
            BagTruncatedWarning,
            stacklevel=3,
        )


class _Fixed:
    """Loader of a block already in memory (scanned files read every chunk as they pass)."""

    def __init__(self, items: list[tuple[int, Message]]) -> None:
        self.items = items

    def __call__(self) -> list[tuple[int, Message]]:
        items, self.items = self.items, []
        return items


class _Loader:
    """Loader of an indexed chunk: reads it from disk only when the merge reaches its start time."""

    def __init__(self, file: McapFile, stream: IO[bytes], index: ChunkIndex, defs: Definitions) -> None:
        self.args = (stream, index, defs)
        self.file = file

    def __call__(self) -> list[tuple[int, Message]]:
        try:
            return self.file.read_chunk_at(*self.args)
        except damage.CorruptChunkError as exc:  # the index locates the next chunk: lose only this one
            return self.file.skip_chunk(self.args[1], exc)
