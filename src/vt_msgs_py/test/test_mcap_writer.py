"""Our MCAP writer writes what mcap's Writer writes for the same calls; only the zstd window differs."""

from __future__ import annotations

import dataclasses
import io
import sys
import zlib

import cv2
import lz4.frame
import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk, ChunkIndex, Footer, MetadataIndex, SummaryOffset
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from vt_msgs_py.bag.mcap_writer import ChunkCompressor, McapWriter

MCAP_COMPRESSION = {'': CompressionType.NONE, 'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}


def drive(writer: McapWriter | Writer, payloads: list[bytes]) -> None:
    """The calls BagWriter makes: schemas, channels, messages, a flush, a late channel, metadata."""
    writer.start(profile='ros2', library='test')
    image = writer.register_schema('sensor_msgs/msg/Image', 'ros2msg', b'uint32 height\n')
    joints = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'string[] name\n')
    cam = writer.register_channel('/camera/image_raw', 'cdr', image, {'offered_qos_profiles': 'x'})
    js = writer.register_channel('/joint_states', 'cdr', joints, {})
    for i, data in enumerate(payloads):
        # log times out of order inside a chunk, as a recorder receives them
        writer.add_message(cam if i % 3 else js, 1_000 + 10 * i - 5 * (i % 2), data, 999 + i, i)
        if i == len(payloads) // 2:
            writer.flush()
            late = writer.register_channel('/vt/taxels', 'cdr', joints, {'k': 'v'})
            writer.add_message(late, 5, b'\x00\x01\x00\x00late', 5, 0)
    writer.flush()
    writer.add_metadata('rosbag2', {'serialized_metadata': 'version: 9'})
    writer.finish()


def written(make: type, compression: str, payloads: list[bytes]) -> bytes:
    out = io.BytesIO()
    if make is Writer:
        drive(Writer(out, chunk_size=sys.maxsize, compression=MCAP_COMPRESSION[compression]), payloads)
    else:
        drive(McapWriter(out, compression, chunk_size=1 << 20), payloads)
    return out.getvalue()


def payloads() -> list[bytes]:
    rng = np.random.default_rng(4)
    return [b'\x00\x01\x00\x00' + rng.integers(0, 255, int(n), dtype=np.uint8).tobytes() for n in rng.integers(0, 5000, 12)]


def records(data: bytes) -> list[object]:
    """The file's records, each chunk replaced by its decompressed records (and its other fields)."""
    out: list[object] = []
    for record in StreamReader(io.BytesIO(data)).records:
        if isinstance(record, Chunk):
            raw = record.data
            if record.compression == 'zstd':
                raw = zstandard.ZstdDecompressor().decompress(record.data, max_output_size=record.uncompressed_size)
            elif record.compression == 'lz4':
                raw = lz4.frame.decompress(record.data)
            assert zlib.crc32(raw) == record.uncompressed_crc
            out.append((record.compression, record.message_start_time, record.message_end_time, record.uncompressed_size, raw))
        elif isinstance(record, ChunkIndex):  # positions and sizes follow the compressed sizes
            out.append(dataclasses.replace(
                record, chunk_start_offset=0, chunk_length=0, compressed_size=0,
                message_index_offsets=dict.fromkeys(record.message_index_offsets, 0)))
        elif isinstance(record, MetadataIndex):
            out.append(dataclasses.replace(record, offset=0))
        elif isinstance(record, SummaryOffset):
            out.append(dataclasses.replace(record, group_start=0))
        elif isinstance(record, Footer):
            out.append(type(record).__name__)
        else:
            out.append(record)
    return out


def test_uncompressed_files_are_byte_for_byte_what_mcap_writes() -> None:
    assert written(McapWriter, '', payloads()) == written(Writer, '', payloads())


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_compressed_files_hold_the_same_records_as_mcap_writes(compression: str) -> None:
    ours, theirs = written(McapWriter, compression, payloads()), written(Writer, compression, payloads())
    assert records(ours) == records(theirs)


@pytest.mark.parametrize('compression', ['zstd', 'lz4', ''])
def test_mcap_reader_reads_every_message_back_with_crcs_checked(compression: str) -> None:
    data = written(McapWriter, compression, payloads())
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    got = [(c.topic, m.log_time, m.sequence, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
    expected = [(c.topic, m.log_time, m.sequence, m.data)
                for _, c, m in make_reader(io.BytesIO(written(Writer, compression, payloads()))).iter_messages(log_time_order=False)]
    assert got == expected and len(got) == 13
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 13 and summary.statistics.chunk_count == 2
    assert summary.statistics.message_start_time == 5


def test_a_repeated_large_message_costs_only_its_differences() -> None:
    """A 2.7 MB frame and its overlay in one chunk: zstd's default window (2 MiB) cannot reach
    back to the frame, a window covering the chunk stores the overlay as a few references."""
    rng = np.random.default_rng(1)
    scene = cv2.GaussianBlur(rng.integers(0, 255, (720, 1280, 3), dtype=np.uint8), (0, 0), 2)
    frame = cv2.add(scene, rng.integers(0, 4, scene.shape, dtype=np.uint8))  # a camera's noise
    overlay = frame.copy()
    cv2.line(overlay, (300, 200), (700, 400), (0, 255, 255), 3, cv2.LINE_AA)
    chunk = bytearray(frame.tobytes() + overlay.tobytes())
    compress = ChunkCompressor('zstd', chunk_size=len(chunk))  # replay sizes chunks to the pair
    alone = len(compress(bytearray(frame.tobytes())))
    ours = compress(chunk)
    assert len(ours) < 1.05 * alone
    assert len(zstandard.compress(bytes(chunk))) > 1.9 * alone  # what mcap's writer stores
    assert zstandard.ZstdDecompressor().decompress(ours) == chunk


def test_window_covers_the_chunk_up_to_the_chunk_size_and_stays_in_what_decoders_accept() -> None:
    replay = ChunkCompressor('zstd', chunk_size=1 << 40)
    assert replay.window_log(1000) == replay.window_log(1 << 21) == 21  # level 3's own
    assert replay.window_log((1 << 21) + 1) == 22
    assert replay.window_log(5_529_600) == 23
    assert replay.window_log(1 << 40) == 27
    recorder = ChunkCompressor('zstd', chunk_size=1 << 20)  # a lone 1280x720 frame: zstd's own level
    assert recorder.window_log(2_764_900) == 21
    with pytest.raises(ValueError, match="compression must be one of"):
        ChunkCompressor('gzip', 1 << 20)
