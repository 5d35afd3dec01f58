"""Joint positions merged by name across messages, per-joint ages, interpolation at image stamps."""

from __future__ import annotations

import math

import pytest

from vt_msgs_py.convert import dict_to_joint_state
from vt_overlay.joint_tracker import JointTracker
from vt_overlay.kinematics import JointStateError

MS = 1_000_000


def test_arm_and_gripper_messages_merge_each_with_its_own_age() -> None:
    tracker = JointTracker()
    tracker.update_msg(dict_to_joint_state({'joint1': 0.1, 'joint2': 0.2}, 100 * MS))  # arm at 5 Hz
    tracker.update_msg(dict_to_joint_state({'drive_joint': 0.5}, 290 * MS))  # gripper, separately
    got = tracker.positions_at(300 * MS, ['joint1', 'joint2', 'drive_joint'], max_age_ns=250 * MS)
    assert got == {'joint1': 0.1, 'joint2': 0.2, 'drive_joint': 0.5}
    # the arm is 200 ms old, the gripper 10 ms: a 100 ms limit names the arm joint
    with pytest.raises(JointStateError, match=r"'joint1'.*200 ms old.*limit 100 ms"):
        tracker.positions_at(300 * MS, ['drive_joint', 'joint1'], max_age_ns=100 * MS)
    assert tracker.positions_at(300 * MS, ['drive_joint'], max_age_ns=100 * MS) == {'drive_joint': 0.5}


def test_interpolation_at_the_image_stamp() -> None:
    tracker = JointTracker()
    tracker.update(['a'], [0.0], 0)
    tracker.update(['a'], [1.0], 100 * MS)
    tracker.update(['a'], [3.0], 200 * MS)
    assert tracker.position_at('a', 25 * MS, 50 * MS) == pytest.approx(0.25)
    assert tracker.position_at('a', 150 * MS, 50 * MS) == pytest.approx(2.0)
    assert tracker.position_at('a', 200 * MS, 0) == 3.0  # exact sample
    assert tracker.position_at('a', 230 * MS, 50 * MS) == 3.0  # held after the newest
    assert tracker.position_at('a', -20 * MS, 50 * MS) == 0.0  # held before the oldest, within the limit


def test_errors_name_the_joint_and_why() -> None:
    tracker = JointTracker(topic='/xarm/joint_states')
    with pytest.raises(JointStateError, match=r"'joint7': never received on /xarm/joint_states"):
        tracker.position_at('joint7', 0, MS)
    tracker.update(['joint7'], [0.0], 500 * MS)
    with pytest.raises(JointStateError, match=r"'joint7': first sample 400 ms after the image stamp"):
        tracker.position_at('joint7', 100 * MS, 50 * MS)
    tracker.update(['joint7'], [1.0], 2500 * MS)
    with pytest.raises(JointStateError, match=r"no sample within 50 ms.*gap of 2000 ms"):
        tracker.position_at('joint7', 1500 * MS, 50 * MS)


def test_renames_out_of_order_and_bad_values() -> None:
    tracker = JointTracker(renames={'xarm_joint1': 'joint1'})
    tracker.update(['xarm_joint1'], [1.0], 200 * MS)
    tracker.update(['xarm_joint1'], [0.0], 100 * MS)  # late message: inserted in order
    tracker.update(['xarm_joint1'], [math.nan], 300 * MS)  # rejected, counted
    tracker.update(['xarm_joint1', 'joint2'], [2.0], 400 * MS)  # a name without a position
    assert tracker.known() == ['joint1']
    assert tracker.position_at('joint1', 150 * MS, 100 * MS) == pytest.approx(0.5)
    assert tracker.rejected == 2
    assert tracker.latest_ns('joint1') == 400 * MS


def test_history_is_bounded() -> None:
    tracker = JointTracker(history=4)
    for k in range(10):
        tracker.update(['a'], [float(k)], k * MS)
    with pytest.raises(JointStateError, match='first sample'):
        tracker.position_at('a', 0, 0)
    assert tracker.position_at('a', 9 * MS, 0) == 9.0
