"""A recorder killed mid-write leaves a bag that reads up to its last complete chunk, with one warning.

The first test is a real crash: a child process records in real time and is SIGKILLed. The
others cut finished files at chosen offsets (every kind of place a crash can stop a file) and
snapshot a live writer's file, to check the exact set of messages and the one-second bound.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import ChunkIndex

from vt_msgs_py.bag import BagTruncatedWarning, BagWriter, bag_info, open_bag
from vt_msgs_py.typestore import msg_class

T0 = 1_700_000_000_000_000_000


def header(t_ns: int) -> object:
    return msg_class('std_msgs/msg/Header')(
        stamp=msg_class('builtin_interfaces/msg/Time')(sec=t_ns // 10**9, nanosec=t_ns % 10**9),
        frame_id='base',
    )


def joint_state(t_ns: int) -> object:
    return msg_class('sensor_msgs/msg/JointState')(
        header=header(t_ns), name=['joint1', 'joint2'], position=np.array([t_ns % 1000 * 1e-3, 0.5]),
        velocity=np.zeros(2), effort=np.zeros(2),
    )  # fmt: skip


def image(t_ns: int) -> object:
    rng = np.random.default_rng(t_ns % 2**32)
    return msg_class('sensor_msgs/msg/Image')(
        header=header(t_ns), height=48, width=64, encoding='rgb8', is_bigendian=0, step=192,
        data=rng.integers(0, 255, 48 * 64 * 3, dtype=np.uint8),
    )  # fmt: skip


def child_main(folder: str, log_path: str) -> None:
    """Record /joint_states at 200 Hz and /cam at 5 Hz on the wall clock until killed.

    About 60 kB/s: a 256 KiB chunk would take 4 s to fill, so chunks close on the time bound.
    """
    bag = BagWriter(folder, chunk_size=256 * 1024, max_chunk_duration_s=1.0)
    bag.open()
    start = time.monotonic()
    with open(log_path, 'w', buffering=1) as log:
        for i in range(200 * 60):
            t = time.time_ns()
            # logged *before* writing: every logged message was at least handed to the writer
            topics = ['/joint_states'] + (['/cam'] if i % 40 == 0 else [])
            for topic in topics:
                log.write(f'{topic} {t}\n')
                bag.write(topic, joint_state(t) if topic == '/joint_states' else image(t), t)
            time.sleep(max(0.0, start + (i + 1) / 200 - time.monotonic()))
    os._exit(0)  # never finish(): only a kill should end this process


def test_bag_sigkill_mid_recording_keeps_all_but_the_last_second(tmp_path: Path) -> None:
    folder, log_path = tmp_path / 'crashed', tmp_path / 'written.log'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    child = subprocess.Popen([sys.executable, __file__, 'child', str(folder), str(log_path)], env=env)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            lines = log_path.read_text().splitlines() if log_path.exists() else []
            if len(lines) > 2 and int(lines[-2].split()[1]) - int(lines[0].split()[1]) > 2.7e9:
                break
            time.sleep(0.05)
        else:
            pytest.fail('the recording child did not get going')
        child.send_signal(signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
    assert child.returncode == -signal.SIGKILL
    written = [
        (line.split()[0], int(line.split()[1])) for line in log_path.read_text().splitlines() if ' ' in line
    ]
    assert not (folder / 'metadata.yaml').exists()
    (path,) = folder.glob('*.mcap')

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        got = [(m.topic, m.log_time_ns) for m in open_bag(folder)]  # folder without metadata: globbed
        for m in open_bag(folder, topics=['/cam']):
            assert m.decode().width == 64
    truncated = [w for w in caught if issubclass(w.category, BagTruncatedWarning)]
    assert len(truncated) == 2  # one per read of the file
    assert str(path) in str(truncated[0].message) and 'byte' in str(truncated[0].message)

    # every message of every complete chunk, by mcap's own reader (which raises at the cut)
    oracle = []
    with open(path, 'rb') as stream, pytest.raises(McapError):
        for _, channel, message in NonSeekingReader(stream).iter_messages(log_time_order=False):
            oracle.append((channel.topic, message.log_time))
    assert sorted(got, key=lambda e: (e[1], e[0])) == sorted(oracle, key=lambda e: (e[1], e[0]))
    assert [t for _, t in got] == sorted(t for _, t in got)
    assert set(got) <= set(written)
    assert len({c for c, _ in got}) == 2 and len(got) > 200
    # the crash lost at most about a second: everything written 1.2 s before the last write is there
    last = max(t for _, t in written)
    assert {m for m in written if m[1] < last - 1.2e9} <= set(got)
    with pytest.warns(BagTruncatedWarning):
        assert bag_info(folder).message_count == len(got)


def finished_bag(folder: Path) -> tuple[Path, list[tuple[str, int]]]:
    """A finished bag of 10 chunks (one per 0.5 s of log time) with two topics."""
    written = []
    with BagWriter(folder, max_chunk_duration_s=0.5) as bag:
        for i in range(250):
            t = T0 + i * 20_000_000
            bag.write('/joint_states', joint_state(t), t)
            written.append(('/joint_states', t))
            if i % 5 == 0:
                bag.write('/cam', image(t), t)
                written.append(('/cam', t))
    return folder / f'{folder.name}_0.mcap', written


def read_with_warnings(path: Path) -> tuple[list[tuple[str, int]], list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        got = [(m.topic, m.log_time_ns) for m in open_bag(path)]
    return got, caught


def test_bag_truncated_at_every_kind_of_offset(tmp_path: Path) -> None:
    path, written = finished_bag(tmp_path / 'full')
    data = path.read_bytes()
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None and len(summary.chunk_indexes) == 10
    chunks = summary.chunk_indexes
    k = chunks[4]

    def end_of(index: ChunkIndex) -> int:
        return index.chunk_start_offset + index.chunk_length

    cuts = {
        'empty': 0,
        'in the magic': 5,
        'in the header': 12,
        'in the first chunk': chunks[0].chunk_start_offset + 100,
        'right after chunk 4': k.chunk_start_offset + k.chunk_length,
        'in the middle of chunk 4': k.chunk_start_offset + k.chunk_length // 2,
        'in the message index after chunk 4': end_of(k) + k.message_index_length // 2,
        'after chunk 9 and its index': end_of(chunks[9]) + chunks[9].message_index_length,
        'in the summary': len(data) - 200,
        'in the trailing magic': len(data) - 3,
    }  # fmt: skip
    for what, cut in cuts.items():
        cut_path = tmp_path / f'cut_{cut}.mcap'
        cut_path.write_bytes(data[:cut])
        complete = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
        last_time = complete[-1].message_end_time if complete else -1
        expected = [m for m in written if m[1] <= last_time]
        got, caught = read_with_warnings(cut_path)
        assert sorted(got, key=lambda e: (e[1], e[0])) == sorted(expected, key=lambda e: (e[1], e[0])), what
        assert len(caught) == 1 and caught[0].category is BagTruncatedWarning, (what, caught)
        text = str(caught[0].message)
        assert str(cut_path) in text and f'ends at byte {cut}' in text, (what, text)
    # the same file untouched: no warning at all
    got, caught = read_with_warnings(path)
    assert len(got) == len(written) and caught == []


def test_bag_live_writer_keeps_at_most_one_second_unwritten(tmp_path: Path) -> None:
    """Snapshots of the file a writer is still writing (what a crash would leave) hold every
    message older than max_chunk_duration_s; with the time bound off they hold nothing."""
    for duration, bounded in ((1.0, True), (1e6, False)):
        folder = tmp_path / f'live_{bounded}'
        bag = BagWriter(folder, chunk_size=2**30, max_chunk_duration_s=duration)
        bag.open()
        for i in range(600):  # 6 s of log time at 100 Hz, ~100 bytes each: far below any chunk size
            t = T0 + i * 10_000_000
            bag.write('/joint_states', joint_state(t), t)
            if i % 100 == 99:
                snapshot = tmp_path / f'snap_{bounded}_{i}.mcap'
                shutil.copyfile(bag.path, snapshot)
                got, caught = read_with_warnings(snapshot)
                assert len(caught) == 1 and caught[0].category is BagTruncatedWarning
                if bounded:
                    assert {T0 + j * 10_000_000 for j in range(i + 1) if j * 10_000_000 <= t - T0 - 1e9} <= {
                        ts for _, ts in got
                    }
                    assert len(got) >= i + 1 - 100
                else:
                    assert got == []
        bag.finish()
        assert bag_info(folder).message_count == 600


if __name__ == '__main__' and len(sys.argv) == 4 and sys.argv[1] == 'child':
    child_main(sys.argv[2], sys.argv[3])
