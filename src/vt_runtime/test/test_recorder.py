"""Recording an in-process graph into real rosbag2 folders."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from vt_msgs_py.bag import bag_info, make_qos, open_bag
from vt_msgs_py.errors import BagError
from vt_msgs_py.typestore import new_message
from vt_runtime.context import LATCHED, RELIABLE, SENSOR_DATA
from vt_runtime.executor import Executor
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


def test_a_topic_the_bag_cannot_describe_is_refused_counted_and_the_rest_recorded(tmp_path):
    """A real Jazzy recording with service events: rosbags cannot generate the definition of
    test_msgs/srv/BasicTypes_Event, so those topics are refused (once each, counted), not lost silently."""
    from vt_msgs_py.bag import open_bag
    from vt_msgs_py.testing import shared_data
    from vt_runtime.executor import Executor
    from vt_runtime.player import Player
    from vt_runtime.recorder import Recorder

    bag = shared_data('mcap/rosbag2_bag_with_topics_and_service_events')
    executor = Executor()
    recorder = Recorder(executor, tmp_path / 'out')
    assert Player(executor, bag, recorder=recorder).play()
    recorder.finish()
    assert recorder.errors == 2 and recorder.skipped == 8  # two service-event topics, 4 events each
    assert sorted(m.topic for m in open_bag(tmp_path / 'out')) == ['/test_topic1', '/test_topic2']
    assert recorder.dropped == 0 and recorder.message_count == 2
