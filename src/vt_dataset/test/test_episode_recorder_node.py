"""The ROS-side episode recorder node, run in the in-process executor with raw subscriptions.

Everything it records is checked byte for byte against the CDR of what was published: the node
writes the bytes its raw subscriptions receive, so the episode is exactly the wire traffic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from vt_dataset.episode_recorder_node import EpisodeRecorderNode, Params
from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image, numpy_to_taxels
from vt_msgs_py.typestore import new_message, serialize
from vt_runtime.context import RELIABLE
from vt_runtime.executor import Executor
from vt_runtime.params import parameter_table

T0 = 1_000_000_000


class Rig:
    """Stands in for the robot's drivers: raw and derived streams at 20 Hz, every message kept."""

    TOPICS = {
        '/joint_states': 'sensor_msgs/msg/JointState',
        '/camera/external/color/image_raw': 'sensor_msgs/msg/Image',
        '/camera/external/color/image_overlay': 'sensor_msgs/msg/Image',
        '/vt/taxels/raw': 'vt_msgs/msg/TaxelArray',
        '/vt/taxels': 'vt_msgs/msg/TaxelArray',
        '/chatter': 'std_msgs/msg/String',
        # image_transport's copy of the raw stream: recording it would make the driver encode for nothing
        '/camera/external/color/image_raw/compressed': 'sensor_msgs/msg/CompressedImage',
    }

    def __init__(self, ctx: Any) -> None:
        self.ctx = ctx
        self.pubs = {topic: ctx.create_publisher(t, topic, RELIABLE) for topic, t in self.TOPICS.items()}
        self.sent: dict[str, list[bytes]] = {topic: [] for topic in self.TOPICS}
        self.late: Any = None
        self.n = 0
        ctx.create_timer(0.05, self.tick)

    def publish(self, topic: str, msg: Any) -> None:
        self.sent.setdefault(topic, []).append(serialize(msg, self.TOPICS.get(topic, 'sensor_msgs/msg/CameraInfo')))
        (self.late if topic == '/camera/wrist/color/camera_info' else self.pubs[topic]).publish(msg)

    def tick(self) -> None:
        now, self.n = self.ctx.now_ns(), self.n + 1
        self.publish('/joint_states', dict_to_joint_state({'joint1': 0.01 * self.n}, now))
        image = numpy_to_image(np.full((4, 6, 3), self.n % 256, np.uint8), 'rgb8', now, 'external')
        self.publish('/camera/external/color/image_raw', image)
        self.publish('/camera/external/color/image_overlay', image)
        self.publish('/vt/taxels/raw', numpy_to_taxels(np.full((2, 9, 3), float(self.n)), ['left', 'right'], False, now))
        self.publish('/vt/taxels', numpy_to_taxels(np.zeros((2, 9, 3)), ['left', 'right'], True, now))
        self.publish('/chatter', new_message('std_msgs/msg/String', data=str(self.n)))
        self.publish('/camera/external/color/image_raw/compressed',
                     new_message('sensor_msgs/msg/CompressedImage', format='jpeg', data=np.zeros(4, np.uint8)))
        if self.late is not None:
            self.publish('/camera/wrist/color/camera_info', new_message('sensor_msgs/msg/CameraInfo', width=424))


def trigger(executor: Executor, probe: Any, name: str) -> Any:
    future = probe.create_client('std_srvs/srv/Trigger', f'/vt_dataset_recorder/{name}').call_async(
        new_message('std_srvs/srv/Trigger_Request'))
    assert executor.spin_until(future.done, 1.0)
    return future.result()


def setup(tmp_path: Path, **parameters: Any) -> tuple[Executor, Rig, EpisodeRecorderNode, Any]:
    executor = Executor(realtime=False, start_ns=T0)
    rig = executor.spawn(Rig, 'rig')
    node = executor.spawn(EpisodeRecorderNode, 'vt_dataset_recorder',
                          parameters={'output_dir': str(tmp_path), 'task': 'pick up the cube', 'operator': 'ana',
                                      'discovery_period_s': 0.2, **parameters})
    return executor, rig, node, executor.create_context('probe')


