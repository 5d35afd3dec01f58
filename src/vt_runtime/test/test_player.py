"""Playing real MCAP recordings into the executor: timing, streaming, lazy decoding, remaps."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest

from vt_msgs_py.bag import BagWriter, bag_info, open_bag
from vt_msgs_py.typestore import new_message
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import Executor
from vt_runtime.player import Player
from vt_runtime.recorder import Recorder

SAMPLE = Path(__file__).parents[3] / 'data' / 'sample'
T0 = 1_700_000_000_000_000_000


@pytest.fixture(scope='module')
def sample() -> Path:
    if not (SAMPLE / 'metadata.yaml').is_file():
        pytest.fail(f'the sample recording is missing at {SAMPLE}: run `make sample`')
    return SAMPLE


def _strings_bag(folder: Path, topics: dict[str, list[int]], garbage_at: int | None = None) -> Path:
    """A small bag of std_msgs/String: ``{topic: [log times, ns]}``; data says topic and time."""
    with BagWriter(folder) as bag:
        events = sorted((t, topic) for topic, times in topics.items() for t in times)
        for stamp, topic in events:
            if stamp == garbage_at:
                bag.write_raw(topic, 'std_msgs/msg/String', b'\x00\x01\x00\x00\xff\xff\xff\x7f', stamp)
            else:
                bag.write(topic, new_message('std_msgs/msg/String', data=f'{topic}@{stamp}'), stamp)
    return folder


def _listen(ex: Executor, topic: str, msg_type: str = 'std_msgs/msg/String') -> list[tuple[int, Any]]:
    got: list[tuple[int, Any]] = []
    ex.create_context(f'listener{len(topic)}').create_subscription(
        msg_type, topic, lambda m: got.append((ex.now_ns(), m)), SENSOR_DATA)
    return got


def test_each_message_arrives_at_its_log_time_on_the_bag_clock(sample: Path) -> None:
    info = bag_info(sample)
    ex = Executor(start_ns=info.start_ns)
    joints = _listen(ex, '/joint_states', 'sensor_msgs/msg/JointState')
    taxels = _listen(ex, '/vt/taxels', 'vt_msgs/msg/TaxelArray')
    player = Player(ex, sample)
    assert player.play()
    expected = [m.log_time_ns for m in open_bag(sample, topics=['/joint_states'])]
    assert [t for t, _ in joints] == expected and len(expected) == 300
    assert len(taxels) == 150 and taxels[0][1].pads == ['left', 'right']
    assert player.decoded == 450 and player.skipped == 780 - 450 and player.copied_raw == 0
    assert player.done and ex.now_ns() >= info.end_ns


def test_the_bag_is_read_as_the_clock_advances(sample: Path) -> None:
    info = bag_info(sample)
    ex = Executor(start_ns=info.start_ns)
    _listen(ex, '/joint_states', 'sensor_msgs/msg/JointState')
    player = Player(ex, sample, lookahead_s=0.1)
    player.start()
    times = [m.log_time_ns for m in open_bag(sample)]
    for fraction in (0.25, 0.5, 0.75):
        ex.spin_until(lambda f=fraction: ex.now_ns() >= info.start_ns + f * info.duration_ns, 10.0)
        horizon = ex.now_ns() + int(0.1e9)
        assert player.read <= sum(1 for t in times if t <= horizon) + 1
        assert player.read >= sum(1 for t in times if t <= ex.now_ns())
    assert player.play()


def test_recording_a_replay_copies_every_message_byte_for_byte(sample: Path, tmp_path: Path) -> None:
    info = bag_info(sample)
    ex = Executor(start_ns=info.start_ns)
    _listen(ex, '/vt/taxels', 'vt_msgs/msg/TaxelArray')  # decoded and delivered: still written from its bytes
    recorder = Recorder(ex, tmp_path / 'copy')
    player = Player(ex, sample, recorder=recorder)
    assert player.play()
    recorder.finish()
    assert player.decoded == 150 and player.copied_raw == 630
    source = [(m.topic, m.msgtype, m.log_time_ns, m.data) for m in open_bag(sample)]
    copy = [(m.topic, m.msgtype, m.log_time_ns, m.data) for m in open_bag(tmp_path / 'copy')]
    assert sorted(copy) == sorted(source)
    copied = bag_info(tmp_path / 'copy')
    assert {t: (v.msgtype, v.count, v.qos) for t, v in copied.topics.items()} == {
        t: (v.msgtype, v.count, v.qos) for t, v in info.topics.items()}


def test_topic_filter_and_remap(tmp_path: Path) -> None:
    bag = _strings_bag(tmp_path / 'b', {'/a': [T0, T0 + 10], '/b': [T0 + 5]})
    ex = Executor(start_ns=T0)
    renamed = _listen(ex, '/renamed')
    plain_b = _listen(ex, '/b')
    player = Player(ex, bag, topics=['/a'], remap={'/a': '/renamed'})
    # the played topic joins the graph under its new name (a recorder discovering topics sees it)
    assert ('/renamed', ['std_msgs/msg/String']) in ex.create_context('tool').get_topic_names_and_types()
    assert player.play()
    assert [(t, m.data) for t, m in renamed] == [(T0, '/a@' + str(T0)), (T0 + 10, f'/a@{T0 + 10}')]
    assert plain_b == []


def test_an_undecodable_message_is_counted_and_skipped(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    bag = _strings_bag(tmp_path / 'b', {'/a': [T0, T0 + 1, T0 + 2]}, garbage_at=T0 + 1)
    ex = Executor(start_ns=T0)
    got = _listen(ex, '/a')
    player = Player(ex, bag)
    assert player.play()
    assert [m.data for _, m in got] == [f'/a@{T0}', f'/a@{T0 + 2}']
    assert player.decode_errors == 1
    assert 'cannot decode a std_msgs/msg/String on /a' in caplog.text


def test_real_time_replay_keeps_the_spacing_on_the_wall_clock(tmp_path: Path) -> None:
    stamps = [T0 + i * 50_000_000 for i in range(5)]  # 0.2 s of bag at 20 Hz
    bag = _strings_bag(tmp_path / 'b', {'/a': stamps})
    ex = Executor(realtime=True)
    got = _listen(ex, '/a')
    begin = time.monotonic()  # before the player: it fixes its offset to the clock when it is made
    player = Player(ex, bag)
    assert player.play(timeout_s=5.0)
    assert time.monotonic() - begin >= 0.19
    # never early: each message at or after its bag time on the executor clock; lateness is the
    # machine's (a stall delays the messages behind it), so it is bounded only loosely
    lateness = [t - (stamp + player.offset_ns) for (t, _), stamp in zip(got, stamps, strict=True)]
    assert min(lateness) >= 0 and max(lateness) < 500e6, lateness


def test_an_empty_bag_is_done_at_once(tmp_path: Path) -> None:
    with BagWriter(tmp_path / 'empty'):
        pass
    ex = Executor()
    player = Player(ex, tmp_path / 'empty')
    assert player.play(timeout_s=1.0) and player.read == 0


def test_a_corrupt_chunk_of_the_played_bag_is_skipped_and_counted(sample: Path, tmp_path: Path) -> None:
    """One flipped byte in a copy of the sample costs that chunk's messages, not the rest of the replay."""
    from vt_msgs_py.bag import BagCorruptChunkWarning
    from vt_msgs_py.testing import corrupt_first_chunk

    copy = tmp_path / 'damaged' / 'sample_0.mcap'
    bad = corrupt_first_chunk(sample / 'sample_0.mcap', copy)
    ex = Executor()
    recorder = Recorder(ex, tmp_path / 'rec')
    player = Player(ex, copy, recorder=recorder)
    with pytest.warns(BagCorruptChunkWarning, match=f'byte {bad.chunk_start_offset}: corrupt zstd chunk'):
        assert player.play()
    recorder.finish()
    assert player.read_stats.skipped_chunks == 1 and 0 < player.injected < 780
    assert recorder.message_count == player.injected == sum(1 for _ in open_bag(tmp_path / 'rec'))
