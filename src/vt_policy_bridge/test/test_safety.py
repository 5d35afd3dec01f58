"""Every safety rule: refused, clamped or held, counted, and what was actually sent returned."""

from __future__ import annotations

import numpy as np
import pytest

from vt_policy_bridge.actions import Command, Pose
from vt_policy_bridge.backends.base import BackendOptions
from vt_policy_bridge.backends.dry_run import HOME_JOINTS, DryRunBackend
from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.rotations import matrix_to_rotvec, rotation_angle, rotvec_to_matrix
from vt_policy_bridge.safety import SafetyLayer, SafetyLimits

DOWN = rotvec_to_matrix([np.pi, 0, 0])
HOME = Pose(np.array([0.4, 0.0, 0.3]), DOWN)


@pytest.fixture
def rig(kinematics):
    backend = DryRunBackend(BackendOptions(clock_ns=lambda: 0, arm_joints=DEFAULT_ARM_JOINTS, kinematics=kinematics,
                                           settings={'log_commands': False}))
    backend.connect()
    events = []
    safety = SafetyLayer(backend, SafetyLimits(), kinematics.limits, kinematics, events.append)
    safety.anchor(HOME, HOME_JOINTS, new_episode=True)
    return safety, backend, events


def pose_command(position, rotation=DOWN, closed=False, raw=None):
    raw = np.zeros(7) if raw is None else raw
    return Command(Pose(np.asarray(position, float), rotation), None, closed, raw)


def kinds(backend):
    return [kind for kind, _, _ in backend.commands]


def test_a_command_inside_every_limit_is_sent_unchanged(rig):
    safety, backend, events = rig
    sent = safety.send(pose_command([0.41, 0.0, 0.29]), HOME_JOINTS, 1)
    np.testing.assert_allclose(sent.pose.position, [0.41, 0.0, 0.29])
    assert sent.clamped == () and events == [] and safety.total_interventions == 0
    assert kinds(backend)[-2:] == ['gripper', 'pose'] and sent.gripper_closure == 0.0  # the gripper first
    # the gripper is only re-sent when it changes
    again = safety.send(pose_command([0.41, 0.0, 0.28]), HOME_JOINTS, 2)
    assert again.gripper_closure is None and kinds(backend)[-1] == 'pose'


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_non_finite_actions_are_refused_and_the_arm_holds(rig, bad):
    safety, backend, events = rig
    raw = np.zeros(7)
    raw[2] = bad
    assert safety.send(pose_command([0.4, 0.0, bad], raw=raw), HOME_JOINTS, 5) is None
    assert safety.counts['non_finite'] == 1 and events[0].reason == 'non_finite' and events[0].stamp_ns == 5
    assert kinds(backend)[-1] == 'hold' and 'pose' not in kinds(backend)


def test_translation_step_is_clamped_to_the_limit(rig):
    safety, _, events = rig
    sent = safety.send(pose_command([0.5, 0.0, 0.3]), HOME_JOINTS, 1)  # 100 mm in one step
    np.testing.assert_allclose(sent.pose.position, [0.43, 0.0, 0.3])
    assert sent.clamped == ('step_translation',) and safety.counts['step_translation'] == 1
    assert '100.0 mm step clamped to 30.0 mm' in events[0].detail


def test_rotation_step_is_clamped_along_the_geodesic(rig):
    safety, _, _ = rig
    target = rotvec_to_matrix([0, 0, 0.6]) @ DOWN
    sent = safety.send(pose_command([0.4, 0.0, 0.3], target), HOME_JOINTS, 1)
    assert rotation_angle(sent.pose.rotation @ DOWN.T) == pytest.approx(0.15)
    np.testing.assert_allclose(sent.pose.rotation, rotvec_to_matrix([0, 0, 0.15]) @ DOWN, atol=1e-9)
    assert 'step_rotation' in sent.clamped


