"""Closed-loop smoke runs of config/graph/sim_demo.yaml on the wall clock (a few seconds each).

The real loop: sim -> vt1 frames over a pty -> driver_node -> (overlay_node) -> bridge_node (sim
backend) <-> scripted policy server over a websocket -> /vt_sim targets -> IK -> physics.
"""

from __future__ import annotations

import socket

import numpy as np
import pytest

from vt_msgs_py.convert import image_to_numpy, stamp_to_ns, taxels_to_numpy
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import Executor
from vt_runtime.graph import node_entry_points
from vt_sim.demo import spawn_graph
from vt_sim.demo_episode import DemoEpisodeNode
from vt_sim.paths import workspace_root
from vt_sim.sim_node import SimNode

GRAPH = workspace_root() / 'config' / 'graph' / 'sim_demo.yaml'
RAW = '/camera/external/color/image_raw'
OVERLAY = '/camera/external/color/image_overlay'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def _overrides(tmp_path, port: int, images: str) -> dict[str, dict]:
    link = str(tmp_path / 'pads')
    bridge = {'policy_port': port}
    if images == RAW:  # no overlay in the graph: the bridge observes the raw images
        bridge['image_topics'] = [f'observation/image={RAW}', 'observation/wrist_image=/camera/wrist/color/image_raw']
    return {'sim': {'tactile_link': link}, 'driver': {'port': link}, 'policy_server': {'port': port},
            'bridge': bridge, 'episode': {'overlay_topic': images, 'episode_timeout_s': 20.0}}


def _run(tmp_path, images: str, skip: tuple[str, ...], until_contact_frames: int = 3, raw_too: bool = False) -> dict:
    seen: dict[str, list] = {'taxels': [], 'images': [], 'raw': []}
    with Executor(realtime=True) as ex:
        nodes = spawn_graph(ex, GRAPH, _overrides(tmp_path, _free_port(), images), skip=skip)
        sim = next(n for n in nodes if isinstance(n, SimNode))
        episode = next(n for n in nodes if isinstance(n, DemoEpisodeNode))
        probe = ex.create_context('probe')
        probe.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels',
                                  lambda m: seen['taxels'].append(taxels_to_numpy(m)), SENSOR_DATA)
        probe.create_subscription('sensor_msgs/msg/Image', images, lambda m: seen['images'].append(m), SENSOR_DATA)
        if raw_too:
            probe.create_subscription('sensor_msgs/msg/Image', RAW, lambda m: seen['raw'].append(m), SENSOR_DATA)

        ex.spin_until(lambda: len(seen['images']) > 0, timeout_s=10.0)
        seen['mid_start'] = _pad_midpoint_pixel(sim.sim)

        def grasped() -> bool:
            touching = [f for f in seen['taxels'][-until_contact_frames:] if f.readings[:, :, 2].min() > 0.3]
            return len(touching) == until_contact_frames and sim.sim.gripper_target() > 0.8

        assert ex.spin_until(grasped, timeout_s=30.0), (
            f'no grasp: episode {episode.result}, {len(seen["taxels"])} taxel frames, '
            f'callback errors {ex.callback_errors[:3]}')
        ex.spin_for(0.2)
        seen['mid_end'] = _pad_midpoint_pixel(sim.sim)
        seen['sim_time'] = sim.sim.time
        seen['errors'] = list(ex.callback_errors)
    return seen


def test_sim_driver_bridge_and_policy_close_the_loop(tmp_path) -> None:
    """Without the overlay: the policy's approach and close reach the pads through the real driver."""
    seen = _run(tmp_path, RAW, skip=('overlay',))
    assert not seen['errors']
    first, last = seen['taxels'][0].readings, seen['taxels'][-1].readings
    assert np.abs(first).max() < 0.1  # zeroed at rest
    assert np.all(last[:, :, 2] > 0.3)  # both pads pressed, +z, after the scripted descent and close


def _pad_midpoint_pixel(sim) -> np.ndarray:
    """Where the external camera sees the point halfway between the two pad centres (pixels)."""
    camera = sim.rig.camera('external')
    cam_m_base = np.linalg.inv(sim.body_pose(camera.parent) @ camera.parent_M_cam)
    mid = (sim.pad_pose('left')[:3, 3] + sim.pad_pose('right')[:3, 3]) / 2
    x, y, z = cam_m_base[:3, :3] @ mid + cam_m_base[:3, 3]
    k = camera.intrinsics.K
    return np.array([k[0, 0] * x / z + k[0, 2], k[1, 1] * y / z + k[1, 2]])


@pytest.mark.skipif('overlay_node' not in node_entry_points().get('vt-overlay', {}),
                    reason='vt_overlay has not registered overlay_node yet (issue 4)')
def test_the_overlay_shows_contact_during_the_grasp(tmp_path) -> None:
    """Between the pads the overlay equals the raw frame at rest, and carries the contact arrows in the grasp."""
    seen = _run(tmp_path, OVERLAY, skip=(), raw_too=True)
    assert not seen['errors']
    raw = {stamp_to_ns(m.header.stamp): image_to_numpy(m) for m in seen['raw']}
    pairs = [(raw[stamp_to_ns(m.header.stamp)], image_to_numpy(m)) for m in seen['images']
             if stamp_to_ns(m.header.stamp) in raw]
    assert len(pairs) > 10

    def drawn_near(pair: tuple[np.ndarray, np.ndarray], pixel: np.ndarray, radius: int = 2) -> int:
        u, v = (int(round(c)) for c in pixel)
        window = (slice(v - radius, v + radius + 1), slice(u - radius, u + radius + 1))
        diff = np.abs(pair[0][window].astype(int) - pair[1][window].astype(int)).max(axis=2)
        return int(np.sum(diff > 30))

    at_rest = drawn_near(pairs[0], seen['mid_start'])
    in_contact = drawn_near(pairs[-1], seen['mid_end'])
    assert at_rest == 0, f'{at_rest} px drawn between the open pads before any contact'
    # 5x5 px around the midpoint: the contact arrows cover it all; position markers alone leave it untouched.
    assert in_contact >= 15, f'only {in_contact} of 25 px drawn between the pads during the grasp'
