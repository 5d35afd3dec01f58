"""Recording episodes from a running in-process graph: raw streams only, metadata, start/stop services."""

from pathlib import Path

import numpy as np

from vt_dataset.recorder import EpisodeRecorder, next_episode_index
from vt_msgs_py.bag import bag_info
from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image, numpy_to_taxels
from vt_msgs_py.typestore import new_message
from vt_runtime.context import RELIABLE
from vt_runtime.executor import Executor


class Publisher:
    """A test graph node: raw and derived streams at 20 Hz."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.pubs = {
            '/joint_states': ctx.create_publisher('sensor_msgs/msg/JointState', '/joint_states', RELIABLE),
            '/cam/image_raw': ctx.create_publisher('sensor_msgs/msg/Image', '/cam/image_raw', RELIABLE),
            '/cam/image_overlay': ctx.create_publisher('sensor_msgs/msg/Image', '/cam/image_overlay', RELIABLE),
            '/vt/taxels/raw': ctx.create_publisher('vt_msgs/msg/TaxelArray', '/vt/taxels/raw', RELIABLE),
            '/vt/taxels': ctx.create_publisher('vt_msgs/msg/TaxelArray', '/vt/taxels', RELIABLE),
        }
        ctx.create_timer(0.05, self.tick)

    def tick(self):
        now = self.ctx.now_ns()
        img = numpy_to_image(np.zeros((4, 4, 3), np.uint8), 'rgb8', now)
        self.pubs['/joint_states'].publish(dict_to_joint_state({'joint1': 0.1}, now))
        self.pubs['/cam/image_raw'].publish(img)
        self.pubs['/cam/image_overlay'].publish(img)
        self.pubs['/vt/taxels/raw'].publish(numpy_to_taxels(np.ones((2, 9, 3)), ['left', 'right'], False, now))
        self.pubs['/vt/taxels'].publish(numpy_to_taxels(np.zeros((2, 9, 3)), ['left', 'right'], True, now))


def call(executor, client, timeout=1.0):
    future = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    assert executor.spin_until(future.done, timeout)
    return future.result()


def test_episodes_via_services(tmp_path: Path):
    executor = Executor(realtime=False, start_ns=1_000_000_000)
    executor.spawn(Publisher, 'publisher')
    recorder = EpisodeRecorder(tmp_path, 'pick up the cube', 'alice')
    recorder.attach(executor)
    probe = executor.create_context('probe')
    start = probe.create_client('std_srvs/srv/Trigger', '/vt_dataset_recorder/start')
    stop = probe.create_client('std_srvs/srv/Trigger', '/vt_dataset_recorder/stop')
    executor.spin_for(0.5)                      # before the episode: not recorded
    reply = call(executor, start)
    assert reply.success and reply.message.endswith('episode_0000')
    assert not call(executor, start).success    # already recording
    executor.spin_for(1.0)
    assert call(executor, stop).success
    assert not call(executor, stop).success
    recorder.start(executor.now_ns())
    executor.spin_for(0.5)
    recorder.stop()
    executor.shutdown()
    assert [p.name for p in recorder.episodes] == ['episode_0000', 'episode_0001']
    info = bag_info(tmp_path / 'episode_0000')
    assert set(info.topics) == {'/joint_states', '/cam/image_raw', '/vt/taxels/raw'}   # raw streams only
    assert 19 <= info.topics['/joint_states'].count <= 21
    assert info.custom_data['task'] == 'pick up the cube' and info.custom_data['operator'] == 'alice'
    assert next_episode_index(tmp_path) == 2


def test_explicit_topics_and_toggle(tmp_path: Path):
    (tmp_path / 'episode_0007').mkdir()
    executor = Executor(realtime=False)
    executor.spawn(Publisher, 'publisher')
    recorder = EpisodeRecorder(tmp_path, 'lift', topics=['/vt/taxels'])
    recorder.attach(executor)
    assert recorder.toggle(executor.now_ns())[0]
    executor.spin_for(0.3)
    assert recorder.toggle(executor.now_ns())[0]
    executor.shutdown()
    assert recorder.episodes[0].name == 'episode_0008'
    assert set(bag_info(recorder.episodes[0]).topics) == {'/vt/taxels'}
