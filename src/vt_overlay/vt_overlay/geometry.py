"""Rigid transforms as 4x4 numpy arrays, URDF's roll-pitch-yaw convention, nothing else.

Kept apart from Pinocchio so that the rig file, the camera model and the tests share one
definition of ``rpy`` (URDF fixed axes: R = Rz(yaw) @ Ry(pitch) @ Rx(roll)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """3x3 rotation of URDF ``rpy`` (radians): Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    roll, pitch, yaw = (float(v) for v in rpy)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """URDF ``rpy`` (radians) of a 3x3 rotation; inverse of :func:`rpy_matrix` away from gimbal lock."""
    r = np.asarray(rotation, dtype=float)
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if math.cos(pitch) < 1e-9:
        # Gimbal lock: only roll - yaw (or roll + yaw) is defined; put it all in roll.
        return (math.atan2(-r[1, 2], r[1, 1]), pitch, 0.0)
    return (math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0]))


def pose_matrix(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    """4x4 homogeneous transform from a translation (metres) and URDF ``rpy`` (radians)."""
    m = np.eye(4)
    m[:3, :3] = rpy_matrix(rpy)
    m[:3, 3] = np.asarray(xyz, dtype=float)
    return m


def inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform (transpose of the rotation, no general inversion)."""
    out = _EYE4.copy()
    rt = m[:3, :3].T
    out[:3, :3] = rt
    out[:3, 3] = -rt @ m[:3, 3]
    return out


_EYE4 = np.eye(4)


def look_at(eye: Sequence[float], target: Sequence[float], down: Sequence[float]) -> np.ndarray:
    """4x4 pose of an optical frame (z forward, x right, y down) at ``eye`` looking at ``target``.

    :param down: a direction (parent frame) that should appear downwards in the image.
    """
    eye_v, target_v = np.asarray(eye, dtype=float), np.asarray(target, dtype=float)
    z = target_v - eye_v
    z /= np.linalg.norm(z)
    y = np.asarray(down, dtype=float) - np.dot(down, z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, eye_v
    return m


def transform_points(m: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to (N, 3) points."""
    return points @ m[:3, :3].T + m[:3, 3]
