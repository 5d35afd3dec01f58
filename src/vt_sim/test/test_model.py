"""The MuJoCo model agrees with the URDF (Pinocchio FK), the gripper with joints.json, the pads with the rig."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vt_msgs_py.testing import shared_data
from vt_overlay.geometry import rpy_matrix
from vt_overlay.kinematics import RobotModel, forward_kinematics
from vt_sim.config import ARM_JOINTS
from vt_sim.errors import SimModelError
from vt_sim.model import PUBLISHED_JOINTS, SimRig
from vt_sim.urdf_chain import parse_urdf

LINKS = ('link1', 'link2', 'link3', 'link4', 'link5', 'link6', 'link7', 'link_eef', 'xarm_gripper_base_link',
         'left_outer_knuckle', 'left_finger', 'left_inner_knuckle', 'right_outer_knuckle', 'right_finger',
         'right_inner_knuckle', 'link_tcp')


def test_model_has_the_urdf_joints_and_actuators(sim: SimRig) -> None:
    model = sim.model
    joints = [model.joint(i).name for i in range(model.njnt)]
    assert joints[:8] == list(PUBLISHED_JOINTS)
    assert {'left_finger_joint', 'left_inner_knuckle_joint', 'right_outer_knuckle_joint', 'right_finger_joint',
            'right_inner_knuckle_joint'} <= set(joints)
    assert [model.actuator(i).name for i in range(model.nu)] == list(PUBLISHED_JOINTS)
    assert model.neq == 5  # the five mimic joints
    assert model.vis.quality.shadowsize == 0
    assert set(sim.joint_positions()) == set(PUBLISHED_JOINTS)


def test_body_poses_match_pinocchio_fk(sim: SimRig) -> None:
    robot = RobotModel.from_file(sim.rig.robot.urdf)
    data = robot.create_data()
    ids = [robot.frame_id(link) for link in LINKS]
    base = robot.frame_id('link_base')
    rng = np.random.default_rng(7)
    for _ in range(5):
        positions = dict(zip(ARM_JOINTS, rng.uniform(-1.5, 1.5, 7), strict=True))
        positions['drive_joint'] = float(rng.uniform(0.0, 0.85))
        sim.set_joint_positions(positions)
        expected = forward_kinematics(robot.model, data, robot.q_from_positions(positions), ids, base)
        for link, pose in zip(LINKS, expected, strict=True):
            got = sim.body_pose(link)
            np.testing.assert_allclose(got[:3, 3], pose[:3, 3], atol=1e-9, err_msg=link)
            np.testing.assert_allclose(got[:3, :3], pose[:3, :3], atol=1e-9, err_msg=link)


@pytest.mark.parametrize('drive', [0.0, 0.85])
def test_finger_poses_match_joints_json_when_driven(sim: SimRig, drive: float) -> None:
    """Driven by the actuator (not teleported): the equality-coupled fingers reach the URDF poses."""
    derived = json.loads(shared_data('xarm7/joints.json').read_text())['derived_link_eef_to']
    sim.reset(gripper=0.0)
    sim.set_gripper_target(drive)
    sim.step(1000)  # 2 s: plenty to settle in free space
    eef = sim.body_pose('link_eef')
    for finger in ('left_finger', 'right_finger'):
        eef_m_finger = np.linalg.inv(eef) @ sim.body_pose(finger)
        facts = derived[f'{finger}@{drive}']
        np.testing.assert_allclose(eef_m_finger[:3, 3], facts['xyz'], atol=2e-4, err_msg=finger)
        np.testing.assert_allclose(eef_m_finger[:3, :3], rpy_matrix(facts['rpy']), atol=5e-3, err_msg=finger)


def test_pads_sit_where_the_rig_file_says(sim: SimRig) -> None:
    """The pad site (used by the contact extraction) is the rig's link_M_pad on the finger link."""
    sim.set_joint_positions({'drive_joint': 0.4})
    for index, pad in enumerate(sim.rig.sensor.pads):
        expected = sim.body_pose(pad.link) @ pad.link_M_pad
        np.testing.assert_allclose(sim.pad_pose(index), expected, atol=1e-9)
    # The pads face each other: normals opposite, and pointing at the other pad.
    left, right = sim.pad_pose('left'), sim.pad_pose('right')
    assert left[:3, 2] @ right[:3, 2] == pytest.approx(-1.0)
    assert left[:3, 2] @ (right[:3, 3] - left[:3, 3]) > 0


def test_arm_servos_track_a_joint_target(sim: SimRig) -> None:
    target = np.array(sim.config.home) + np.array([0.3, 0.2, -0.2, 0.2, 0.3, -0.2, 0.5])
    sim.set_arm_target(target)
    sim.step(1500)
    np.testing.assert_allclose(sim.arm_positions(), target, atol=5e-3)


def test_bad_urdf_is_named() -> None:
    with pytest.raises(SimModelError, match=r"bad.urdf: joint 'j1'.*limit"):
        parse_urdf('<robot name="r"><link name="a"/><link name="b"/>'
                   '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint></robot>', 'bad.urdf')
    with pytest.raises(SimModelError, match="refers to link 'c'"):
        parse_urdf('<robot name="r"><link name="a"/><joint name="j" type="fixed"><parent link="a"/>'
                   '<child link="c"/></joint></robot>', 'bad.urdf')
    with pytest.raises(SimModelError, match='not valid URDF XML'):
        parse_urdf('<robot', 'bad.urdf')
