"""The sim node on the event-driven clock, commanded through the bridge's sim backend."""

from __future__ import annotations

import numpy as np
import pytest

from vt_msgs_py.convert import (
    camera_info_to_intrinsics,
    image_to_numpy,
    joint_state_to_dict,
    stamp_to_ns,
    taxels_to_numpy,
)
from vt_overlay.geometry import pose_matrix
from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends import BackendOptions, backend_class
from vt_policy_bridge.errors import BackendError
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import Executor
from vt_runtime.params import parameter_table
from vt_sim.bridge_backend import SimBackend
from vt_sim.paths import workspace_root
from vt_sim.sim_node import Params, SimNode

DOWN = (np.pi, 0.0, 0.0)


@pytest.fixture
def graph():
    """An executor (bag clock) with a direct-mode sim node, a probe recording its outputs, and the backend."""
    with Executor(realtime=False) as ex:
        node = ex.spawn(SimNode, 'sim', parameters={'tactile_mode': 'direct', 'baseline_samples': 5})
        probe = ex.create_context('probe')
        seen: dict[str, list] = {'joints': [], 'image': [], 'info': [], 'wrist': [], 'taxels': [], 'raw': []}
        subscriptions = {
            'joints': ('sensor_msgs/msg/JointState', '/joint_states'),
            'image': ('sensor_msgs/msg/Image', '/camera/external/color/image_raw'),
            'info': ('sensor_msgs/msg/CameraInfo', '/camera/external/color/camera_info'),
            'wrist': ('sensor_msgs/msg/Image', '/camera/wrist/color/image_raw'),
            'taxels': ('vt_msgs/msg/TaxelArray', '/vt/taxels'),
            'raw': ('vt_msgs/msg/TaxelArray', '/vt/taxels/raw'),
        }
        seen['arrivals'] = []  # (key, stamp) of joints and external images, in the order they arrived

        def on_message(msg, key: str) -> None:
            seen[key].append(msg)
            if key in ('joints', 'image'):
                seen['arrivals'].append((key, stamp_to_ns(msg.header.stamp)))

        for key, (msgtype, topic) in subscriptions.items():
            probe.create_subscription(msgtype, topic, lambda m, k=key: on_message(m, k), SENSOR_DATA)
        backend = SimBackend(BackendOptions(clock_ns=probe.now_ns, arm_joints=tuple(f'joint{i}' for i in range(1, 8)),
                                            ctx=probe))
        backend.connect()
        yield ex, node, seen, backend


def test_rates_stamps_and_formats(graph) -> None:
    ex, node, seen, _ = graph
    ex.spin_for(1.0)
    assert 99 <= len(seen['joints']) <= 102
    assert 14 <= len(seen['image']) <= 16 and len(seen['info']) == len(seen['image']) == len(seen['wrist'])
    assert 40 <= len(seen['raw']) <= 47  # 50 Hz, minus the 5-sample baseline
    names = list(joint_state_to_dict(seen['joints'][-1]))
    assert names == [f'joint{i}' for i in range(1, 8)] + ['drive_joint']
    image = image_to_numpy(seen['image'][-1])
    assert image.shape == (480, 640, 3) and seen['image'][-1].encoding == 'rgb8'
    assert image_to_numpy(seen['wrist'][-1]).shape == (224, 224, 3)
    info = camera_info_to_intrinsics(seen['info'][-1])
    np.testing.assert_allclose(info.K, node.sim.rig.camera('external').intrinsics.K)
    assert seen['image'][-1].header.frame_id == info.frame_id == 'external_optical_frame'
    assert stamp_to_ns(seen['image'][-1].header.stamp) == stamp_to_ns(seen['info'][-1].header.stamp)
    stamps = [stamp_to_ns(m.header.stamp) for m in seen['joints']]
    assert np.all(np.diff(stamps) > 0) and abs(stamps[-1] - ex.now_ns()) < 20_000_000
    frame = taxels_to_numpy(seen['taxels'][-1])
    assert frame.normalized and np.abs(frame.readings).max() < 0.1  # nothing touches the pads


