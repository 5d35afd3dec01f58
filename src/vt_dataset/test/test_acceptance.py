import math

import numpy as np
import pytest

from vt_dataset.acceptance import AcceptanceCriteria, evaluate, leading_idle_count
from vt_dataset.gripper import GripperConfig, close_events, closed_states, grasp_command
from vt_dataset.trajectory import Trajectory
from vt_policy_bridge.rotations import rotvec_to_matrix


def trajectory(steps_m: list[float], yaw_deg: list[float], gripper: list[float]) -> Trajectory:
    """Ticks whose per-step translation (x) and yaw are the given lists."""
    x = np.concatenate([[0.0], np.cumsum(steps_m)])
    yaw = np.radians(np.concatenate([[0.0], np.cumsum(yaw_deg)]))
    positions = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    rotations = np.stack([rotvec_to_matrix(np.array([0.0, 0.0, a])) for a in yaw])
    return Trajectory(np.arange(len(x)) * 100_000_000, positions, rotations, np.asarray(gripper, dtype=float))


def test_paper_criterion_on_hand_counted_steps():
    # 3 idle steps (0.4 mm, 0.4 deg: both under the thresholds), then 6 moving steps, one of them a pause.
    steps = [0.0004, 0.0004, 0.0, 0.002, 0.002, 0.0001, 0.002, 0.002, 0.002]
    yaw = [0.4, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    grip = [0, 0, 0, 0, 0, 1, 1, 1, 0, 0]
    verdict = evaluate(trajectory(steps, yaw, grip))
    assert verdict.accepted and verdict.reasons == ()
    assert verdict.leading_idle == 3
    assert verdict.steps == 6          # steps kept after the trim
    assert verdict.active_steps == 5   # the 0.1 mm pause inside does not count
    assert verdict.close_events == 1


def test_rotation_alone_is_motion():
    # 0.1 mm but 0.6 deg: not idle (idle needs translation AND rotation below threshold).
    verdict = evaluate(trajectory([0.0001] * 6, [0.6] * 6, [0, 0, 1, 1, 1, 1, 1]))
    assert verdict.leading_idle == 0 and verdict.active_steps == 6 and verdict.accepted


def test_never_moving_and_never_grasping_are_rejected_with_reasons():
    still = evaluate(trajectory([0.0] * 8, [0.0] * 8, [0, 0, 1, 1, 0, 0, 0, 0, 0]))
    assert not still.accepted
    assert still.leading_idle == 8 and still.steps == 0 and still.active_steps == 0
    assert still.reasons == ('0 non-paused step(s) after trimming 8 leading idle step(s), need 5',)
    open_only = evaluate(trajectory([0.002] * 8, [0.0] * 8, [0.2] * 9))
    assert open_only.reasons == ('0 gripper open->close transition(s), need 1',)
    four = evaluate(trajectory([0.0] * 3 + [0.002] * 4, [0.0] * 7, [0, 1, 1, 1, 1, 1, 1, 1]))
    assert not four.accepted and four.active_steps == 4


def test_thresholds_are_configurable():
    strict = AcceptanceCriteria(min_close_events=2, min_active_steps=1, idle_translation_m=0.003,
                                idle_rotation_rad=math.radians(1.0))
    verdict = evaluate(trajectory([0.002] * 5 + [0.004], [0.0] * 6, [0, 1, 0, 1, 1, 1, 1]), criteria=strict)
    assert verdict.leading_idle == 5 and verdict.active_steps == 1
    assert verdict.close_events == 2 and verdict.accepted


def test_gripper_hysteresis_counts_one_grasp_through_noise():
    config = GripperConfig()                    # closed above 0.3 of the stroke, open again below 0.15
    closure = config.closure(0.85 * np.array([0.0, 0.2, 0.35, 0.25, 0.6, 0.2, 0.1, 0.5, 0.05]))
    closed = closed_states(closure, config)
    assert closed.tolist() == [False, False, True, True, True, True, False, True, False]
    assert close_events(closed) == 2
    assert grasp_command(closed).tolist() == [-1, -1, 1, 1, 1, 1, -1, 1, -1]
    # closing on a 5 cm cube stalls the xArm gripper at ~0.41 of its stroke: still a grasp, held
    stalled = closed_states(config.closure(np.array([0.0, 0.1, 0.3, 0.35, 0.35, 0.35, 0.05])), config)
    assert stalled.tolist() == [False, False, True, True, True, True, False] and close_events(stalled) == 1
    reversed_gripper = GripperConfig('finger', open_position=850.0, closed_position=0.0)
    assert reversed_gripper.closure(np.array([850.0, 425.0, 0.0])).tolist() == [0.0, 0.5, 1.0]
    assert leading_idle_count(np.array([True, True, False, True])) == 2


def test_bad_gripper_config_is_refused():
    from vt_dataset.errors import DatasetError

    with pytest.raises(DatasetError, match='open and closed'):
        GripperConfig(open_position=1.0, closed_position=1.0)
    with pytest.raises(DatasetError, match='open_below'):
        GripperConfig(close_above=0.3, open_below=0.4)
