"""Action decoding: world-frame deltas with left multiplication and action scale, DROID's joint
velocities, and gripper hysteresis."""

from __future__ import annotations

import numpy as np
import pytest

from vt_policy_bridge.actions import ActionDecoder, GripperHysteresis, Pose
from vt_policy_bridge.bridge_params import Params
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.node_setup import delta_reference
from vt_policy_bridge.rotations import rotvec_to_matrix
from vt_policy_bridge.schemas import load_schema


def test_ee_delta_is_world_frame_left_multiplied_and_scaled():
    decoder = ActionDecoder(load_schema('visible_touch_xarm').action, 0.5, DEFAULT_ARM_JOINTS)
    start = Pose(np.array([0.4, 0.0, 0.3]), rotvec_to_matrix([np.pi, 0, 0]))
    step = np.array([0.02, -0.01, 0.004, 0.0, 0.0, 0.2, 1.0])
    command = decoder.decode(step, start, None)
    np.testing.assert_allclose(command.pose.position, [0.41, -0.005, 0.302])
    expected = rotvec_to_matrix([0, 0, 0.1]) @ start.rotation  # R_next = dR @ R (world frame)
    np.testing.assert_allclose(command.pose.rotation, expected, atol=1e-12)
    assert not np.allclose(command.pose.rotation, start.rotation @ rotvec_to_matrix([0, 0, 0.1]))
    assert command.gripper_closed and command.joints is None
    np.testing.assert_array_equal(command.raw, step)


def test_gripper_hysteresis_keeps_state_in_the_band():
    g = GripperHysteresis(close_above=0.5, open_below=-0.5)
    assert [g.update(v) for v in (0.0, 0.6, 0.4, 0.0, -0.4, -0.6, -0.2, 0.49, float('nan'), 0.51)] == [
        False, True, True, True, True, False, False, False, False, True]
    with pytest.raises(ValueError):
        GripperHysteresis(0.0, 0.5)


def test_decoder_reset_starts_from_the_measured_gripper():
    decoder = ActionDecoder(load_schema('visible_touch_xarm').action, 1.0, DEFAULT_ARM_JOINTS)
    decoder.reset(gripper_closed=True)
    pose = Pose(np.zeros(3), np.eye(3))
    assert decoder.decode(np.zeros(7), pose, None).gripper_closed  # 0 is inside the band: stays closed


def test_droid_joint_velocities_follow_the_ik_solver_convention():
    decoder = ActionDecoder(load_schema('droid').action, 1.0, DEFAULT_ARM_JOINTS)
    q = dict.fromkeys(DEFAULT_ARM_JOINTS, 0.1)
    command = decoder.decode(np.array([0.5, -0.25, 0, 0, 0, 0, 1.0, 0.8]), None, q)
    assert command.joints['joint1'] == pytest.approx(0.1 + 0.5 * 0.2)
    assert command.joints['joint2'] == pytest.approx(0.1 - 0.25 * 0.2)
    assert command.joints['joint7'] == pytest.approx(0.1 + 0.2)
    assert command.gripper_closed  # 0.8 > 0.55
    # |v| above 1 is clipped per joint, as openpi's examples/droid/main.py (np.clip(action, -1, 1))
    big = decoder.decode(np.array([4.0, 2.0, 0, 0, 0, 0, 0, 0.5]), None, q)
    assert big.joints['joint1'] == pytest.approx(0.1 + 0.2) and big.joints['joint2'] == pytest.approx(0.1 + 0.2)
    assert big.gripper_closed  # 0.5 is inside the 0.45..0.55 band


def test_droid_joint_velocities_are_clipped_per_joint_as_openpis_droid_example():
    """The reviewer's case: v = [1.5, 0.5, 0, 0, 0, 0, -0.8]. Rescaling by max|v| gave
    [0.2, 0.0667, ..., -0.1067]; openpi's example clips, then DROID's solver multiplies by 0.2."""
    decoder = ActionDecoder(load_schema('droid').action, 1.0, DEFAULT_ARM_JOINTS)
    q = dict.fromkeys(DEFAULT_ARM_JOINTS, 0.0)
    v = np.array([1.5, 0.5, 0, 0, 0, 0, -0.8])
    command = decoder.decode(np.append(v, 0.0), None, q)
    delta = np.array([command.joints[n] for n in DEFAULT_ARM_JOINTS])
    np.testing.assert_allclose(delta, [0.2, 0.1, 0, 0, 0, 0, -0.16], atol=1e-12)
    np.testing.assert_allclose(delta, np.clip(v, -1, 1) * 0.2, atol=1e-12)  # examples/droid/main.py + solver
    # the action scale multiplies after the clip; NaN stays NaN (refused by the safety layer)
    half = ActionDecoder(load_schema('droid').action, 0.5, DEFAULT_ARM_JOINTS).decode(np.append(v, 0.0), None, q)
    assert half.joints['joint1'] == pytest.approx(0.1)
    assert np.isnan(decoder.decode(np.array([np.nan, 0, 0, 0, 0, 0, 0, 0]), None, q).joints['joint1'])


@pytest.mark.parametrize('value, kind, expected', [
    ('auto', 'joint_velocity', 'measured'), ('auto', 'ee_delta', 'commanded'),
    ('commanded', 'joint_velocity', 'commanded'), ('measured', 'ee_delta', 'measured')])
def test_delta_reference_auto_is_measured_for_droid_joint_velocities(value, kind, expected):
    """DROID adds each delta to the measured joints (joint_delta + get_joint_positions())."""
    assert delta_reference(value, kind) == expected
    assert Params().delta_reference == 'auto'


def test_non_finite_steps_decode_to_non_finite_targets_for_the_safety_layer():
    decoder = ActionDecoder(load_schema('visible_touch_xarm').action, 1.0, DEFAULT_ARM_JOINTS)
    command = decoder.decode(np.array([np.nan, 0, 0, 0, 0, 0, 1]), Pose(np.zeros(3), np.eye(3)), None)
    assert not command.pose.is_finite()