def test_images_arrive_after_the_joint_states_bracketing_their_stamp(graph) -> None:
    """As on a robot, where the camera lags the arm: an overlay drawing a frame on arrival can interpolate."""
    ex, _, seen, _ = graph
    ex.spin_for(1.0)
    images = 0
    for i, (key, stamp) in enumerate(seen['arrivals']):
        if key != 'image':
            continue
        joints = [s for k, s in seen['arrivals'][:i] if k == 'joints']
        assert joints[-1] >= stamp, f'image at {stamp} arrived before a joint state at or after it'
        assert any(s <= stamp for s in joints), f'no joint state at or before the image at {stamp}'
        images += 1
    assert images >= 14


def test_a_grasp_and_lift_through_the_backend_shows_contact_and_lifts(graph) -> None:
    ex, node, seen, backend = graph
    ex.spin_for(0.3)
    start = node.sim.body_pose('link_tcp')[:3, 3]
    np.testing.assert_allclose(start, [0.42, 0.0, 0.128], atol=1e-3)
    for i in range(30):  # the scripted policy's descent: 4 mm per 0.1 s
        backend.send_pose_target(Pose.from_matrix(pose_matrix(start - [0, 0, 0.004 * (i + 1)], DOWN)))
        ex.spin_for(0.1)
    backend.send_gripper(1.0)
    ex.spin_for(1.0)
    touching = taxels_to_numpy(seen['taxels'][-1]).readings
    assert np.all(touching[:, :, 2] > 0.5), touching[:, :, 2]  # both pads, every taxel: pressed, +z
    for i in range(30):
        backend.send_pose_target(Pose.from_matrix(pose_matrix(start - [0, 0, 0.12 - 0.004 * (i + 1)], DOWN)))
        ex.spin_for(0.1)
    assert node.sim.object_height() > 0.1
    state = backend.read_state()
    assert state.joint_names[-1] == 'drive_joint' and 0.4 < state.gripper_closure < 0.8
    held = taxels_to_numpy(seen['taxels'][-1]).readings
    assert np.all(held[:, :, 0] < 0)  # the pads hold the box up: friction towards the wrist (-x)
    assert node.commander.stats.refused == 0


def test_hold_stop_and_refusals(graph) -> None:
    ex, node, _, backend = graph
    ex.spin_for(0.2)
    backend.send_pose_target(Pose.from_matrix(pose_matrix([2.0, 0.0, 0.1], DOWN)))  # out of reach
    ex.spin_for(0.2)
    assert node.commander.stats.refused == 1 and 'cannot reach' in node.commander.stats.last_refusal
    before = node.sim.arm_positions()
    backend.send_joint_target({'joint1': 0.5})
    ex.spin_for(0.05)
    backend.stop()
    ex.spin_for(0.5)
    assert abs(node.sim.arm_positions()[0] - before[0]) < 0.4  # held part-way, not at 0.5
    with pytest.raises(BackendError, match='e-stopped'):
        backend.send_gripper(1.0)
    backend.clear_stop()
    backend.send_gripper(1.0)


def test_backend_is_registered_for_the_bridge() -> None:
    assert backend_class('sim') is SimBackend


def test_read_state_refuses_stale_joint_states() -> None:
    with Executor(realtime=False) as ex:
        probe = ex.create_context('probe')
        backend = SimBackend(BackendOptions(clock_ns=probe.now_ns, arm_joints=('joint1',), ctx=probe))
        backend.connect()
        with pytest.raises(BackendError, match='no /joint_states'):
            backend.read_state()


def test_readme_documents_the_parameters() -> None:
    from vt_sim.demo_episode import Params as EpisodeParams
    from vt_sim.scripted_policy_node import Params as PolicyParams

    readme = (workspace_root() / 'src' / 'vt_sim' / 'README.md').read_text()
    for node, params in (('sim_node', Params), ('demo_episode', EpisodeParams), ('scripted_policy', PolicyParams)):
        section = readme.split(f'### `{node}`\n', 1)[1].split('\n#', 1)[0]
        assert section.strip() == parameter_table(params).strip(), node
