"""Streams (pipes, in-memory files), corrupt input, and constant memory on a large bag."""

from __future__ import annotations

import io
import os
import struct
import threading
import tracemalloc
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from vt_msgs_py.bag import (
    BagMetadata,
    BagTruncatedWarning,
    BagWarning,
    BagWriter,
    bag_info,
    open_bag,
    write_metadata,
)
from vt_msgs_py.errors import BagError
from vt_msgs_py.testing import shared_data
from vt_msgs_py.typestore import msg_class

T0 = 1_700_000_000_000_000_000
REAL = shared_data('mcap/rosbags_rs_test_bag_mcap/test_bag_mcap.mcap')


def compressed(t_ns: int, payload: bytes) -> object:
    header = msg_class('std_msgs/msg/Header')(
        stamp=msg_class('builtin_interfaces/msg/Time')(sec=t_ns // 10**9, nanosec=t_ns % 10**9),
        frame_id='wrist',
    )
    return msg_class('sensor_msgs/msg/CompressedImage')(
        header=header, format='jpeg', data=np.frombuffer(payload, dtype=np.uint8)
    )


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp('s') / 'small'
    rng = np.random.default_rng(1)
    with BagWriter(folder, max_chunk_duration_s=0.25) as bag:
        for i in range(120):
            t = T0 + i * 33_000_000
            bag.write('/camera/wrist/color/image_raw/compressed', compressed(t, rng.bytes(2000)), t)
            if i % 3 == 0:
                bag.write('/other', compressed(t + 1, b'x'), t + 1)
    return folder / 'small_0.mcap'


@pytest.fixture
def pipe_of() -> Iterator[object]:
    """Feed bytes through an OS pipe from a thread; yield the reading end (not seekable)."""
    threads = []

    def make(data: bytes) -> io.BufferedReader:
        r, w = os.pipe()

        def feed() -> None:
            with os.fdopen(w, 'wb') as out:
                out.write(data)

        thread = threading.Thread(target=feed, daemon=True)
        thread.start()
        threads.append(thread)
        return os.fdopen(r, 'rb')

    yield make
    for thread in threads:
        thread.join(timeout=10)


def as_tuples(messages: Iterator[object]) -> list[tuple]:
    return [tuple(m) for m in messages]


@pytest.mark.parametrize('source', ['ours', 'real'])
def test_bag_pipe_reads_in_one_pass_like_the_file(small_bag: Path, pipe_of: object, source: str) -> None:
    path = small_bag if source == 'ours' else REAL
    stream = pipe_of(path.read_bytes())
    assert not stream.seekable()
    with stream:
        got = as_tuples(open_bag(stream))
    assert got == as_tuples(open_bag(path)) and len(got) > 100
    assert [m[2] for m in got] == sorted(m[2] for m in got)


def test_bag_pipe_topic_filter_and_info(small_bag: Path, pipe_of: object) -> None:
    with pipe_of(small_bag.read_bytes()) as stream:
        assert [m.topic for m in open_bag(stream, topics=['/other'])] == ['/other'] * 40
    with pipe_of(small_bag.read_bytes()) as stream:
        info = bag_info(stream)
    assert info.message_count == 160 and info.topics['/other'].count == 40


def test_bag_truncated_pipe_warns_once(small_bag: Path, pipe_of: object) -> None:
    data = small_bag.read_bytes()
    with open(small_bag, 'rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    cut = chunks[3].chunk_start_offset + 50
    with warnings.catch_warnings(record=True) as caught, pipe_of(data[:cut]) as stream:
        warnings.simplefilter('always')
        got = list(open_bag(stream))
    assert len(caught) == 1 and caught[0].category is BagTruncatedWarning
    assert f'ends at byte {cut}' in str(caught[0].message)
    assert got and max(m.log_time_ns for m in got) <= chunks[2].message_end_time


def test_bag_seekable_stream(small_bag: Path) -> None:
    got = as_tuples(open_bag(io.BytesIO(small_bag.read_bytes()), topics='/other'))
    assert got == as_tuples(open_bag(small_bag, topics='/other'))


def test_bag_garbage_file_names_file_and_offset(tmp_path: Path) -> None:
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(BagError, match=r'junk\.mcap: byte 0: not an MCAP file'):
        list(open_bag(junk))
    with pytest.raises(BagError, match='not an MCAP file'), open(junk, 'rb') as stream:
        list(open_bag(io.BufferedReader(io.BytesIO(stream.read()))))


class _OneWay(io.RawIOBase):
    """In-memory bytes read like a pipe (not seekable), without a feeding thread to leave blocked."""

    def __init__(self, data: bytes) -> None:
        self._data = io.BytesIO(data)

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Any) -> int:
        return self._data.readinto(buffer)


def test_bag_corrupt_chunk_without_an_index_raises_after_yielding_what_precedes_it(
        small_bag: Path, tmp_path: Path) -> None:
    """Through a pipe there is no chunk index to find the next chunk by: the damage is an error
    (with the index, the chunk is skipped: test_bag_damage.py)."""
    data = bytearray(small_bag.read_bytes())
    with open(small_bag, 'rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    bad = chunks[2]
    middle = bad.chunk_start_offset + bad.chunk_length // 2
    data[middle : middle + 64] = bytes(64)  # zeroes inside the zstd frame
    got = []
    with pytest.raises(BagError, match=rf'byte {bad.chunk_start_offset}: corrupt zstd chunk'):
        for msg in open_bag(io.BufferedReader(_OneWay(bytes(data)))):
            got.append(msg)
    assert len(got) > 0 and max(m.log_time_ns for m in got) <= chunks[1].message_end_time


def test_bag_record_with_absurd_length_is_refused(small_bag: Path, tmp_path: Path) -> None:
    """A crash-truncated file followed by garbage: the bogus record's length exceeds the limit."""
    data = small_bag.read_bytes()
    with open(small_bag, 'rb') as f:
        first = make_reader(f).get_summary().chunk_indexes[0]
    end = first.chunk_start_offset + first.chunk_length + first.message_index_length
    path = tmp_path / 'bogus.mcap'
    path.write_bytes(data[:end] + b'\x06' + struct.pack('<Q', 2**40) + b'\x00' * 64)
    got = []
    with pytest.raises(BagError, match=rf'bogus\.mcap: byte {end}: .*exceeds limit'):
        for msg in open_bag(path):
            got.append(msg)
    assert len(got) == sum(1 for m in open_bag(small_bag) if m.log_time_ns <= first.message_end_time)


def test_bag_record_size_limit_refuses_large_records(small_bag: Path) -> None:
    with pytest.raises(BagError, match='small_0.mcap: byte .*record_size_limit=1000'):
        list(open_bag(small_bag, record_size_limit=1000))


def test_bag_reading_a_large_bag_holds_about_one_chunk(tmp_path: Path) -> None:
    """30 MB of 64 kB messages in 1 MiB chunks: the reader's peak memory stays a few chunks."""
    folder = tmp_path / 'large'
    payload = np.random.default_rng(3).bytes(64_000)
    with BagWriter(folder, compression='none') as bag:
        for i in range(480):
            t = T0 + i * 10_000_000
            bag.write_raw(
                '/blob',
                'sensor_msgs/msg/CompressedImage',
                b'\x00\x01\x00\x00' + payload[:-4] + struct.pack('<I', i),
                t,
            )
    size = (folder / 'large_0.mcap').stat().st_size
    assert size > 30e6
    for topics in (None, ['/blob']):
        tracemalloc.start()
        try:
            count = 0
            for msg in open_bag(folder, topics=topics):
                assert struct.unpack('<I', msg.data[-4:])[0] == count
                count += 1
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert count == 480
        assert peak < 8e6, f'peak {peak / 1e6:.1f} MB reading a {size / 1e6:.1f} MB bag'


def test_bag_missing_paths_give_bag_error(tmp_path: Path) -> None:
    with pytest.raises(BagError, match='no such bag'):
        open_bag(tmp_path / 'nothing')
    (tmp_path / 'dir').mkdir()
    with pytest.raises(BagError, match='no metadata.yaml and no .mcap file'):
        open_bag(tmp_path / 'dir')
    meta = tmp_path / 'meta'
    meta.mkdir()
    write_metadata(BagMetadata(0, 0, 0, (), ('meta_0.mcap',)), meta)
    with pytest.raises(BagError, match="relative_file_paths lists 'meta_0.mcap'"):
        open_bag(meta)


def test_bag_overlapping_chunks_without_index(tmp_path: Path, pipe_of: object) -> None:
    """A writer that went back in time: indexed, the file reads in exact order; streamed (no
    index), in file order where chunks overlap, with one BagWarning."""
    with BagWriter(tmp_path / 'back', max_chunk_duration_s=0.1) as bag:
        for i in list(range(50)) + list(range(25, 75)):
            t = T0 + i * 10_000_000
            bag.write('/c', compressed(t, bytes([i % 256])), t)
    path = tmp_path / 'back' / 'back_0.mcap'
    times = [m.log_time_ns for m in open_bag(path)]
    assert times == sorted(times) and len(times) == 100
    with warnings.catch_warnings(record=True) as caught, pipe_of(path.read_bytes()) as stream:
        warnings.simplefilter('always')
        streamed = [m.log_time_ns for m in open_bag(stream)]
    assert sorted(streamed) == times and streamed != times
    assert [w.category for w in caught] == [BagWarning]
    assert 'chunks overlap in log time' in str(caught[0].message)
