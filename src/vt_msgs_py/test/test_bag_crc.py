"""Chunk CRCs: ISA-L's crc32 is zlib's, and the reader refuses records that do not match theirs
(skipping the chunk, with a warning, when the chunk index leads past it: test_bag_damage.py)."""

from __future__ import annotations

import re
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from vt_msgs_py.bag import BagCorruptChunkWarning, BagWriter, ReadStats, open_bag
from vt_msgs_py.bag.crc import crc32

T0 = 1_700_000_000_000_000_000


@pytest.mark.parametrize('size', [0, 1, 7, 64, 4095, 1 << 20, 921_613])
def test_crc32_is_zlibs_from_any_start_value(size: int) -> None:
    data = np.random.default_rng(size).bytes(size)
    assert crc32(data) == zlib.crc32(data)
    assert crc32(data, 0xDEADBEEF) == zlib.crc32(data, 0xDEADBEEF)
    assert crc32(memoryview(bytearray(data))) == zlib.crc32(data)


def blob_bag(folder: Path, compression: str) -> Path:
    """Eight chunks of four 50 kB random payloads each."""
    rng = np.random.default_rng(5)
    with BagWriter(folder, compression=compression, chunk_size=200_000) as bag:
        for i in range(32):
            bag.write_raw('/blob', 'sensor_msgs/msg/CompressedImage', rng.bytes(50_000), T0 + i * 10_000_000)
    return folder / f'{folder.name}_0.mcap'


def chunk_indexes(path: Path) -> list:
    with open(path, 'rb') as f:
        return make_reader(f).get_summary().chunk_indexes


def refused_chunk(original: Path, path: Path, k: int, pattern: str) -> None:
    """Reading ``path`` (a damaged copy of ``original``) refuses its chunk ``k`` (one warning
    matching ``pattern``, counted) and yields the messages of every other chunk, unchanged."""
    stats = ReadStats()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        got = [(m.log_time_ns, bytes(m.data)) for m in open_bag(path, stats=stats)]
    bad = chunk_indexes(original)[k]
    want = [(m.log_time_ns, bytes(m.data)) for m in open_bag(original)
            if not bad.message_start_time <= m.log_time_ns <= bad.message_end_time]
    assert got == want and len(got) == 28
    assert [w.category for w in caught] == [BagCorruptChunkWarning] and re.search(pattern, str(caught[0].message))
    assert stats.skipped_chunks == 1 and stats.skipped == [(str(path), bad.chunk_start_offset)]


def test_flipped_byte_in_uncompressed_records_fails_the_crc_after_the_chunks_before(tmp_path: Path) -> None:
    path = blob_bag(tmp_path / 'plain', 'none')
    data = bytearray(path.read_bytes())
    bad = chunk_indexes(path)[2]
    middle = bad.chunk_start_offset + bad.chunk_length // 2  # inside a payload: records keep their shape
    data[middle] ^= 0x01
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(bytes(data))
    refused_chunk(path, broken, 2, rf'broken\.mcap: byte {bad.chunk_start_offset}: corrupt uncompressed chunk: CRC')


def test_unknown_chunk_compression_is_refused_not_read_as_plain(tmp_path: Path) -> None:
    path = blob_bag(tmp_path / 'z', 'zstd')
    data = path.read_bytes()
    first = chunk_indexes(path)[0].chunk_start_offset
    at = data.index(b'zstd', first)
    odd = tmp_path / 'odd.mcap'
    odd.write_bytes(data[:at] + b'zstx' + data[at + 4 :])
    refused_chunk(path, odd, 0, rf"odd\.mcap: byte {first}: corrupt zstx chunk: unknown compression 'zstx'")


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_written_chunks_pass_the_crc_check(tmp_path: Path, compression: str) -> None:
    path = blob_bag(tmp_path / compression, compression)
    with open(path, 'rb') as f:
        assert sum(1 for _ in make_reader(f, validate_crcs=True).iter_messages()) == 32
    assert len(list(open_bag(path))) == 32


def _chunk_fields(path: Path, k: int) -> tuple[bytes, int, int, int]:
    """The file's bytes, the chunk's offset, and where its uncompressed size and CRC fields are."""
    start = chunk_indexes(path)[k].chunk_start_offset
    # a Chunk record: opcode (1), length (8), start and end time (8 + 8), uncompressed size (8), CRC (4), ...
    return path.read_bytes(), start, start + 25, start + 33


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_a_chunk_whose_size_field_lies_is_refused(tmp_path: Path, compression: str) -> None:
    """mcap's own reader ignores the size field of lz4 and plain chunks; a chunk that disagrees
    with its own records is corrupt all the same (a reader that sizes its buffer by the field
    would cut records or read past them), so it is refused whatever its compression."""
    path = blob_bag(tmp_path / compression, compression)
    data, start, size_at, _ = _chunk_fields(path, 1)
    size = int.from_bytes(data[size_at : size_at + 8], 'little')
    lying = tmp_path / 'lying.mcap'
    lying.write_bytes(data[:size_at] + (size - 8).to_bytes(8, 'little') + data[size_at + 8 :])
    name = {'none': 'uncompressed'}.get(compression, compression)
    refused_chunk(path, lying, 1, rf'lying\.mcap: byte {start}: corrupt {name} chunk: .*')


def test_a_chunk_without_a_crc_is_read_unchecked_as_the_format_says(tmp_path: Path) -> None:
    """CRC 0 means "not computed" (MCAP spec): such a chunk is read, even one whose bytes changed."""
    path = blob_bag(tmp_path / 'plain', 'none')
    data, start, _, crc_at = _chunk_fields(path, 1)
    bad = bytearray(data[:crc_at] + bytes(4) + data[crc_at + 4 :])
    bad[start + chunk_indexes(path)[1].chunk_length // 2] ^= 0x01
    unchecked = tmp_path / 'unchecked.mcap'
    unchecked.write_bytes(bytes(bad))
    got = [bytes(m.data) for m in open_bag(unchecked)]
    want = [bytes(m.data) for m in open_bag(path)]
    assert len(got) == 32 and sum(g != w for g, w in zip(got, want, strict=True)) == 1


def test_a_corrupt_lz4_chunk_names_the_file_and_offset(tmp_path: Path) -> None:
    path = blob_bag(tmp_path / 'lz4', 'lz4')
    data, start, _, _ = _chunk_fields(path, 2)
    middle = start + chunk_indexes(path)[2].chunk_length // 2
    broken = tmp_path / 'broken.mcap'
    broken.write_bytes(data[:middle] + bytes(64) + data[middle + 64 :])
    refused_chunk(path, broken, 2, rf'broken\.mcap: byte {start}: corrupt lz4 chunk')
