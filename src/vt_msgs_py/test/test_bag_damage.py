"""Reading past damage in real recordings: flipped bytes in temp copies of the real Humble bag
(written by rosbag2) and of the sample recording (written by BagWriter)."""

from __future__ import annotations

import io
import re
import shutil
import warnings
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from vt_msgs_py.bag import (
    BagCorruptChunkWarning,
    BagSummaryWarning,
    ReadStats,
    bag_info,
    open_bag,
)
from vt_msgs_py.errors import BagError
from vt_msgs_py.testing import shared_data

HUMBLE = shared_data('mcap/rerun_rosbag2_humble_sensor_msgs')
SAMPLE = Path(__file__).parents[3] / 'data' / 'sample'


def _copy(bag: Path, folder: Path) -> Path:
    """A copy of the bag's (only) .mcap, bare: damage is done to the copy, never the original."""
    (source,) = bag.glob('*.mcap')
    folder.mkdir()
    return Path(shutil.copy(source, folder / source.name))


def _flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def _chunks(path: Path) -> list:
    with open(path, 'rb') as f:
        return sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def _read(path: Path | io.BufferedReader) -> tuple[list[tuple[str, int, bytes]], list[warnings.WarningMessage], ReadStats]:
    stats = ReadStats()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        got = [(m.topic, m.log_time_ns, bytes(m.data)) for m in open_bag(path, stats=stats)]
    return got, caught, stats


def _chunk_messages(path: Path, offset: int) -> set[tuple[int, bytes]]:
    """``(log time, data)`` of the messages in the chunk at ``offset``, by mcap's own reader."""
    with open(path, 'rb') as f:
        f.seek(offset)
        chunk = next(iter(StreamReader(f, skip_magic=True, emit_chunks=True).records))
    assert isinstance(chunk, Chunk)
    return {(r.log_time, bytes(r.data)) for r in breakup_chunk(chunk) if isinstance(r, Message)}


