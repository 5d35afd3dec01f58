"""Pinocchio FK against yourdfpy and against joints.json; mimic joints; errors naming the joint or link."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yourdfpy
from overlay_testkit import JOINTS_JSON, URDF, XARM_URDF

from vt_msgs_py.errors import ConfigError
from vt_overlay.geometry import pose_matrix
from vt_overlay.kinematics import FrameSet, JointStateError, KinematicsError, RobotModel, forward_kinematics

LINKS = ['link_eef', 'left_finger', 'right_finger', 'left_inner_knuckle', 'right_outer_knuckle', 'link_tcp', 'link3']


@pytest.fixture(scope='module')
def xarm() -> RobotModel:
    return RobotModel.from_file(XARM_URDF)


@pytest.fixture(scope='module')
def reference() -> yourdfpy.URDF:
    return yourdfpy.URDF.load(str(XARM_URDF), load_meshes=False, build_scene_graph=True, build_collision_scene_graph=False,
                              load_collision_meshes=False)


def configurations(robot: RobotModel, rng: np.random.Generator, count: int) -> list[dict[str, float]]:
    out = []
    for k in range(count):
        q = {f'joint{i}': float(rng.uniform(-2.0, 2.0)) for i in range(1, 8)}
        q['drive_joint'] = [0.0, 0.85][k % 2] if k < 4 else float(rng.uniform(0.0, 0.85))
        out.append(q)
    return out


def test_fk_matches_yourdfpy_for_random_configurations(xarm: RobotModel, reference: yourdfpy.URDF) -> None:
    frames = FrameSet(xarm, [('t', link) for link in LINKS], 'link_base')
    assert set(xarm.actuated) == {f'joint{i}' for i in range(1, 8)} | {'drive_joint'}
    for q in configurations(xarm, np.random.default_rng(7), 24):  # includes open (0) and closed (0.85)
        ours = frames.compute(q)
        reference.update_cfg(q)
        for k, link in enumerate(LINKS):
            theirs = reference.get_transform(link, 'link_base')
            assert np.abs(ours[k][:3, 3] - theirs[:3, 3]).max() <= 1e-9, (link, q)
            assert np.abs(ours[k][:3, :3] - theirs[:3, :3]).max() <= 1e-9, (link, q)


def test_mimic_joints_follow_drive_joint(xarm: RobotModel) -> None:
    q = xarm.q_from_positions({**{f'joint{i}': 0.0 for i in range(1, 8)}, 'drive_joint': 0.6})
    for name in ('left_finger_joint', 'left_inner_knuckle_joint', 'right_outer_knuckle_joint',
                 'right_finger_joint', 'right_inner_knuckle_joint'):
        jid = xarm.model.getJointId(name)
        assert q[xarm.model.joints[jid].idx_q] == pytest.approx(0.6)
    assert set(xarm.mimics) == {'left_finger_joint', 'left_inner_knuckle_joint', 'right_outer_knuckle_joint',
                                'right_finger_joint', 'right_inner_knuckle_joint'}


def test_mimic_multiplier_and_offset_are_parsed() -> None:
    text = XARM_URDF.read_text().replace(
        '<mimic joint="drive_joint" multiplier="1" offset="0"/>', '<mimic joint="drive_joint" multiplier="2" offset="0.1"/>', 1)
    robot = RobotModel(text, 'edited.urdf')
    first = next(iter(robot.mimics.values()))
    assert (first.multiplier, first.offset) == (2.0, 0.1)
    q = robot.q_from_positions({**{f'joint{i}': 0.0 for i in range(1, 8)}, 'drive_joint': 0.3})
    jid = robot.model.getJointId(first.joint)
    assert q[robot.model.joints[jid].idx_q] == pytest.approx(0.7)


def test_our_urdf_matches_the_joint_table() -> None:
    facts = json.loads(JOINTS_JSON.read_text())
    root = ET.fromstring(URDF.read_text())
    assert {link.get('name') for link in root.findall('link')} == set(facts['links'])
    assert not root.findall('.//mesh'), 'primitive geometry only'
    ours = {j.get('name'): j for j in root.findall('joint')}
    assert set(ours) == {j['name'] for j in facts['joints']}
    for fact in facts['joints']:
        joint = ours[fact['name']]
        assert joint.get('type') == fact['type']
        assert joint.find('parent').get('link') == fact['parent'] and joint.find('child').get('link') == fact['child']
        origin = joint.find('origin')
        np.testing.assert_allclose([float(v) for v in origin.get('xyz').split()], fact['origin']['xyz'], atol=1e-12)
        np.testing.assert_allclose([float(v) for v in origin.get('rpy').split()], fact['origin']['rpy'], atol=1e-12)
        if 'axis' in fact:
            np.testing.assert_allclose([float(v) for v in joint.find('axis').get('xyz').split()], fact['axis'])
            limit = joint.find('limit')
            assert float(limit.get('lower')) == fact['limit']['lower'] and float(limit.get('upper')) == fact['limit']['upper']
        mimic = joint.find('mimic')
        assert (mimic is not None) == ('mimic' in fact)
        if mimic is not None:
            assert mimic.get('joint') == fact['mimic']['joint']
            assert float(mimic.get('multiplier')) == fact['mimic']['multiplier']


def test_our_urdf_reproduces_the_derived_transforms() -> None:
    facts = json.loads(JOINTS_JSON.read_text())
    robot = RobotModel.from_file(URDF)
    zero = {f'joint{i}': 0.0 for i in range(1, 8)}
    for key, pose in facts['derived_link_eef_to'].items():
        link, drive = key.split('@')
        frames = FrameSet(robot, [('t', link)], 'link_eef')
        got = frames.compute({**zero, 'drive_joint': float(drive)})[0]
        np.testing.assert_allclose(got, pose_matrix(pose['xyz'], pose['rpy']), atol=1e-6, err_msg=key)
    home = facts['home_pose_link_base_to']
    frames = FrameSet(robot, [('t', 'link_eef'), ('t', 'link_tcp')], 'link_base')
    got = frames.compute({**zero, 'drive_joint': 0.0})
    for k, link in enumerate(('link_eef', 'link_tcp')):
        np.testing.assert_allclose(got[k][:3, 3], home[link]['xyz'], atol=2e-6)
        np.testing.assert_allclose(got[k][:3, :3], pose_matrix([0, 0, 0], home[link]['rpy'])[:3, :3], atol=2e-5)


def test_our_urdf_agrees_with_upstream_fk(xarm: RobotModel) -> None:
    ours = RobotModel.from_file(URDF)
    a = FrameSet(ours, [('t', link) for link in LINKS], 'link_base')
    b = FrameSet(xarm, [('t', link) for link in LINKS], 'link_base')
    for q in configurations(ours, np.random.default_rng(3), 6):
        np.testing.assert_allclose(a.compute(q), b.compute(q), atol=1e-12)


def test_static_links_and_general_fk_agree(xarm: RobotModel) -> None:
    frames = FrameSet(xarm, [('a', 'left_finger'), ('b', 'link_base'), ('c', 'world')], 'link_base')
    assert frames.static_links == {'link_base', 'world'}
    q = {**{f'joint{i}': 0.3 for i in range(1, 8)}, 'drive_joint': 0.5}
    general = forward_kinematics(xarm.model, xarm.create_data(), xarm.q_from_positions(q), frames.ids, frames.base_id)
    np.testing.assert_allclose(frames.compute(q), general, atol=1e-15)
    np.testing.assert_allclose(frames.static_pose('link_base'), np.eye(4))


def test_missing_and_non_finite_joints_are_named(xarm: RobotModel) -> None:
    q = {f'joint{i}': 0.0 for i in range(1, 8)}
    with pytest.raises(JointStateError, match="'drive_joint'.*no position"):
        xarm.q_from_positions(q)
    with pytest.raises(JointStateError, match="'joint3'.*non-finite"):
        xarm.q_from_positions({**q, 'joint3': math.nan, 'drive_joint': 0.0})


def test_unknown_link_is_a_config_error_naming_the_rig_field(xarm: RobotModel) -> None:
    with pytest.raises(ConfigError) as info:
        FrameSet(xarm, [('cameras[1].parent', 'link_eef2')], 'link_base', 'rig.yaml')
    assert str(info.value) == "rig.yaml: cameras[1].parent: 'link_eef2' is not a URDF link"


def test_bad_urdf_names_its_source() -> None:
    with pytest.raises(KinematicsError, match='broken.urdf: not valid URDF XML'):
        RobotModel('<robot><link name="a"></robot>', 'broken.urdf')
    with pytest.raises(KinematicsError, match='mimics .nope., which is not a joint'):
        RobotModel('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
                   '<child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
                   '<mimic joint="nope"/></joint></robot>', 'm.urdf')