def recorded(folder: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    for msg in open_bag(folder):
        out.setdefault(msg.topic, []).append(bytes(msg.data))
    return out


def test_an_episode_holds_exactly_the_raw_streams_published_while_it_was_open(tmp_path: Path) -> None:
    executor, rig, node, probe = setup(tmp_path)
    assert set(node.topics) == {'/joint_states', '/camera/external/color/image_raw', '/vt/taxels/raw',
                                '/vt/taxels'}  # /vt/taxels is subscribed until its first message says normalized
    executor.spin_for(0.5)  # before the episode: nothing kept
    reply = trigger(executor, probe, 'start')
    assert reply.success and reply.message.endswith('episode_0000')
    first = {topic: len(sent) for topic, sent in rig.sent.items()}
    assert not trigger(executor, probe, 'start').success  # one episode at a time
    rig.late = probe.create_publisher('sensor_msgs/msg/CameraInfo', '/camera/wrist/color/camera_info', RELIABLE)
    executor.spin_for(1.0)
    reply = trigger(executor, probe, 'stop')
    assert reply.success and 'episode_0000' in reply.message
    last = {topic: len(sent) for topic, sent in rig.sent.items()}
    executor.spin_for(0.3)  # after the episode: nothing kept
    assert not trigger(executor, probe, 'stop').success

    got = recorded(tmp_path / 'episode_0000')
    raw = ['/joint_states', '/camera/external/color/image_raw', '/vt/taxels/raw']
    assert set(got) == {*raw, '/camera/wrist/color/camera_info'}  # derived, normalized and other types left out
    for topic in raw:
        assert got[topic] == rig.sent[topic][first[topic]:last[topic]], topic  # every message, unchanged, in order
    assert 18 <= len(got['/joint_states']) <= 21
    wrist = got['/camera/wrist/color/camera_info']  # appeared mid-episode: found by the next discovery
    sent_wrist = rig.sent['/camera/wrist/color/camera_info'][: last['/camera/wrist/color/camera_info']]
    assert len(sent_wrist) - 5 <= len(wrist) <= len(sent_wrist) and wrist == sent_wrist[len(sent_wrist) - len(wrist):]
    info = bag_info(tmp_path / 'episode_0000')
    assert info.custom_data['task'] == 'pick up the cube' and info.custom_data['operator'] == 'ana'
    assert int(info.custom_data['started_ns']) > T0
    assert info.topics['/camera/external/color/image_raw'].msgtype == 'sensor_msgs/msg/Image'
    (offered,) = info.topics['/joint_states'].qos  # the publisher's offer, as ros2 bag play needs it
    assert (offered.reliability.name, offered.durability.name, offered.depth) == ('RELIABLE', 'VOLATILE', 5)


def test_subscriptions_follow_the_publishers_qos_as_ros2_bag_record_does() -> None:
    from vt_dataset.episode_recorder_node import RECORDING_DEPTH, recording_qos
    from vt_runtime.context import LATCHED, SENSOR_DATA, Durability, Reliability

    assert recording_qos([RELIABLE, RELIABLE]).reliability is Reliability.RELIABLE
    assert recording_qos([RELIABLE, SENSOR_DATA]).reliability is Reliability.BEST_EFFORT  # matches both
    assert recording_qos([]).reliability is Reliability.BEST_EFFORT
    assert recording_qos([LATCHED]).durability is Durability.TRANSIENT_LOCAL
    assert recording_qos([LATCHED, RELIABLE]).durability is Durability.VOLATILE
    assert recording_qos([SENSOR_DATA]).depth == RECORDING_DEPTH


def test_episodes_number_on_task_changes_apply_to_the_next_and_shutdown_keeps_the_open_one(tmp_path: Path) -> None:
    (tmp_path / 'episode_0004').mkdir()
    executor, _rig, node, probe = setup(tmp_path)
    assert trigger(executor, probe, 'toggle').message.endswith('episode_0005')
    executor.spin_for(0.3)
    assert trigger(executor, probe, 'toggle').success
    assert node.recording is None
    assert node.ctx.set_parameters({'task': 'open the drawer'}).successful  # ros2 param set, between episodes
    assert trigger(executor, probe, 'start').message.endswith('episode_0006')
    executor.spin_for(0.3)
    executor.shutdown()  # Ctrl-C: the node's shutdown finishes the open episode
    assert [p.name for p in node.episodes] == ['episode_0005', 'episode_0006']
    assert bag_info(tmp_path / 'episode_0005').custom_data['task'] == 'pick up the cube'
    six = bag_info(tmp_path / 'episode_0006')
    assert six.custom_data['task'] == 'open the drawer' and six.topics['/joint_states'].count >= 5


def test_a_clean_episode_then_one_that_ends_with_an_error_both_stop_and_say_so(tmp_path: Path, caplog) -> None:
    """The stop summary is INFO for a clean episode and ERROR for one that ended with an error. One call
    site logged both, and rclpy raises ValueError when a call site changes severity: the second stop
    failed, its error summary unsaid (the in-process logger keeps rclpy's rule)."""
    import logging
    import shutil

    executor, _rig, node, probe = setup(tmp_path)
    assert trigger(executor, probe, 'start').success
    executor.spin_for(0.3)
    assert trigger(executor, probe, 'stop').success
    second = Path(trigger(executor, probe, 'start').message)
    executor.spin_for(0.3)
    shutil.rmtree(second)  # the disk loses the folder: its metadata.yaml cannot be written
    with caplog.at_level(logging.INFO, logger='vt.vt_dataset_recorder'):
        answer = trigger(executor, probe, 'stop')
    assert answer.success and 'ended with an error' in answer.message
    assert [r.levelname for r in caplog.records if r.getMessage().startswith(f'{second}:')] == ['ERROR']


def test_no_task_refuses_to_start_and_an_explicit_list_replaces_the_filter(tmp_path: Path) -> None:
    executor, _rig, _node, probe = setup(tmp_path, task='')
    reply = trigger(executor, probe, 'start')
    assert not reply.success and 'task' in reply.message and not any(tmp_path.iterdir())
    executor2 = Executor(realtime=False, start_ns=T0)
    executor2.create_context('custom').create_publisher('lab_msgs/msg/Gadget', '/gadget', RELIABLE)
    rig2 = executor2.spawn(Rig, 'rig')
    node2 = executor2.spawn(EpisodeRecorderNode, 'vt_dataset_recorder', parameters={
        'output_dir': str(tmp_path / 'explicit'), 'task': 'lift', 'topics': ['/gadget', '/vt/taxels', '/chatter']})
    probe2 = executor2.create_context('probe')
    # a type the bag cannot describe is refused at discovery (said once), the others are recorded
    assert set(node2.topics) == {'/vt/taxels', '/chatter'}
    assert trigger(executor2, probe2, 'start').success
    executor2.spin_for(0.5)
    assert trigger(executor2, probe2, 'stop').success
    got = recorded(tmp_path / 'explicit' / 'episode_0000')
    assert set(got) == {'/vt/taxels', '/chatter'}  # asked for by name: kept although normalized / not raw
    assert all(data in rig2.sent['/vt/taxels'] for data in got['/vt/taxels'])


def test_readme_lists_the_parameters() -> None:
    readme = (Path(__file__).parents[1] / 'README.md').read_text()
    assert parameter_table(Params) in readme
