"""The observation builder refuses stale inputs with their age, merges joints by name, and
computes the state from FK."""

from __future__ import annotations

import numpy as np
import pytest

from vt_msgs_py.convert import dict_to_joint_state, numpy_to_compressed, numpy_to_image
from vt_policy_bridge.backends.dry_run import HOME_JOINTS
from vt_policy_bridge.errors import StaleObservationError
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.observation import ObservationBuilder
from vt_policy_bridge.schemas import load_schema

MS = 1_000_000
NOW = 10_000 * MS
EXTERNAL, WRIST = '/camera/external/color/image_overlay', '/camera/wrist/color/image_overlay/compressed'


@pytest.fixture
def builder(kinematics):
    return ObservationBuilder(load_schema('visible_touch_xarm'), kinematics, DEFAULT_ARM_JOINTS)


def images(builder, stamp):
    frame = np.zeros((224, 224, 3), np.uint8)
    builder.on_image(EXTERNAL, numpy_to_image(frame, 'rgb8', stamp_ns=stamp), stamp)
    builder.on_image(WRIST, numpy_to_compressed(frame, 'jpeg', stamp_ns=stamp), stamp)  # the wrist is compressed


def joints(builder, stamp, values=None):
    builder.on_joint_state(dict_to_joint_state(values or {**HOME_JOINTS, 'drive_joint': 0.0}, stamp), stamp)


def test_stale_joint_states_raise_with_their_age(builder):
    images(builder, NOW)
    joints(builder, NOW - 412 * MS)
    with pytest.raises(StaleObservationError, match='^joint_states 412 ms old, limit 200 ms$') as info:
        builder.build(NOW, 'p')
    assert info.value.source == 'joint_states' and info.value.age_ms == pytest.approx(412)


def test_never_received_input_is_named(builder):
    joints(builder, NOW)
    with pytest.raises(StaleObservationError, match=f'^{EXTERNAL} never received, limit 200 ms$'):
        builder.build(NOW, 'p')


def test_stale_image_is_named_by_topic(builder):
    joints(builder, NOW)
    images(builder, NOW - 250 * MS)
    with pytest.raises(StaleObservationError, match=f'{EXTERNAL} 250 ms old'):
        builder.build(NOW, 'p')


def test_fresh_inputs_build_and_report_ages(builder):
    images(builder, NOW - 30 * MS)
    joints(builder, NOW - 5 * MS)
    obs = builder.build(NOW, 'p')
    assert obs.ages_ms == {'joint_states': pytest.approx(5), 'gripper_state': pytest.approx(5),
                           EXTERNAL: pytest.approx(30), WRIST: pytest.approx(30)}
    assert obs.stamp_ns == NOW - 30 * MS


def test_inputs_stamped_in_the_future_after_a_step_back_are_stale_not_fresh(builder):
    """The system clock stepped back 5 s: what was stamped before it lies in the future.

    A clamped age of 0 would call a camera (or a gripper) that went silent at the step fresh for
    the length of the step; the arm must hold until inputs stamped on the new clock arrive. A few ms ahead (a
    publisher's clock slightly ahead) still reads as fresh.
    """
    step = 5000 * MS
    images(builder, NOW + 3 * MS)
    joints(builder, NOW)
    assert builder.build(NOW, 'p').ages_ms[EXTERNAL] == 0.0
    back = NOW - step  # the clock after the step
    joints(builder, back - 5 * MS)
    with pytest.raises(StaleObservationError, match=f'^{EXTERNAL} stamped 5003 ms in the future .*limit 200 ms$'):
        builder.build(back, 'p')
    images(builder, back - 10 * MS)  # the camera publishes again, on the new clock
    assert builder.build(back, 'p').ages_ms[EXTERNAL] == pytest.approx(10)
    # a silent gripper keeps its pre-step stamp while the arm is stamped anew
    builder.on_joint_state(dict_to_joint_state({'drive_joint': 0.0}, NOW), NOW)
    builder.on_joint_state(dict_to_joint_state(HOME_JOINTS, back - 5 * MS), back)
    with pytest.raises(StaleObservationError, match='^gripper_state stamped 5000 ms in the future'):
        builder.build(back, 'p')


