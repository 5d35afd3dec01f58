"""End-effector trajectories on the control-rate grid, and the per-step motion they imply.

Everything downstream (acceptance, actions, statistics) works on one representation: the pose
of the end-effector in the robot's base frame (the paper's "world frame") and the gripper's
closure, sampled at ``t_k = t_0 + k / fps``. Streams arrive at their own rates (joint states at
100 Hz, xarm_ros2's arm at 5 Hz), so positions are interpolated linearly and rotations along the
geodesic (slerp) between the two samples around each tick.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vt_dataset.errors import DatasetError
from vt_policy_bridge.rotations import matrix_to_rotvec, rotvec_to_matrix


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Poses and gripper closure at common times.

    :param stamps_ns: (N,) int64 sample times, nanoseconds, increasing.
    :param positions: (N, 3) end-effector positions, metres, base frame.
    :param rotations: (N, 3, 3) end-effector orientations (base_R_ee).
    :param gripper: (N,) closure fraction: 0 = fully open, 1 = fully closed.
    """

    stamps_ns: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    gripper: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps_ns.shape[0])

    def slice(self, start: int, stop: int | None = None) -> Trajectory:
        """The samples ``[start:stop]`` (a view, not a copy)."""
        s = slice(start, stop)
        return Trajectory(self.stamps_ns[s], self.positions[s], self.rotations[s], self.gripper[s])


def control_grid(start_ns: int, end_ns: int, fps: float) -> np.ndarray:
    """Ticks ``start + k / fps`` (int64 ns) for every k with the tick at or before ``end_ns``.

    :param fps: control rate, Hz (10 in the paper).
    """
    if fps <= 0:
        raise DatasetError(f'fps must be positive, got {fps}')
    if end_ns < start_ns:
        return np.zeros(0, dtype=np.int64)
    count = int(np.floor((end_ns - start_ns) * fps / 1e9 + 1e-9)) + 1
    return start_ns + np.round(np.arange(count) * (1e9 / fps)).astype(np.int64)


def _brackets(stamps_ns: np.ndarray, query_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each query: index of the sample at or before it, the one after, and the fraction between."""
    if stamps_ns.shape[0] == 0:
        raise DatasetError('cannot interpolate an empty stream')
    hi = np.searchsorted(stamps_ns, query_ns, side='right')
    hi = np.clip(hi, 1, max(stamps_ns.shape[0] - 1, 1))
    lo = hi - 1
    if stamps_ns.shape[0] == 1:
        return np.zeros_like(lo), np.zeros_like(lo), np.zeros(query_ns.shape)
    span = (stamps_ns[hi] - stamps_ns[lo]).astype(np.float64)
    frac = np.where(span > 0, (query_ns - stamps_ns[lo]) / np.where(span > 0, span, 1.0), 0.0)
    return lo, hi, np.clip(frac, 0.0, 1.0)


def interpolate_linear(stamps_ns: np.ndarray, values: np.ndarray, query_ns: np.ndarray) -> np.ndarray:
    """Values (N, ...) linearly interpolated at ``query_ns``; held constant beyond either end."""
    lo, hi, frac = _brackets(np.asarray(stamps_ns), np.asarray(query_ns))
    values = np.asarray(values, dtype=np.float64)
    shape = (-1,) + (1,) * (values.ndim - 1)
    return values[lo] + (values[hi] - values[lo]) * frac.reshape(shape)


def interpolate_rotations(stamps_ns: np.ndarray, rotations: np.ndarray, query_ns: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations at ``query_ns`` by slerp between the bracketing samples."""
    lo, hi, frac = _brackets(np.asarray(stamps_ns), np.asarray(query_ns))
    out = np.empty((len(lo), 3, 3))
    for k, (i, j, f) in enumerate(zip(lo, hi, frac, strict=True)):
        if f <= 0.0 or i == j:
            out[k] = rotations[i]
        elif f >= 1.0:
            out[k] = rotations[j]
        else:
            relative = matrix_to_rotvec(rotations[j] @ rotations[i].T)
            out[k] = rotvec_to_matrix(relative * f) @ rotations[i]
    return out


def resample(trajectory: Trajectory, query_ns: np.ndarray) -> Trajectory:
    """The trajectory at new times (positions and gripper linear, rotations slerp)."""
    query_ns = np.asarray(query_ns, dtype=np.int64)
    return Trajectory(
        stamps_ns=query_ns,
        positions=interpolate_linear(trajectory.stamps_ns, trajectory.positions, query_ns),
        rotations=interpolate_rotations(trajectory.stamps_ns, trajectory.rotations, query_ns),
        gripper=interpolate_linear(trajectory.stamps_ns, trajectory.gripper, query_ns),
    )


def step_deltas(positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame deltas between consecutive samples, as the policy's actions define them.

    ``xyz_{t+1} = xyz_t + dxyz`` and ``R_{t+1} = dR · R_t`` (left multiplication, Appendix E.3),
    so ``dR = R_{t+1} R_t^T`` expressed as a rotation vector.

    :return: ``(dxyz (N-1, 3) metres, drotvec (N-1, 3) radians)``.
    """
    positions = np.asarray(positions, dtype=np.float64)
    dxyz = np.diff(positions, axis=0)
    drot = np.empty((max(positions.shape[0] - 1, 0), 3))
    for k in range(drot.shape[0]):
        drot[k] = matrix_to_rotvec(rotations[k + 1] @ rotations[k].T)
    return dxyz, drot


def step_motion(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Per-step translation (metres) and rotation angle (radians), each (N-1,)."""
    dxyz, drot = step_deltas(trajectory.positions, trajectory.rotations)
    return np.linalg.norm(dxyz, axis=1), np.linalg.norm(drot, axis=1)


def rotvecs(rotations: np.ndarray) -> np.ndarray:
    """(N, 3) axis-angle vectors (radians) of (N, 3, 3) rotations."""
    return np.array([matrix_to_rotvec(r) for r in rotations]).reshape(-1, 3)
