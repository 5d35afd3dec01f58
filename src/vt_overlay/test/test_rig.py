"""Rig file loading: defaults, layouts, axes, topic naming and errors naming file, field and value."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from overlay_testkit import RIG, URDF

from vt_msgs_py.errors import ConfigError
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.rig import load_rig, overlay_topic_for


def test_repo_rig_loads_with_paths_relative_to_the_file() -> None:
    rig = load_rig(RIG)
    assert rig.robot.urdf == URDF.resolve()
    assert [c.name for c in rig.cameras] == ['external', 'wrist']
    assert rig.cameras[0].overlay_topic == '/camera/external/color/image_overlay'
    assert rig.cameras[1].overlay_topic == '/camera/wrist/color/image_overlay/compressed'
    assert rig.cameras[1].compressed and rig.cameras[1].msg_type == 'sensor_msgs/msg/CompressedImage'
    assert rig.cameras[0].intrinsics.K[0, 0] == pytest.approx(616.8246459960938)
    assert rig.sensor.taxels_per_pad == 9 and (rig.sensor.rows, rig.sensor.cols) == (3, 3)
    assert [p.color for p in rig.sensor.pads] == [(0, 200, 255), (255, 0, 160)]
    rig.check_links(RobotModel.from_file(URDF).link_names)


def test_repo_rig_pads_face_each_other_on_the_inner_finger_faces() -> None:
    rig = load_rig(RIG)
    left, right = rig.sensor.pads
    # pad z (outward normal) of the left pad points to -y of its finger, the right one to +y
    np.testing.assert_allclose(left.link_M_pad[:3, 2], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(right.link_M_pad[:3, 2], [0, 1, 0], atol=1e-12)
    for pad in (left, right):
        np.testing.assert_allclose(pad.link_M_pad[:3, 0], [0, 0, 1], atol=1e-12)  # x towards the fingertip
        r = pad.link_M_pad[:3, :3]
        np.testing.assert_allclose(np.cross(r[:, 2], r[:, 0]), r[:, 1], atol=1e-12)  # y = z x x


def test_grid_layout_follows_the_index_convention(bench_rig) -> None:
    rig = load_rig(bench_rig)
    pos = rig.sensor.positions
    assert pos.shape == (9, 3)
    # taxel i = r * cols + c sits at ((c - 1) * pitch, (r - 1) * pitch, 0)
    np.testing.assert_allclose(pos[0], [-0.01, -0.01, 0])
    np.testing.assert_allclose(pos[5], [0.01, 0.0, 0])
    np.testing.assert_allclose(pos[7], [0.0, 0.01, 0])


def test_overlay_defaults_from_design(write_rig) -> None:
    rig = load_rig(write_rig(overlay=''))
    ov = rig.overlay
    assert (ov.variant, ov.sigma, ov.lambda_, ov.alpha, ov.threshold, ov.tac_view) == ('avg_arrow', 1.0, 0.02, 0.8, 0.05, False)
    assert (ov.binbars.x, ov.binbars.y, ov.binbars.width, ov.binbars.height) == (0.05, 0.95, 0.03, 0.3)
    assert rig.robot.joint_state_topic == '/joint_states' and rig.robot.joint_names == {}


def test_explicit_positions_and_axes_mapping(write_rig) -> None:
    sensor = textwrap.dedent('''\
        sensor:
          layout: {positions: [[0, 0, 0], [0.01, 0, 0]]}
          pads:
            - {name: left, link: finger, color: [1, 2, 3], axes: [x, -y, -z]}
            - {name: right, link: thumb, color: [4, 5, 6], axes: [-z, x, y]}
        ''')
    rig = load_rig(write_rig(sensor=sensor))
    assert rig.sensor.taxels_per_pad == 2 and rig.sensor.rows is None
    left, right = rig.sensor.pads
    chip = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(left.axes @ chip, [1, -2, -3])
    np.testing.assert_allclose(right.axes @ chip, [-3, 1, 2])


@pytest.mark.parametrize(('image', 'overlay'), [
    ('/camera/external/color/image_raw', '/camera/external/color/image_overlay'),
    ('/camera/wrist/color/image_raw/compressed', '/camera/wrist/color/image_overlay/compressed'),
    ('/front/image', '/front/image_overlay'),
])
def test_overlay_topic_naming(image: str, overlay: str) -> None:
    assert overlay_topic_for(image) == overlay


@pytest.mark.parametrize(('block', 'text', 'message'), [
    ('cameras', 'cameras:\n  - {name: a, image_topic: /a/image_raw, info_topic: /a/info, parent: base, xyz: [0, 0], rpy: [0, 0, 0]}\n',
     'rig.yaml: cameras[0].xyz: expected a list of 3 numbers, got [0, 0]'),
    ('cameras', 'cameras:\n  - {name: a, image_topic: /a/image_raw, parent: base, xyz: [0, 0, 0], rpy: [0, 0, 0]}\n',
     'rig.yaml: cameras[0].info_topic: give info_topic'),
    ('overlay', 'overlay:\n  variant: arrows\n', "rig.yaml: overlay.variant: 'arrows' is not one of"),
    ('overlay', 'overlay:\n  alpha: 1.5\n', 'rig.yaml: overlay.alpha: 1.5 is outside [0, 1]'),
    ('sensor', 'sensor:\n  layout: {rows: 3, cols: 3, pitch: 0.01}\n  pads:\n    - {name: l, link: finger, color: [0, 0, 300]}\n',
     'rig.yaml: sensor.pads[0].color: expected [r, g, b] integers 0..255, got [0, 0, 300]'),
    ('sensor', 'sensor:\n  layout: {rows: 3, cols: 3, pitch: 0.01}\n  pads:\n    - {name: l, link: finger, color: [0, 0, 0], axes: [x, x, z]}\n',
     'rig.yaml: sensor.pads[0].axes: [\'x\', \'x\', \'z\'] uses a chip axis twice'),
    ('robot', 'robot:\n  urdf: missing.urdf\n', "rig.yaml: robot.urdf: '"),
])
def test_bad_fields_name_file_field_and_value(write_rig, block: str, text: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_rig(write_rig(**{block: text}))
    assert str(info.value).startswith(message)


def test_a_link_the_urdf_lacks_is_named_with_its_field(write_rig) -> None:
    cams = textwrap.dedent('''\
        cameras:
          - {name: a, image_topic: /a/image_raw, info_topic: /a/info, parent: base, xyz: [0, 0, 0], rpy: [0, 0, 0]}
          - {name: b, image_topic: /b/image_raw, info_topic: /b/info, parent: link_eef2, xyz: [0, 0, 0], rpy: [0, 0, 0]}
        ''')
    path = write_rig(cameras=cams)
    rig = load_rig(path)
    robot = RobotModel.from_file(rig.robot.urdf)
    with pytest.raises(ConfigError) as info:
        OverlayEngine(rig, robot)
    assert str(info.value) == "rig.yaml: cameras[1].parent: 'link_eef2' is not a URDF link"
    with pytest.raises(ConfigError, match=r"cameras\[1\].parent: 'link_eef2' is not a URDF link"):
        rig.check_links(robot.link_names)


def test_unreadable_or_invalid_yaml(tmp_path) -> None:
    with pytest.raises(ConfigError, match='cannot read the rig file'):
        load_rig(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('robot: [unclosed\n')
    with pytest.raises(ConfigError, match='bad.yaml: not valid YAML'):
        load_rig(bad)
    binary = tmp_path / 'rig.png'  # a wrong file passed as --rig
    binary.write_bytes(b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe')
    with pytest.raises(ConfigError, match=r'rig\.png: cannot read the rig file: not UTF-8 text'):
        load_rig(binary)


def test_equidistant_intrinsics_load_and_project(write_rig) -> None:
    """The README lists equidistant (fisheye) among the rig's distortion models, as CameraInfo carries it."""
    cams = textwrap.dedent('''\
        cameras:
          - name: a
            image_topic: /a/image_raw
            intrinsics: {width: 640, height: 480, K: [500, 0, 320, 0, 520, 240, 0, 0, 1], D: [0.1, 0.01, 0, 0],
                         distortion_model: equidistant}
            parent: base
            xyz: [0, 0, 0]
            rpy: [0, 0, 0]
        ''')
    rig = load_rig(write_rig(cameras=cams))
    assert rig.cameras[0].intrinsics.distortion_model == 'equidistant'
    OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))  # the camera model accepts it too
    with pytest.raises(ConfigError, match=r"cameras\[0\].intrinsics.distortion_model: 'fisheye' is not one of "
                                          r'plumb_bob, rational_polynomial, equidistant, none'):
        load_rig(write_rig(cameras=cams.replace('equidistant', 'fisheye')))


