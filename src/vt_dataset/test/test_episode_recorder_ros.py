"""The episode recorder under the rclpy adapter, driven through vt_runtime's rclpy test double.

The double mirrors Jazzy's rclpy (raw subscriptions hand over the serialized CDR, discovery lists
every endpoint, services answer through the executor), so this checks the node's ROS path:
parameters from overrides, the Trigger services answered as rclpy responses, raw bytes written
unchanged. It proves nothing about a live ROS graph (none can be installed here).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image
from vt_msgs_py.typestore import serialize
from vt_runtime.context import RELIABLE

# vt_runtime's fixtures `ros_modules` / `ros` (the double on sys.path, a fresh rclpy.init per test)
_spec = importlib.util.spec_from_file_location(
    'vt_runtime_rclpy_double_fixtures', Path(__file__).parents[2] / 'vt_runtime' / 'test' / 'conftest.py')
assert _spec is not None and _spec.loader is not None
_fixtures = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_fixtures)
ros_modules = _fixtures.ros_modules
ros = _fixtures.ros


def _spin(ros: SimpleNamespace, *nodes: Any, until: Any, rounds: int = 200) -> None:
    executor = ros.rclpy.executors.SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    for _ in range(rounds):
        if until():
            return
        executor.spin_once(timeout_sec=0.01)
    assert until(), 'condition not reached'


def test_records_raw_bytes_over_rclpy_and_answers_trigger(ros: SimpleNamespace, tmp_path: Path) -> None:
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    from vt_dataset.episode_recorder_node import EpisodeRecorderNode

    camera = ros.rclpy.node.Node('camera')
    drivers = ros.adapter.RclpyContext(camera)
    joints = drivers.create_publisher('sensor_msgs/msg/JointState', '/joint_states', RELIABLE)
    image = drivers.create_publisher('sensor_msgs/msg/Image', '/camera/external/color/image_raw', RELIABLE)
    node = ros.rclpy.node.Node('vt_dataset_recorder', parameter_overrides=[
        Parameter('output_dir', value=str(tmp_path)), Parameter('task', value='pick up the cube')])
    recorder = EpisodeRecorderNode(ros.adapter.RclpyContext(node))
    assert set(recorder.topics) == {'/joint_states', '/camera/external/color/image_raw'}
    # both publishers are reliable, so the recorder's subscriptions are too (the double enforces matching)
    assert all(s.qos_profile.reliability == ros.rclpy.qos.ReliabilityPolicy.RELIABLE for s in node.subscriptions_)
    probe = ros.rclpy.node.Node('probe')
    start = probe.create_client(Trigger, '/vt_dataset_recorder/start')
    stop = probe.create_client(Trigger, '/vt_dataset_recorder/stop')

    reply = start.call_async(Trigger.Request())
    _spin(ros, node, probe, until=reply.done)
    assert type(reply.result()) is Trigger.Response and reply.result().success
    sent = []
    for k in range(5):
        msgs = (('/joint_states', dict_to_joint_state({'joint1': 0.1 * k}, 1_000 + k)),
                ('/camera/external/color/image_raw', numpy_to_image(np.full((2, 3, 3), k, np.uint8), 'rgb8', 1_000 + k)))
        for topic, msg in msgs:
            (joints if topic == '/joint_states' else image).publish(msg)
            sent.append((topic, serialize(msg, msg.__msgtype__)))
    _spin(ros, camera, node, until=lambda: sum(recorder.episode_counts.values()) == len(sent))
    reply = stop.call_async(Trigger.Request())
    _spin(ros, node, probe, until=reply.done)
    assert reply.result().success and 'episode_0000' in reply.result().message
    got = sorted((m.topic, bytes(m.data)) for m in open_bag(tmp_path / 'episode_0000'))
    assert got == sorted(sent)  # the CDR the double's middleware carried, unchanged
    assert bag_info(tmp_path / 'episode_0000').custom_data['task'] == 'pick up the cube'