# The sample's chunks are zstd with CRCs: a byte flipped in the records fails them. The Humble
# bag's are uncompressed without a CRC (rosbag2's default there), where only the size field can
# tell: a flipped byte in it makes the records disagree with it.
@pytest.mark.parametrize(('bag', 'field'), [(SAMPLE, 'records'), (HUMBLE, 'size')], ids=['sample', 'humble'])
@pytest.mark.parametrize('which', [0, -1], ids=['first chunk', 'last chunk'])
def test_a_corrupt_chunk_is_skipped_and_the_rest_is_read(bag: Path, field: str, which: int, tmp_path: Path) -> None:
    path = _copy(bag, tmp_path / 'damaged')
    bad = _chunks(path)[which]
    lost = _chunk_messages(path, bad.chunk_start_offset)
    # a Chunk record: opcode (1), length (8), start and end time (8 + 8), uncompressed size (8), ...
    _flip(path, bad.chunk_start_offset + (bad.chunk_length // 2 if field == 'records' else 25))
    got, caught, stats = _read(path)
    want = [(m.topic, m.log_time_ns, bytes(m.data)) for m in open_bag(bag) if (m.log_time_ns, bytes(m.data)) not in lost]
    assert got == want and len(got) == bag_info(bag).message_count - len(lost) and lost
    assert [w.category for w in caught] == [BagCorruptChunkWarning]
    text = str(caught[0].message)
    assert text.startswith(f'{path}: byte {bad.chunk_start_offset}: corrupt ') and 'skipped this chunk' in text
    assert stats.skipped_chunks == 1 and stats.skipped == [(str(path), bad.chunk_start_offset)]
    assert stats.damaged_summaries == 0


@pytest.mark.parametrize('bag', [HUMBLE, SAMPLE], ids=['humble', 'sample'])
@pytest.mark.parametrize('from_end', [200, 30, 10], ids=['in the summary', 'footer summary_start', 'footer CRC'])
def test_a_damaged_summary_falls_back_to_scanning_the_data_section(bag: Path, from_end: int,
                                                                   tmp_path: Path) -> None:
    path = _copy(bag, tmp_path / 'damaged')
    _flip(path, path.stat().st_size - from_end)
    got, caught, stats = _read(path)
    assert got == [(m.topic, m.log_time_ns, bytes(m.data)) for m in open_bag(bag)]
    assert [w.category for w in caught] == [BagSummaryWarning], [str(w.message) for w in caught]
    assert str(caught[0].message).startswith(f'{path}: the summary section is damaged (')
    assert stats.damaged_summaries == 1 and stats.skipped_chunks == 0
    with pytest.warns(BagSummaryWarning):
        info = bag_info(path)  # counted by the scan, not from the damaged statistics
    original = bag_info(bag)
    assert (info.message_count, info.start_ns, info.end_ns) == (original.message_count, original.start_ns,
                                                                original.end_ns)
    # topics without messages are declared only in the summary (rosbag2 writes their channels there)
    assert {t: v.count for t, v in info.topics.items()} == {t: v.count for t, v in original.topics.items() if v.count}


def test_a_corrupt_chunk_behind_a_damaged_summary_is_still_an_error(tmp_path: Path) -> None:
    """Without a trusted index nothing locates the chunk after the bad one (its length field may
    be what is wrong): the scan stops with an error naming file and byte, after what precedes it."""
    path = _copy(SAMPLE, tmp_path / 'damaged')
    chunks = _chunks(path)
    _flip(path, path.stat().st_size - 200)
    _flip(path, chunks[2].chunk_start_offset + chunks[2].chunk_length // 2)
    got = []
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', BagSummaryWarning)
        with pytest.raises(BagError, match=rf'^{path}: byte {chunks[2].chunk_start_offset}: corrupt zstd chunk'):
            for message in open_bag(path):
                got.append(message)
    assert got and max(m.log_time_ns for m in got) <= chunks[1].message_end_time


def test_an_intact_recording_warns_of_nothing() -> None:
    for bag in (HUMBLE, SAMPLE):
        got, caught, stats = _read(bag)
        assert len(got) == bag_info(bag).message_count and caught == [] and stats == ReadStats()


# A Chunk record: opcode (1), record length (8), start and end time (8 + 8), uncompressed size (8),
# uncompressed CRC (4), then the compression name's length (4) and name: a flipped byte in a length
# makes the record unparseable, which used to end the read even though the index locates the next chunk.
@pytest.mark.parametrize(('bag', 'at', 'why'), [
    (SAMPLE, 1 + 8 + 8 + 8 + 8 + 4 + 2, 'not a valid chunk record|the chunk runs past the end'),
    (SAMPLE, 1 + 4, 'not a valid chunk record|the chunk runs past the end|the chunk index points at'),
    (HUMBLE, 1 + 8 + 8 + 8 + 8 + 4 + 1, 'not a valid chunk record|the chunk index points at'),
], ids=['sample compression length', 'sample record length', 'humble compression length'])
def test_a_chunk_with_a_damaged_header_is_skipped_by_its_index(bag: Path, at: int, why: str, tmp_path: Path) -> None:
    path = _copy(bag, tmp_path / 'damaged')
    bad = _chunks(path)[0]
    lost = _chunk_messages(path, bad.chunk_start_offset)
    _flip(path, bad.chunk_start_offset + at)
    got, caught, stats = _read(path)
    want = [(m.topic, m.log_time_ns, bytes(m.data)) for m in open_bag(bag) if (m.log_time_ns, bytes(m.data)) not in lost]
    assert got == want and lost
    assert [w.category for w in caught] == [BagCorruptChunkWarning], [str(w.message) for w in caught]
    text = str(caught[0].message)
    assert text.startswith(f'{path}: byte {bad.chunk_start_offset}: ') and 'skipped this chunk' in text
    assert re.search(why, text), text
    assert stats.skipped_chunks == 1


def test_an_in_memory_stream_with_a_damaged_chunk_header_is_read_like_the_file(tmp_path: Path) -> None:
    path = _copy(SAMPLE, tmp_path / 'damaged')
    bad = _chunks(path)[0]
    _flip(path, bad.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 2)
    from_file, _, _ = _read(path)
    stats = ReadStats()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        from_memory = [(m.topic, m.log_time_ns, bytes(m.data))
                       for m in open_bag(io.BytesIO(path.read_bytes()), stats=stats)]
    assert from_memory == from_file and stats.skipped_chunks == 1
    assert [w.category for w in caught] == [BagCorruptChunkWarning]