CAMERA = '  - {{name: a, image_topic: {topic}, info_topic: /a/info, parent: base, xyz: [0, 0, 0], rpy: [0, 0, 0]{extra}}}\n'


@pytest.mark.parametrize(('topic', 'extra', 'compressed'), [
    ('/a/image_raw', '', False),
    ('/a/image_raw/compressed', '', True),
    ('/a/compressed_image', ', compressed: true', True),  # the real bags' name for a CompressedImage topic
    ('/a/image_raw/compressed', ', compressed: false', False),
])
def test_compressed_key_defaults_from_the_topic_name(write_rig, topic: str, extra: str, compressed: bool) -> None:
    cam = load_rig(write_rig(cameras='cameras:\n' + CAMERA.format(topic=topic, extra=extra))).cameras[0]
    assert (cam.compressed, cam.compressed_given) == (compressed, bool(extra))
    assert cam.msg_type == ('sensor_msgs/msg/CompressedImage' if compressed else 'sensor_msgs/msg/Image')
    with pytest.raises(ConfigError, match=r"cameras\[0\].compressed: expected true or false, got 'yes'"):
        load_rig(write_rig(cameras='cameras:\n' + CAMERA.format(topic=topic, extra=", compressed: 'yes'")))


def test_unknown_keys_are_warned_of_naming_file_and_field(write_rig, caplog) -> None:
    path = write_rig(overlay='overlay:\n  lamda: 0.04\n  binbars: {hieght: 0.2}\n',
                     cameras='cameras:\n' + CAMERA.format(topic='/a/image_raw', extra=', info_topc: /a/x'))
    with caplog.at_level('WARNING', logger='vt_overlay.rig'):
        rig = load_rig(path)
    assert rig.overlay.lambda_ == 0.02  # ignored, and now said so
    warned = '\n'.join(caplog.messages)
    assert 'rig.yaml: overlay.lamda: unknown key, ignored (known here: variant, sigma, lambda,' in warned
    assert 'rig.yaml: overlay.binbars.hieght: unknown key, ignored' in warned
    assert 'rig.yaml: cameras[0].info_topc: unknown key, ignored' in warned
    assert len(caplog.messages) == 3
    caplog.clear()
    with caplog.at_level('WARNING', logger='vt_overlay.rig'):
        load_rig(RIG)
    assert caplog.messages == []  # the repo's rig uses the format's keys only
