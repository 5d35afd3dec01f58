"""Recording an in-process graph into real rosbag2 folders."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from vt_msgs_py.bag import bag_info, make_qos, open_bag
from vt_msgs_py.errors import BagError
from vt_msgs_py.testing import plain_fields, shared_data
from vt_msgs_py.typestore import new_message
from vt_runtime.context import LATCHED, RELIABLE, SENSOR_DATA
from vt_runtime.executor import Executor
from vt_runtime.player import Player
from vt_runtime.recorder import Recorder, to_bag_qos

T0 = 1_700_000_000_000_000_000


def _talker(ex: Executor, topic: str, qos: object, period_s: float) -> None:
    ctx = ex.create_context(f'talker_{topic.strip("/").replace("/", "_")}')
    publisher = ctx.create_publisher('std_msgs/msg/String', topic, qos)
    counter = iter(range(10_000))
    ctx.create_timer(period_s, lambda: publisher.publish(new_message('std_msgs/msg/String',
                                                                      data=f'{topic} {next(counter)}')))


def test_every_topic_is_recorded_at_executor_time_with_the_publishers_qos(tmp_path: Path) -> None:
    ex = Executor(start_ns=T0)
    recorder = Recorder(ex, tmp_path / 'rec')
    _talker(ex, '/chatter', RELIABLE, 0.1)
    _talker(ex, '/robot_description', LATCHED, 1.0)
    ex.spin_for(1.0)
    ex.shutdown()
    recorder.finish()
    info = bag_info(tmp_path / 'rec')
    assert info.topics['/chatter'].count == 10 and info.topics['/robot_description'].count == 1
    assert info.topics['/robot_description'].qos == (make_qos(durability='transient_local', depth=1),)
    assert info.topics['/chatter'].qos == (make_qos(depth=5),)
    chatter = [m for m in open_bag(tmp_path / 'rec', topics='/chatter')]
    assert [m.log_time_ns for m in chatter] == [T0 + i * 100_000_000 for i in range(1, 11)]
    assert chatter[0].decode().data == '/chatter 0'
    with AnyReader([tmp_path / 'rec']) as reader:  # readable by a third-party reader without registering types
        assert sum(1 for _ in reader.messages()) == 11


def test_filters_and_finish(tmp_path: Path) -> None:
    ex = Executor(start_ns=T0)
    only = Recorder(ex, tmp_path / 'only', topics=['/a'])
    without = Recorder(ex, tmp_path / 'without', exclude=['/a'])
    _talker(ex, '/a', RELIABLE, 0.5)
    _talker(ex, '/b', SENSOR_DATA, 0.5)
    ex.spin_for(1.0)
    only.finish()
    only.finish()  # idempotent
    ex.spin_for(1.0)  # messages after finish are ignored, not an error
    without.finish()
    assert set(bag_info(tmp_path / 'only').topics) == {'/a'} and only.message_count == 2
    assert set(bag_info(tmp_path / 'without').topics) == {'/b'} and without.message_count == 4
    assert bag_info(tmp_path / 'without').topics['/b'].qos == (to_bag_qos(SENSOR_DATA),)


def test_a_real_time_recorder_flushes_while_running(tmp_path: Path) -> None:
    ex = Executor(realtime=True)
    recorder = Recorder(ex, tmp_path / 'live', max_chunk_duration_s=60.0)
    _talker(ex, '/a', RELIABLE, 0.05)
    ex.spin_for(1.3)  # past the first periodic flush (1 s); its chunk is written by the writer thread

    def on_disk() -> int:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')  # the bag is unfinished: the reader warns about the cut
            return sum(1 for _ in open_bag(recorder.folder / 'live_0.mcap'))

    assert ex.spin_until(lambda: on_disk() >= 10, 10.0), on_disk()  # what a crash now would keep
    recorder.finish()


def test_a_folder_in_use_is_refused(tmp_path: Path) -> None:
    (tmp_path / 'used').mkdir()
    (tmp_path / 'used' / 'x').write_text('x')
    with pytest.raises(BagError, match='exists and is not an empty folder'):
        Recorder(Executor(), tmp_path / 'used')



def test_a_replayed_humble_bag_is_recorded_under_its_own_schemas(tmp_path: Path) -> None:
    """Humble's sensor_msgs/Range has no ``variance``: the copied bytes keep Humble's schema, so
    the recording decodes in our reader, rosbags and mcap-ros2-support (under Jazzy's it did not)."""
    bag = shared_data('mcap/rerun_rosbag2_humble_sensor_msgs')
    ex = Executor()
    got: list[object] = []  # /joint_state decoded and delivered, the rest copied unread
    ex.create_context('probe').create_subscription('sensor_msgs/msg/JointState', '/joint_state', got.append,
                                                   SENSOR_DATA)
    recorder = Recorder(ex, tmp_path / 'rec')
    player = Player(ex, bag, recorder=recorder)
    assert player.play()
    recorder.finish()
    assert got and player.decoded == len(got) and player.copied_raw > 0
    assert recorder.errors == recorder.dropped == 0
    source, copy = bag_info(bag), bag_info(tmp_path / 'rec')
    for topic, info in source.topics.items():
        assert copy.topics[topic].schema == info.schema, topic
    ours = [(m.topic, m.data, plain_fields(m.decode())) for m in open_bag(tmp_path / 'rec') if m.topic in source.topics]
    assert ours == [(m.topic, m.data, plain_fields(m.decode())) for m in open_bag(bag)]
    with AnyReader([tmp_path / 'rec']) as reader:
        ranges = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages() if c.topic == '/range']
    assert len(ranges) == source.topics['/range'].count and ranges[0].header.frame_id == 'base_link'
    with (tmp_path / 'rec' / 'rec_0.mcap').open('rb') as f:
        decoded = [d for _, c, _, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()
                   if c.topic == '/range']
    assert [d.range for d in decoded] == [r.range for r in ranges]