def test_workspace_box_clamps_the_target(rig):
    safety, _, events = rig
    safety.limits = SafetyLimits(workspace_min=(0.15, -0.45, 0.295), workspace_max=(0.405, 0.002, 0.65))
    sent = safety.send(pose_command([0.41, 0.005, 0.29]), HOME_JOINTS, 1)  # out on x, y and z
    np.testing.assert_allclose(sent.pose.position, [0.405, 0.002, 0.295])
    assert sent.clamped == ('workspace',) and safety.counts['workspace'] == 1
    assert events[-1].detail == 'target [0.41, 0.005, 0.29] m clamped to [0.405, 0.002, 0.295] m'


def test_pose_step_driving_a_joint_past_its_limit_is_refused(rig, kinematics):
    safety, backend, events = rig
    safety.limits = SafetyLimits(workspace_min=(-2, -2, -2), workspace_max=(2, 2, 2), max_step_translation_m=1.0,
                                 max_step_rotation_rad=3.0)
    q = dict(HOME_JOINTS, joint4=-0.19198 + 0.08)  # 0.03 rad inside the 0.05 margin band's edge
    safety.anchor(Pose.from_matrix(kinematics.pose(q)), q)
    further = Pose.from_matrix(kinematics.pose(dict(q, joint4=q['joint4'] - 0.05)))
    assert safety.send(Command(further, None, False, np.zeros(7)), q, 1) is None
    assert safety.counts['joint_limit'] == 1 and events[-1].detail.startswith('joint4 at -0.112 rad would move to')
    assert kinds(backend)[-1] == 'hold'
    # moving back towards the middle of the range is allowed
    back = Pose.from_matrix(kinematics.pose(dict(q, joint4=q['joint4'] + 0.05)))
    assert safety.send(Command(back, None, False, np.zeros(7)), q, 2) is not None
    assert safety.counts['joint_limit'] == 1


def test_the_joint_limit_rule_judges_the_converged_ik_not_one_linearized_step(rig, kinematics):
    """joint4 0.05 rad inside its band edge; a 30 mm / 0.15 rad step whose first DLS iterate stays
    inside the band but whose IK solution ends 7 mrad past it: refused."""
    safety, _, events = rig
    safety.limits = SafetyLimits(workspace_min=(-2, -2, -2), workspace_max=(2, 2, 2))
    q = dict(HOME_JOINTS, joint4=-0.0914889)
    start = kinematics.pose(q)
    target = start.copy()
    target[:3, 3] += [-0.0025, -0.0299, -0.0001]
    target[:3, :3] = rotvec_to_matrix([-0.0486, -0.0525, 0.1319]) @ start[:3, :3]
    edge = -0.19198 + 0.05
    one_step = q['joint4'] + kinematics.joint_step(q, target)[3]
    assert one_step > edge  # what a single linearized step would have allowed
    safety.anchor(Pose.from_matrix(start), q)
    assert safety.send(Command(Pose.from_matrix(target), None, False, np.zeros(7)), q, 1) is None
    assert safety.counts['joint_limit'] == 1 and 'would move to -0.149 rad' in events[-1].detail


#: the reviewer's wrist-singularity case (repro_singular.py): joint6 ~ 0, joints 5 and 7 aligned
NEAR_SINGULAR = {'joint1': 0.0, 'joint2': 0.2, 'joint3': 0.0, 'joint4': 1.2, 'joint5': 0.0, 'joint6': 0.02,
                 'joint7': 0.0}


def rotated(start, rotvec):
    return Pose(start.position.copy(), rotvec_to_matrix(rotvec) @ start.rotation)


