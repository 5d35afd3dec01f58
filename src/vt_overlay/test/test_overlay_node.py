"""The overlay node in the in-process executor: Image and CompressedImage, parameters, pass-through, diagnostics."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from importlib import metadata

import numpy as np
import pytest
from overlay_testkit import BENCH_URDF

from vt_msgs_py.convert import (
    compressed_to_numpy,
    dict_to_joint_state,
    image_to_numpy,
    numpy_to_compressed,
    numpy_to_image,
    numpy_to_taxels,
)
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import msg_class
from vt_overlay.overlay_node import OverlayNode
from vt_runtime.context import LATCHED, SENSOR_DATA
from vt_runtime.executor import Executor

MS = 1_000_000
FRONT_IN, FRONT_OUT = '/cam/front/image_raw', '/cam/front/image_overlay'
SIDE_IN, SIDE_OUT = '/cam/side/image_raw/compressed', '/cam/side/image_overlay/compressed'


class Graph:
    """An executor with the node and a probe recording every output."""

    def __init__(self, rig, **parameters) -> None:
        self.ex = Executor()
        self.node = self.ex.spawn(OverlayNode, 'overlay', parameters={'rig': str(rig), **parameters})
        self.probe = self.ex.create_context('probe')
        self.out: dict[str, list] = {FRONT_OUT: [], SIDE_OUT: [], '/diagnostics': [], '/vt/tac_view': []}
        types = {FRONT_OUT: 'sensor_msgs/msg/Image', SIDE_OUT: 'sensor_msgs/msg/CompressedImage',
                 '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray', '/vt/tac_view': 'sensor_msgs/msg/Image'}
        for topic, msg_type in types.items():
            self.probe.create_subscription(msg_type, topic, self.out[topic].append, SENSOR_DATA)

    def feed(self, t: int, joints: bool = True, taxels: float | None = 0.6) -> tuple:
        if joints:
            self.ex.inject('/joint_states', 'sensor_msgs/msg/JointState', dict_to_joint_state({'lift': 0.0}, t - MS), t - MS)
        if taxels is not None:
            reading = np.zeros((2, 9, 3))
            reading[:, :, 1] = taxels
            self.ex.inject('/vt/taxels', 'vt_msgs/msg/TaxelArray', numpy_to_taxels(reading, ['left', 'right'], True, t - 2 * MS), t - 2 * MS)
        front = numpy_to_image(np.full((480, 640, 3), 60, np.uint8), 'rgb8', t, 'front')
        side = numpy_to_compressed(np.full((240, 320, 3), 60, np.uint8), 'png', t, 'side', encoding='rgb8')
        self.ex.inject(FRONT_IN, 'sensor_msgs/msg/Image', front, t)
        self.ex.inject(SIDE_IN, 'sensor_msgs/msg/CompressedImage', side, t)
        self.ex.spin_for(max(0, t - self.ex.now_ns()) / 1e9 + 0.01)
        return front, side

    def status(self, name: str):
        for array in reversed(self.out['/diagnostics']):
            for status in array.status:
                if status.name == f'overlay: {name}':
                    return status
        raise AssertionError(f'no diagnostics for {name}')


def test_image_and_compressed_frames_come_back_drawn_in_kind(bench_rig) -> None:
    g = Graph(bench_rig)
    front, side = g.feed(100 * MS)
    g.ex.spin_for(1.0)
    out, comp = g.out[FRONT_OUT][-1], g.out[SIDE_OUT][-1]
    assert (out.encoding, out.width, out.height, out.header.stamp.nanosec, out.header.frame_id) == ('rgb8', 640, 480, 100 * MS, 'front')
    assert (image_to_numpy(out) != 60).any() and (image_to_numpy(front) == 60).all()
    assert comp.format == side.format == 'rgb8; png compressed bgr8' and comp.header.frame_id == 'side'
    assert (compressed_to_numpy(comp) != 60).any()
    status = g.status('camera front')
    assert status.level == 0 and status.message == 'multi_arrows: drawn'
    assert {kv.key: kv.value for kv in status.values}['drawn'] == '1'
    g.ex.shutdown()


def test_each_camera_failing_every_frame_is_named_in_the_log(bench_rig, caplog) -> None:
    """Both cameras send undecodable frames: one throttled call site named only the first camera
    (rclpy throttles per call site); each camera gets its line, then one per 5 s."""
    import logging

    from vt_msgs_py.convert import numpy_to_compressed, numpy_to_image

    g = Graph(bench_rig)
    with caplog.at_level(logging.ERROR, logger=g.node.log.name):
        t = g.ex.now_ns() + 10 * MS
        for _ in range(60):  # 2 s at 30 fps
            t += 33 * MS
            front = numpy_to_image(np.full((480, 640, 3), 60, np.uint8), 'rgb8', t, 'front')
            front.data = front.data[:100]  # truncated
            side = numpy_to_compressed(np.full((240, 320, 3), 60, np.uint8), 'png', t, 'side', encoding='rgb8')
            side.data = side.data[:10]
            g.ex.inject(FRONT_IN, 'sensor_msgs/msg/Image', front, t)
            g.ex.inject(SIDE_IN, 'sensor_msgs/msg/CompressedImage', side, t)
            g.ex.spin_for(max(0, t - g.ex.now_ns()) / 1e9 + 0.01)
    failed = [r.getMessage().split(':')[0] for r in caplog.records if 'frame failed' in r.getMessage()]
    assert failed == ["camera 'front'", "camera 'side'"]
    assert g.node.counts['front']['failures'] == g.node.counts['side']['failures'] == 60


def test_missing_kinematics_passes_frames_unchanged_with_the_reason(bench_rig) -> None:
    g = Graph(bench_rig)
    front, side = g.feed(100 * MS, joints=False)
    g.ex.spin_for(1.0)
    assert g.out[FRONT_OUT][-1] is front and g.out[SIDE_OUT][-1] is side  # unchanged: the input itself
    status = g.status('camera front')
    assert status.level == 1 and "passed unchanged: joint 'lift': never received on /joint_states" in status.message


def test_missing_taxels_draw_markers_only_with_the_reason(bench_rig) -> None:
    g = Graph(bench_rig)
    g.feed(100 * MS, taxels=None)
    g.ex.spin_for(1.0)
    assert (image_to_numpy(g.out[FRONT_OUT][-1]) != 60).any()
    status = g.status('camera front')
    assert status.level == 1 and 'markers only: no taxel sample received on /vt/taxels' in status.message


def test_drop_unrendered_drops_instead(bench_rig) -> None:
    g = Graph(bench_rig, drop_unrendered=True)
    g.feed(100 * MS, joints=False)
    g.ex.spin_for(1.0)
    assert g.out[FRONT_OUT] == [] and 'dropped' in g.status('camera front').message


def test_runtime_parameter_changes(bench_rig) -> None:
    g = Graph(bench_rig)
    g.feed(100 * MS, taxels=1.0)
    arrows = image_to_numpy(g.out[FRONT_OUT][-1]).copy()
    ctx = g.node.ctx
    assert ctx.set_parameters({'variant': 'binbars', 'alpha': 0.5}).successful
    assert g.node.engine.settings.variant == 'binbars' and g.node.engine.settings.alpha == 0.5
    g.feed(200 * MS, taxels=1.0)
    bars = image_to_numpy(g.out[FRONT_OUT][-1])
    assert (bars[400:450, 30:50] != 60).any() and not (arrows[400:450, 30:50] != 60).any()
    assert ctx.set_parameters({'variant': 'multi_arrows'}).successful
    g.feed(300 * MS, taxels=1.0)
    short = image_to_numpy(g.out[FRONT_OUT][-1]).copy()
    assert ctx.set_parameters({'lambda': 0.05}).successful  # the paper's and the rig file's name
    assert ctx.get_parameter('lambda') == 0.05
    g.feed(400 * MS, taxels=1.0)
    long = image_to_numpy(g.out[FRONT_OUT][-1]).copy()
    assert ctx.set_parameters({'sigma': 2.0}).successful
    g.feed(500 * MS, taxels=1.0)
    spread = image_to_numpy(g.out[FRONT_OUT][-1])
    assert (g.node.engine.settings.lambda_, g.node.engine.settings.sigma) == (0.05, 2.0)
    drawn = [int((img != 60).any(axis=2).sum()) for img in (short, long, spread)]
    rows = [np.ptp(np.flatnonzero((img != 60).any(axis=(1, 2)))) for img in (long, spread)]
    assert drawn[1] > drawn[0] * 1.2  # lambda 2.5x: longer arrows (horizontal in this view)
    assert rows[1] > 1.5 * rows[0]  # sigma 2: the taxel grids (vertical here) twice as tall
    assert ctx.set_parameters({'variant': 'binbars'}).successful
    assert not ctx.set_parameters({'variant': 'arrows'}).successful
    assert not ctx.set_parameters({'alpha': 2.0}).successful
    assert not ctx.set_parameters({'rig': 'other.yaml'}).successful  # read-only
    assert g.node.engine.settings.variant == 'binbars'


def test_parameter_defaults_come_from_the_rig(bench_rig) -> None:
    g = Graph(bench_rig)
    assert g.node.params.variant == 'multi_arrows' and g.node.params.alpha == 1.0  # the bench rig's overlay block
    g = Graph(bench_rig, variant='avg_arrow', alpha=0.3)
    assert (g.node.engine.settings.variant, g.node.engine.settings.alpha) == ('avg_arrow', 0.3)
    with pytest.raises(ConfigError, match="rig: give the rig file"):
        Executor().spawn(OverlayNode, 'overlay', parameters={})
    with pytest.raises(ConfigError, match='alpha'):
        Executor().spawn(OverlayNode, 'overlay', parameters={'rig': str(bench_rig), 'alpha': 3.0})


def test_robot_description_topic_and_tac_view(write_rig) -> None:
    rig = write_rig(robot='robot:\n  robot_description: /robot_description\n  base_frame: base\n')
    g = Graph(rig, tac_view=True)
    g.feed(100 * MS)
    g.ex.spin_for(1.0)
    assert 'no robot model yet' in g.status('camera front').message
    g.ex.inject('/robot_description', 'std_msgs/msg/String', msg_class('std_msgs/msg/String')(data=BENCH_URDF), g.ex.now_ns())
    g.feed(g.ex.now_ns() + 10 * MS)
    g.ex.spin_for(1.0)
    assert g.status('kinematics').message == 'URDF from robot_description'
    assert g.status('camera front').message == 'multi_arrows: drawn'
    tac = g.out['/vt/tac_view']
    assert len(tac) == 2 and (tac[-1].encoding, tac[-1].width, tac[-1].height) == ('rgb8', 480, 240)
    assert LATCHED.durability.value == 'transient_local'


def test_node_is_registered_and_imports_without_rclpy() -> None:
    nodes = {e.name: e.value for e in metadata.entry_points(group='vt_runtime.nodes')}
    assert nodes['overlay_node'] == 'vt_overlay.overlay_node:OverlayNode'
    scripts = {e.name: e.value for e in metadata.entry_points(group='console_scripts')}
    assert scripts['vt-overlay'] == 'vt_overlay.cli:main' and scripts['overlay_node'] == 'vt_overlay.overlay_node:main'
    code = 'import sys, vt_overlay.overlay_node; assert "vt_runtime.ros_adapter" not in sys.modules and "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True)


def test_silent_inputs_are_reported_once(bench_rig, caplog) -> None:
    import logging

    g = Graph(bench_rig)
    with caplog.at_level(logging.WARNING):
        g.ex.spin_for(6.0)
    warnings = [r.getMessage() for r in caplog.records if 'no message after 5 s' in r.getMessage()]
    assert len(warnings) == 1
    assert '/cam/front/image_raw' in warnings[0] and '/joint_states' in warnings[0] and '/vt/taxels' in warnings[0]


def test_rejected_taxels_and_camera_info_recover_to_ok_with_counts(bench_rig) -> None:
    """One malformed TaxelArray or CameraInfo is an ERROR until the next good one, and stays counted."""
    from vt_msgs_py.convert import CameraIntrinsics, intrinsics_to_camera_info

    g = Graph(bench_rig)
    bad = numpy_to_taxels(np.zeros((2, 8, 3)), ['left', 'right'], True, 50 * MS)
    bad.taxels_per_pad = 9  # 16 readings for 2 x 9: rejected by the converter
    g.ex.inject('/vt/taxels', 'vt_msgs/msg/TaxelArray', bad, 50 * MS)
    good_info = intrinsics_to_camera_info(CameraIntrinsics(640, 480, np.array([[500.0, 0, 320], [0, 520, 240], [0, 0, 1]]),
                                                           np.zeros(5), 'plumb_bob', 'front'), 50 * MS)
    bad_info = intrinsics_to_camera_info(CameraIntrinsics(640, 480, np.array([[500.0, 0, 320], [0, 520, 240], [0, 0, 1]]),
                                                          np.zeros(5), 'plumb_bob', 'front'), 50 * MS)
    bad_info.width = 0
    g.ex.inject('/cam/front/camera_info', 'sensor_msgs/msg/CameraInfo', bad_info, 50 * MS)
    g.ex.spin_for(1.2)
    taxels, info = g.status('taxels'), g.status('camera_info front')
    assert taxels.level == 2 and taxels.message.startswith('rejected a TaxelArray: ')
    assert info.level == 2 and info.message.startswith('rejected a CameraInfo: CameraInfo.width')
    for _ in range(3):
        g.ex.inject('/cam/front/camera_info', 'sensor_msgs/msg/CameraInfo', good_info, g.ex.now_ns() + MS)
        g.feed(g.ex.now_ns() + 20 * MS)
    g.ex.spin_for(1.2)
    taxels, info = g.status('taxels'), g.status('camera_info front')
    assert taxels.level == 0 and taxels.message.startswith('TaxelArray accepted (1 rejected, the last: ')
    assert {kv.key: kv.value for kv in taxels.values} == {'accepted': '3', 'rejected': '1'}
    assert info.level == 0 and info.message.startswith('CameraInfo accepted (1 rejected, the last: CameraInfo.width')
    assert {kv.key: kv.value for kv in info.values} == {'accepted': '3', 'rejected': '1'}
    assert g.status('camera front').message == 'multi_arrows: drawn'


def test_compressed_key_subscribes_a_compressed_image_outside_image_transport_naming(write_rig) -> None:
    """Real recorders name CompressedImage topics freely (``/compressed_image``): the rig says what it is."""
    cameras = textwrap.dedent('''\
        cameras:
          - name: side
            image_topic: /side/compressed_image
            compressed: true
            intrinsics: {width: 320, height: 240, K: [250, 0, 160, 0, 250, 120, 0, 0, 1], D: []}
            parent: base
            xyz: [0, 0, 0]
            rpy: [-1.5707963267948966, 0.0, -1.5707963267948966]
        ''')
    g = Graph(write_rig('compressed.yaml', cameras=cameras))
    out: list = []
    g.probe.create_subscription('sensor_msgs/msg/CompressedImage', '/side/image_overlay', out.append, SENSOR_DATA)
    g.ex.inject('/joint_states', 'sensor_msgs/msg/JointState', dict_to_joint_state({'lift': 0.0}, 99 * MS), 99 * MS)
    reading = np.zeros((2, 9, 3))
    reading[:, :, 1] = 0.6
    g.ex.inject('/vt/taxels', 'vt_msgs/msg/TaxelArray', numpy_to_taxels(reading, ['left', 'right'], True, 98 * MS), 98 * MS)
    side = numpy_to_compressed(np.full((240, 320, 3), 60, np.uint8), 'png', 100 * MS, 'side', encoding='rgb8')
    g.ex.inject('/side/compressed_image', 'sensor_msgs/msg/CompressedImage', side, 100 * MS)
    g.ex.spin_for(1.0)
    assert len(out) == 1 and (compressed_to_numpy(out[0]) != 60).any()
    assert g.status('camera side').message == 'multi_arrows: drawn'
    # without the key the name decides: an Image topic, and a CompressedImage on it is refused by the bus
    g = Graph(write_rig('named.yaml', cameras=cameras.replace('    compressed: true\n', '')))
    with pytest.raises(ConfigError, match='uses sensor_msgs/msg/CompressedImage but the topic carries sensor_msgs/msg/Image'):
        g.ex.inject('/side/compressed_image', 'sensor_msgs/msg/CompressedImage', side, 100 * MS)
