"""The MCAP writer under :class:`~vt_msgs_py.bag.writer.BagWriter`: mcap's records, our chunks.

mcap's Python ``Writer`` compresses every chunk with ``zstandard.compress`` at zstd's default
level and default window. A chunk of camera frames is where that shows: the window (2 MiB at
level 3, less for small inputs) cannot reach from an overlay back to the frame it was drawn on
once a frame is over about a megabyte, so a 1280x720 overlay is stored as a full second image
(``benchmarks/bench_bag_writer.py``: 3.8 MB and 22.8 ms a pair, where this writer takes 2.0 MB
and 12.2 ms). Here each chunk is compressed at the same level with a window that covers the
chunk (up to the writer's chunk size), so a message that repeats an earlier one in its chunk
costs only its differences, at any frame size. Messages are appended to one buffer, compressed
from it and written without intermediate copies; chunk CRCs come from ISA-L
(:mod:`vt_msgs_py.bag.crc`), in under a tenth of zlib's time.

Everything else is mcap's: the record classes (:mod:`mcap.records`) write the header, summary,
indexes and footer, and the file is what mcap's ``Writer`` writes for the same calls, record for
record (schemas and channels inside the chunk in use, message indexes after each chunk, chunk
CRCs, statistics, summary offsets; the data-section CRC is left 0, as mcap's default) -- only
the compressed bytes of a chunk differ. The test suite checks that equality, and reads the
files back with mcap's reader, rosbags and mcap-ros2-support.
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Callable
from typing import IO

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

from vt_msgs_py.bag.crc import crc32

#: zstd's default level, as mcap's writer uses: the same ratio, only the window differs
ZSTD_LEVEL = 3
#: zstd decoders accept windows up to 2**27 bytes without being told to (ZSTD_WINDOWLOG_LIMIT_DEFAULT)
_MAX_WINDOW_LOG = 27
#: a 16 MiB hash table at most (reached from 32 MiB chunks on)
_MAX_HASH_LOG = 22
COMPRESSIONS = ('zstd', 'lz4', '')

_MESSAGE_HEADER = struct.Struct('<BQHIQQ')  # opcode, record length, channel, sequence, log, publish
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_CHUNK_HEADER = struct.Struct('<BQQQQI')  # opcode, record length, start, end, uncompressed size, crc
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_INDEX_HEADER = struct.Struct('<BQHI')  # opcode, record length, channel, records length


class ChunkCompressor:
    """Compresses chunks as MCAP names them (``'zstd'``, ``'lz4'``, ``''``).

    zstd gets a window reaching back over the writer's ``chunk_size`` (what its caller sized a
    chunk to hold: replay sizes it to a frame and its overlay), so that a message can be stored
    as a reference to an earlier one of its chunk, and a hash table grown with the window (by
    as many bits), so that the positions of the earlier message are still in it when the
    repeat comes (with the window alone, a 1280x720 overlay found its frame only in patches:
    2.5 MB a pair instead of 1.9). A writer with chunks of zstd's default window or less (the
    recorder's 1 MiB) keeps the level's own window and table: a larger table costs time
    (20-30 % on 3-8 MB chunks) and only repeats pay it back. Compressors are kept per window
    size, since a zstd context is worth reusing.

    :param chunk_size: the writer's chunk size, bytes (chunks close once they reach it).
    """

    def __init__(self, compression: str, chunk_size: int, level: int = ZSTD_LEVEL) -> None:
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}")
        self.compression = compression
        self.chunk_size = chunk_size
        self.level = level
        self._zstd: dict[int, zstandard.ZstdCompressor] = {}
        defaults = zstandard.ZstdCompressionParameters.from_level(level)
        self._default_window_log = defaults.window_log
        self._default_hash_log = defaults.hash_log

    def window_log(self, size: int) -> int:
        """log2 of the zstd window for a chunk of ``size`` bytes: covering the chunk up to the
        writer's chunk size, never below the level's own."""
        reach = max(min(size, self.chunk_size), 1)
        return min(_MAX_WINDOW_LOG, max(self._default_window_log, (reach - 1).bit_length()))

    def __call__(self, data: bytearray) -> bytes | bytearray:
        if self.compression == 'zstd':
            return self._zstd_for(len(data)).compress(data)
        if self.compression == 'lz4':
            return lz4.frame.compress(data)
        return data

    def _zstd_for(self, size: int) -> zstandard.ZstdCompressor:
        log = self.window_log(size)
        compressor = self._zstd.get(log)
        if compressor is None:
            hash_log = min(_MAX_HASH_LOG, self._default_hash_log + log - self._default_window_log)
            params = zstandard.ZstdCompressionParameters.from_level(self.level, window_log=log, hash_log=hash_log)
            compressor = self._zstd[log] = zstandard.ZstdCompressor(compression_params=params)
        return compressor


class McapWriter:
    """Writes one chunked MCAP file to a binary stream (the subset of mcap's ``Writer`` we use).

    Chunks close only when :meth:`flush` (or :meth:`finish`) is called: the caller decides by
    size and by time span. Not thread-safe; one writer per stream.

    :param stream: a binary stream positioned at its start (``tell()`` gives file offsets).
    :param compression: ``'zstd'``, ``'lz4'`` or ``''`` (none).
    :param chunk_size: the size at which the caller closes chunks, bytes (sizes zstd's window).
    """

    def __init__(self, stream: IO[bytes], compression: str = 'zstd', chunk_size: int = 1 << 20) -> None:
        self._stream = stream
        self._compress: Callable[[bytearray], bytes | bytearray] = ChunkCompressor(compression, chunk_size)
        self._compression = compression
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._metadata_indexes: list[MetadataIndex] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._counts: dict[int, int] = {}
        self._messages = 0
        self._metadata = 0
        # the open chunk: its records, and per channel the (log time, offset) of its messages
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_start = 0
        self._chunk_end = 0
        self._index: dict[int, list[int]] = {}

    # --- the data section ----------------------------------------------------------------------
    def start(self, profile: str, library: str) -> None:
        """Write the magic and the header record."""
        self._stream.write(MCAP0_MAGIC)
        self._write_record(Header(profile, library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """A new schema (written into the open chunk); returns its id, counting from 1."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas[schema.id] = schema
        self._chunk += _record_bytes(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        """A new channel (written into the open chunk); returns its id, counting from 1."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=metadata,
        )
        self._channels[channel.id] = channel
        self._chunk += _record_bytes(channel)
        return channel.id

    def add_message(
        self, channel_id: int, log_time: int, data: bytes | bytearray, publish_time: int, sequence: int = 0
    ) -> int:
        """Append a message record to the open chunk (``data`` is copied in at once).

        :returns: the offset of the copy of ``data`` in the open chunk (see :meth:`chunk_view`).
        """
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index += (log_time, len(chunk))
        chunk += _MESSAGE_HEADER.pack(
            Opcode.MESSAGE, _MESSAGE_FIELDS + len(data), channel_id, sequence, log_time, publish_time
        )
        offset = len(chunk)
        chunk += data
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = log_time
        else:
            self._chunk_start = min(self._chunk_start, log_time)
            self._chunk_end = max(self._chunk_end, log_time)
        self._chunk_messages += 1
        self._messages += 1
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        return offset

    def chunk_view(self, offset: int, size: int) -> memoryview:
        """A writable view of ``size`` bytes of the open chunk from ``offset`` (as :meth:`add_message` returned).

        Edits through it are what the chunk compresses. Release it before the chunk grows again,
        and check :meth:`chunk_held_elsewhere` then: an array made on it may outlive the view
        without locking the chunk (``np.ndarray(buffer=view)`` keeps the chunk, not the view).
        """
        return memoryview(self._chunk)[offset : offset + size]

    def chunk_held_elsewhere(self) -> bool:
        """Whether anything besides this writer references the open chunk (an array left on a view of it).

        Growing the chunk moves it in memory: such an array would then point at freed memory.
        """
        return sys.getrefcount(self._chunk) > 2  # the attribute and the call's argument

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record, written outside chunks (the open chunk stays open)."""
        offset = self._stream.tell()
        length = self._write_record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))
        self._metadata += 1

    @property
    def chunk_message_count(self) -> int:
        """Messages in the open chunk."""
        return self._chunk_messages

    def flush(self) -> None:
        """Close the open chunk (if it holds a message) and flush the stream."""
        self._close_chunk()
        self._stream.flush()

    def _close_chunk(self) -> None:
        if self._chunk_messages == 0:
            return
        records = self._chunk
        compressed = self._compress(records)
        name = self._compression.encode()
        stream = self._stream
        start = stream.tell()
        body = 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(compressed)
        stream.write(
            _CHUNK_HEADER.pack(
                Opcode.CHUNK, body, self._chunk_start, self._chunk_end, len(records), crc32(records)
            )
            + _U32.pack(len(name))
            + name
            + _U64.pack(len(compressed))
        )
        stream.write(compressed)
        index_start = stream.tell()
        offsets: dict[int, int] = {}
        indexes = bytearray()
        for channel_id, flat in self._index.items():
            offsets[channel_id] = index_start + len(indexes)
            indexes += _INDEX_HEADER.pack(Opcode.MESSAGE_INDEX, 2 + 4 + 8 * len(flat), channel_id, 8 * len(flat))
            indexes += struct.pack(f'<{len(flat)}Q', *flat)
        stream.write(indexes)
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_start,
                message_end_time=self._chunk_end,
                chunk_start_offset=start,
                chunk_length=9 + body,
                message_index_offsets=offsets,
                message_index_length=len(indexes),
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=len(records),
            )
        )
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._index = {}

    # --- the summary ---------------------------------------------------------------------------
    def finish(self) -> None:
        """Close the chunk, write data end, summary, summary offsets, footer and magic; flush.

        The stream is left open (the caller fsyncs and closes it).
        """
        self._close_chunk()
        self._write_record(DataEnd(0))
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []
        chunks = self._chunk_indexes  # every message is in one: the file's span is theirs
        statistics = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=dict(self._counts),
            chunk_count=len(self._chunk_indexes),
            message_count=self._messages,
            message_end_time=max((c.message_end_time for c in chunks), default=0),
            message_start_time=min((c.message_start_time for c in chunks), default=0),
            metadata_count=self._metadata,
            schema_count=len(self._schemas),
        )
        groups = (
            (Opcode.SCHEMA, list(self._schemas.values())),
            (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        )
        for opcode, records in groups:  # every group gets an offset, empty ones too (as mcap does)
            group_start = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(opcode, summary_start + group_start, summary.count - group_start))
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        footer_head = struct.pack('<BQQQ', Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start)
        crc = crc32(footer_head, crc32(data))
        self._stream.write(data)
        self._write_record(Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc))
        self._stream.write(MCAP0_MAGIC)
        self._stream.flush()

    def _write_record(self, record: Header | Metadata | DataEnd | Footer) -> int:
        """Write one record outside chunks; returns its length in bytes."""
        data = _record_bytes(record)
        self._stream.write(data)
        return len(data)


def _record_bytes(record: Header | Metadata | DataEnd | Footer | Schema | Channel) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()