@pytest.mark.parametrize('max_step_joint_rad, limit', [(0.25, 0.25), (3.0, 3.14 * 0.1)])
def test_a_pose_step_needing_too_fast_joint_moves_near_the_wrist_singularity_is_scaled_back(
        rig, kinematics, max_step_joint_rad, limit):
    """A 0.15 rad rotation (within max_step_rotation_rad) needs 0.546 rad of joint7 in one 0.1 s
    period near joint6 = 0: scaled along the geodesic until the predicted move is within
    max_step_joint_rad, or the URDF velocity (3.14 rad/s) x period when that is the smaller."""
    safety, backend, events = rig
    safety.limits = SafetyLimits(max_step_joint_rad=max_step_joint_rad)
    start = Pose.from_matrix(kinematics.pose(NEAR_SINGULAR))
    safety.anchor(start, NEAR_SINGULAR, new_episode=True)
    target = rotated(start, [0, 0, -0.15])
    assert np.max(np.abs(kinematics.predict_joint_step(NEAR_SINGULAR, target.matrix()))) == pytest.approx(0.546, abs=1e-3)
    sent = safety.send(Command(target, None, False, np.zeros(7)), NEAR_SINGULAR, 1)
    assert sent is not None and sent.clamped == ('joint_step',) and safety.counts == {'joint_step': 1}
    assert events[-1].detail.startswith(f'joint7 step 0.546 rad (5.46 rad/s) above its {limit:.3f} rad limit')
    assert kinds(backend)[-1] == 'pose'
    moved = np.abs(kinematics.predict_joint_step(NEAR_SINGULAR, sent.pose.matrix()))
    assert limit * 0.9 < np.max(moved) <= limit  # scaled down to the limit, not far below it
    # the same rotation axis, a part of the angle, the position kept
    kept = sent.pose.rotation @ start.rotation.T
    np.testing.assert_allclose(matrix_to_rotvec(kept) / rotation_angle(kept), [0, 0, -1], atol=1e-9)
    assert 0.03 < rotation_angle(kept) < 0.1
    np.testing.assert_allclose(sent.pose.position, start.position, atol=1e-12)


def test_a_too_fast_pose_step_without_a_last_target_is_refused(rig, kinematics):
    safety, backend, events = rig
    start = Pose.from_matrix(kinematics.pose(NEAR_SINGULAR))
    safety.anchor(None, NEAR_SINGULAR)
    assert safety.send(Command(rotated(start, [0, 0, -0.15]), None, False, np.zeros(7)), NEAR_SINGULAR, 1) is None
    assert safety.counts == {'joint_step': 1} and events[-1].detail.endswith(': refused')
    assert kinds(backend)[-1] == 'hold'


@pytest.mark.parametrize('step', [[0.029, 0, 0], [0, 0.029, 0], [0, 0, -0.029]])
def test_a_normal_full_size_pose_step_passes_the_joint_step_rule_unchanged(rig, kinematics, step):
    """30 mm and 0.15 rad at the home pose: a predicted joint move of ~0.15 rad, within 0.25 rad."""
    safety, _, events = rig
    home = Pose.from_matrix(kinematics.pose(HOME_JOINTS))
    safety.anchor(home, HOME_JOINTS, new_episode=True)
    target = Pose(home.position + step, rotvec_to_matrix([0, 0, 0.15]) @ home.rotation)
    sent = safety.send(Command(target, None, False, np.zeros(7)), HOME_JOINTS, 1)
    assert sent.clamped == () and events == []
    np.testing.assert_array_equal(sent.pose.position, target.position)
    np.testing.assert_array_equal(sent.pose.rotation, target.rotation)


def test_joint_targets_are_clamped_to_limits_and_step(rig):
    safety, _, events = rig
    q = dict(HOME_JOINTS, joint4=-0.1)
    safety.anchor(None, q)
    target = dict(q, joint2=q['joint2'] + 1.0, joint4=-0.3)
    sent = safety.send(Command(None, target, False, np.zeros(8)), q, 1)
    assert sent.joints['joint2'] == pytest.approx(q['joint2'] + 0.25)   # per-step limit
    assert sent.joints['joint4'] == pytest.approx(-0.19198 + 0.05)      # URDF lower limit plus the margin
    assert sent.clamped == ('joint_step', 'joint_limit')
    assert safety.counts == {'joint_step': 1, 'joint_limit': 1}
    assert sent.joints['joint1'] == q['joint1']