def test_arm_and_gripper_merge_by_name_each_with_its_own_age(builder):
    """xarm_ros2 publishes the arm at joint_states_rate but the gripper every 500 ms, separately: the
    gripper has its own limit (gripper_max_age_ms, 1000 ms), so a 300 ms old gripper is fresh while
    the arm's 200 ms limit still holds."""
    images(builder, NOW)
    builder.on_joint_state(dict_to_joint_state(HOME_JOINTS, NOW - 10 * MS), NOW)
    with pytest.raises(StaleObservationError, match='^gripper_state never received, limit 1000 ms$'):
        builder.build(NOW, 'p')  # no gripper yet
    builder.on_joint_state(dict_to_joint_state({'drive_joint': 0.85}, NOW - 300 * MS), NOW)
    state = builder.build(NOW, 'p').data['observation/state']
    assert state[6] == state[7] == pytest.approx(1.0)  # closed, pm1 encoding
    builder.on_joint_state(dict_to_joint_state({'drive_joint': 0.85}, NOW - 1200 * MS), NOW)
    with pytest.raises(StaleObservationError, match='^gripper_state 1200 ms old, limit 1000 ms$'):
        builder.build(NOW, 'p')
    builder.on_joint_state(dict_to_joint_state({'drive_joint': 0.85}, NOW - 20 * MS), NOW)
    builder.on_joint_state(dict_to_joint_state(HOME_JOINTS, NOW - 250 * MS), NOW)
    with pytest.raises(StaleObservationError, match='^joint_states 250 ms old, limit 200 ms$'):
        builder.build(NOW, 'p')


def test_commanded_gripper_is_the_grasp_state_when_the_driver_does_not_report_it(kinematics):
    """xarm_ros2: drive_joint repeats the start-up reading whatever set_gripper_position did."""
    builder = ObservationBuilder(load_schema('visible_touch_xarm'), kinematics, DEFAULT_ARM_JOINTS,
                                 commanded_gripper=True)
    images(builder, NOW)
    builder.on_joint_state(dict_to_joint_state(HOME_JOINTS, NOW - 10 * MS), NOW)
    assert builder.build(NOW, 'p').data['observation/state'][6] == -1.0  # no reading, no command: open
    builder.on_joint_state(dict_to_joint_state({'drive_joint': 0.0}, NOW - 3000 * MS), NOW)  # never stale
    builder.gripper_commanded(1.0, NOW)
    state = builder.build(NOW, 'p').data['observation/state']
    assert state[6] == state[7] == 1.0 and builder.robot(NOW).gripper_closure == 1.0


def test_the_arm_joint_period_is_measured(builder):
    for k in range(6):  # 5 Hz, the xarm_ros2 default, and a gripper message in between
        builder.on_joint_state(dict_to_joint_state(HOME_JOINTS, NOW + k * 200 * MS), NOW)
        builder.on_joint_state(dict_to_joint_state({'drive_joint': 0.0}, NOW + k * 200 * MS + 50 * MS), NOW)
    assert builder.joint_period_ms == pytest.approx(200.0)


def test_non_finite_joint_positions_are_dropped(builder):
    images(builder, NOW)
    joints(builder, NOW - 10 * MS)
    msg = dict_to_joint_state({'joint1': 0.0}, NOW)
    msg.position[0] = np.nan  # a driver glitch: the value never reaches the state
    builder.on_joint_state(msg, NOW)
    obs = builder.build(NOW, 'p')
    assert obs.ages_ms['joint_states'] == pytest.approx(10)
    assert np.all(np.isfinite(obs.data['observation/state']))


def test_zero_stamp_falls_back_to_receipt_time(builder):
    images(builder, 0)
    builder.on_image(EXTERNAL, numpy_to_image(np.zeros((4, 4, 3), np.uint8), 'rgb8', stamp_ns=0), NOW - 7 * MS)
    assert builder.ages_ms(NOW)[EXTERNAL] == pytest.approx(7)


def test_state_is_fk_of_the_joints(builder, kinematics):
    images(builder, NOW)
    q = dict(HOME_JOINTS, joint1=0.3)
    joints(builder, NOW, {**q, 'drive_joint': 0.0})
    state = builder.build(NOW, 'p').data['observation/state']
    xyz, rotvec = kinematics.pose_xyz_rotvec(q)
    np.testing.assert_allclose(state[:3], xyz)
    np.testing.assert_allclose(state[3:6], rotvec)
    assert np.hypot(*state[:2]) == pytest.approx(0.4, abs=1e-3) and state[1] > 0  # joint1 swings the TCP
    assert state[6] == -1.0  # open


def test_reset_forgets_inputs(builder):
    images(builder, NOW)
    joints(builder, NOW)
    builder.reset()
    assert all(age is None for age in builder.ages_ms(NOW).values())
