import numpy as np
import pytest

from vt_dataset.errors import DatasetError
from vt_dataset.trajectory import (
    Trajectory,
    control_grid,
    interpolate_linear,
    interpolate_rotations,
    resample,
    rotvecs,
    step_deltas,
    step_motion,
)
from vt_policy_bridge.rotations import rotvec_to_matrix


def test_control_grid_is_start_plus_k_over_fps():
    grid = control_grid(1_000, 1_000 + 1_000_000_000, 10.0)
    assert grid.dtype == np.int64
    assert np.array_equal(grid, 1_000 + np.arange(11) * 100_000_000)
    assert control_grid(0, 99_999_999, 10.0).tolist() == [0]
    assert control_grid(5, 4, 10.0).size == 0
    with pytest.raises(DatasetError):
        control_grid(0, 1, 0.0)


def test_linear_interpolation_holds_at_the_ends():
    stamps = np.array([0, 10, 20])
    values = np.array([[0.0], [1.0], [3.0]])
    out = interpolate_linear(stamps, values, np.array([-5, 0, 5, 15, 20, 25]))
    assert out[:, 0].tolist() == [0.0, 0.0, 0.5, 2.0, 3.0, 3.0]


def test_rotation_interpolation_is_the_geodesic():
    r0 = rotvec_to_matrix(np.array([0.0, 0.0, 0.0]))
    r1 = rotvec_to_matrix(np.array([0.0, 0.0, 1.0]))
    mid = interpolate_rotations(np.array([0, 100]), np.stack([r0, r1]), np.array([25]))[0]
    assert np.allclose(rotvecs(mid[None])[0], [0.0, 0.0, 0.25])


def test_step_deltas_are_world_frame_left_multiplied():
    # R_t = Rz(a_t) Rx(0.5): the world-frame delta between steps is Rz(da), the body-frame one is not.
    tilt = rotvec_to_matrix(np.array([0.5, 0.0, 0.0]))
    rotations = np.stack([rotvec_to_matrix(np.array([0.0, 0.0, 0.1 * k])) @ tilt for k in range(4)])
    positions = np.array([[0.0, 0.0, 0.0], [0.001, 0.0, 0.0], [0.001, 0.002, 0.0], [0.001, 0.002, -0.003]])
    dxyz, drot = step_deltas(positions, rotations)
    assert np.allclose(dxyz, [[0.001, 0, 0], [0, 0.002, 0], [0, 0, -0.003]])
    assert np.allclose(drot, [[0, 0, 0.1]] * 3)
    for k in range(3):  # integrating the actions reproduces the trajectory
        assert np.allclose(rotvec_to_matrix(drot[k]) @ rotations[k], rotations[k + 1])
    body = [rotvecs((rotations[k].T @ rotations[k + 1])[None])[0] for k in range(3)]
    assert not np.allclose(body, drot)


def test_step_motion_and_resample():
    traj = Trajectory(np.array([0, 100]), np.array([[0.0, 0, 0], [0.003, 0.004, 0]]),
                      np.stack([np.eye(3), rotvec_to_matrix(np.array([0.0, 0.2, 0.0]))]), np.array([0.0, 1.0]))
    translation, rotation = step_motion(traj)
    assert translation == pytest.approx([0.005])
    assert rotation == pytest.approx([0.2])
    half = resample(traj, np.array([50]))
    assert half.positions[0] == pytest.approx([0.0015, 0.002, 0.0])
    assert half.gripper[0] == pytest.approx(0.5)
    assert rotvecs(half.rotations)[0] == pytest.approx([0.0, 0.1, 0.0])