def test_stale_observation_and_server_lost_hold_and_are_counted(rig):
    safety, backend, events = rig
    safety.hold('stale_observation', 'joint_states 412 ms old, limit 200 ms', 7)
    safety.hold('server_lost', 'connection refused', 8)
    assert safety.counts == {'stale_observation': 1, 'server_lost': 1}
    assert [e.reason for e in events] == ['stale_observation', 'server_lost']
    assert kinds(backend)[-2:] == ['hold', 'hold']


def test_estop_stops_at_once_latches_and_refuses_everything(rig):
    safety, backend, events = rig
    safety.estop('operator', 3)
    assert kinds(backend)[-1] == 'stop' and safety.estopped
    assert safety.send(pose_command([0.4, 0.0, 0.3]), HOME_JOINTS, 4) is None
    assert safety.counts['estop'] == 2
    with pytest.raises(BackendError, match='e-stopped'):
        backend.send_pose_target(HOME)  # the backend itself refuses too
    safety.hold('server_lost', 'x', 5)
    assert kinds(backend)[-1] == 'stop'  # no hold sent to a stopped arm
    safety.reset_estop()
    assert not safety.estopped and kinds(backend)[-1] == 'clear_stop'
    assert safety.send(pose_command([0.4, 0.0, 0.3]), HOME_JOINTS, 6) is not None


def test_invalid_limits_are_rejected():
    with pytest.raises(ValueError, match='workspace_min'):
        SafetyLimits(workspace_min=(1, 0, 0), workspace_max=(0, 1, 1))
    with pytest.raises(ValueError, match='max_step_translation_m'):
        SafetyLimits(max_step_translation_m=0)


def test_the_joint_rules_judge_by_what_is_set_on_the_layer(rig, kinematics):
    """A lab narrows a joint's band (or the control period) on the layer for a first run on the
    arm: the joint rules must enforce that, not the values the layer was built with."""
    from vt_policy_bridge.kinematics import JointLimit

    safety, backend, events = rig
    safety.anchor(None, HOME_JOINTS)
    target = dict(HOME_JOINTS, joint1=HOME_JOINTS['joint1'] + 0.1)
    assert safety.send(Command(None, target, False, np.zeros(7)), HOME_JOINTS, 1).clamped == ()
    safety.joint_limits = dict(kinematics.limits, joint1=JointLimit(-0.1, 0.1))
    assert safety.joint_limits['joint1'] == JointLimit(-0.1, 0.1)
    sent = safety.send(Command(None, target, False, np.zeros(7)), HOME_JOINTS, 2)
    assert sent.clamped == ('joint_limit',) and sent.joints['joint1'] == pytest.approx(0.1 - safety.limits.joint_margin_rad)
    # the joint step bound of a pose step is the URDF velocity x the period: a 10x longer period
    # allows 10x the joint move, a 100x lower velocity limit 100x less
    start = Pose.from_matrix(kinematics.pose(NEAR_SINGULAR))
    target_pose = rotated(start, [0, 0, -0.15])  # 0.546 rad of joint7 near the wrist singularity
    safety.joint_limits = kinematics.limits
    safety.limits = SafetyLimits(max_step_joint_rad=3.0)
    safety.period_s = 1.0
    safety.anchor(start, NEAR_SINGULAR)
    assert safety.send(Command(target_pose, None, False, np.zeros(7)), NEAR_SINGULAR, 3).clamped == ()
    safety.velocity_limits = {name: 0.0314 for name in safety.velocity_limits}
    safety.anchor(start, NEAR_SINGULAR)
    assert safety.send(Command(target_pose, None, False, np.zeros(7)), NEAR_SINGULAR, 4).clamped == ('joint_step',)
    assert safety.period_s == 1.0 and safety.kinematics is kinematics