def test_service_event_topics_of_a_played_bag_are_recorded_from_its_schema(tmp_path: Path) -> None:
    """A real Jazzy recording with service events: rosbags cannot generate the definition of
    test_msgs/srv/BasicTypes_Event, but the bag carries it: every topic is recorded."""
    bag = shared_data('mcap/rosbag2_bag_with_topics_and_service_events')
    executor = Executor()
    recorder = Recorder(executor, tmp_path / 'out')
    assert Player(executor, bag, recorder=recorder).play()
    recorder.finish()
    assert recorder.errors == recorder.skipped == recorder.dropped == 0
    assert sorted(m.topic for m in open_bag(tmp_path / 'out')) == sorted(m.topic for m in open_bag(bag))
    assert recorder.message_count == 10
    events = [plain_fields(m.decode()) for m in open_bag(tmp_path / 'out', '/test_service2/_service_event')]
    assert len(events) == 4
    assert events == [plain_fields(m.decode()) for m in open_bag(bag, '/test_service2/_service_event')]


def test_offline_replay_waits_for_the_writer_instead_of_dropping(tmp_path: Path) -> None:
    """On the simulated clock the recorder has no deadline: with a queue of one byte every message
    waits for the one before it to be written, and all 780 of the sample are recorded."""
    sample = Path(__file__).parents[3] / 'data' / 'sample'
    ex = Executor()
    recorder = Recorder(ex, tmp_path / 'rec', max_queued_bytes=1)
    assert Player(ex, sample, recorder=recorder).play()
    recorder.finish()
    assert recorder.dropped == recorder.errors == 0 and recorder.message_count == 780
    assert sum(1 for _ in open_bag(tmp_path / 'rec')) == 780


def test_on_the_wall_clock_a_full_queue_still_drops_and_counts(tmp_path: Path) -> None:
    ex = Executor(realtime=True)
    recorder = Recorder(ex, tmp_path / 'rec', max_queued_bytes=4096)
    payload = b'\x00\x01\x00\x00' + bytes(1020)
    with recorder._writer._cond:  # private: holds the writing thread off without sleeping on a race
        for i in range(10):
            recorder.write_raw('/blob', 'std_msgs/msg/ByteMultiArray', payload, T0 + i)
    recorder.finish()
    assert (recorder.message_count, recorder.dropped) == (4, 6)
    ex.shutdown()


def test_the_last_message_is_recorded_when_play_returns(tmp_path: Path) -> None:
    """play() is done once the last message (a /rosout nobody reads, so a raw copy scheduled at its
    stamp) has reached the recorder, not when the clock merely reaches that stamp: a recorder
    finished right after play() holds it without extra spinning."""
    bag = shared_data('mcap/rerun_rosbag2_humble_sensor_msgs')
    source = list(open_bag(bag))
    assert source[-1].topic == '/rosout'
    ex = Executor()
    ex.create_context('probe').create_subscription('sensor_msgs/msg/JointState', '/joint_state', lambda m: None,
                                                   SENSOR_DATA)
    recorder = Recorder(ex, tmp_path / 'rec')
    player = Player(ex, bag, recorder=recorder)
    assert player.play() and player.done
    recorder.finish()
    copy = list(open_bag(tmp_path / 'rec'))
    assert len(copy) == len(source) == recorder.message_count
    assert (copy[-1].topic, copy[-1].log_time_ns, copy[-1].data) == (
        '/rosout', source[-1].log_time_ns, source[-1].data)


def test_a_recorded_replay_keeps_the_source_publish_times(tmp_path: Path) -> None:
    """Both copy paths (decoded and delivered: /vt/taxels; copied unread: the rest) keep each input's
    publish time (in the sample, the header stamp, 1-2 ms before the log time), as vt-overlay replay does."""
    sample = Path(__file__).parents[3] / 'data' / 'sample'
    ex = Executor()
    ex.create_context('probe').create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels', lambda m: None,
                                                   SENSOR_DATA)
    recorder = Recorder(ex, tmp_path / 'rec')
    player = Player(ex, sample, recorder=recorder)
    assert player.play()
    recorder.finish()
    assert player.decoded == 150 and player.copied_raw == 630
    source = sorted((m.topic, m.log_time_ns, m.publish_time_ns) for m in open_bag(sample))
    assert all(published < logged for _, logged, published in source)
    assert sorted((m.topic, m.log_time_ns, m.publish_time_ns) for m in open_bag(tmp_path / 'rec')) == source
