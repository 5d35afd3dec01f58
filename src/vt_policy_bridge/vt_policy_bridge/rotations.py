"""Axis-angle, rotation-matrix and roll-pitch-yaw conversions in plain numpy.

The policy speaks axis-angle (rotation vectors, radians); the xArm SDK takes axis-angle or
fixed-axis roll-pitch-yaw; interpolation needs geodesic steps. Kept here, with no SciPy, so
the robot PC needs nothing beyond numpy (1.26 or 2.x).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[v]x`` of a 3-vector."""
    x, y, z = (float(c) for c in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotvec_to_matrix(rotvec: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation vector (axis * angle, radians) -> 3x3 rotation matrix."""
    r = np.asarray(rotvec, dtype=np.float64).reshape(3)
    angle = float(np.linalg.norm(r))
    if angle < 1e-9:
        return np.eye(3) + skew(r)
    k = skew(r / angle)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def matrix_to_rotvec(matrix: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix -> rotation vector with angle in [0, pi] (radians).

    Through the quaternion (Shepperd's method) and ``2 atan2(|v|, w)``, which stays accurate
    near pi, where the trace/antisymmetric-part formula loses most of its digits.
    """
    q = matrix_to_quaternion(matrix)
    vector, w = q[:3], float(q[3])
    norm = float(np.linalg.norm(vector))
    if norm < 1e-15:
        return np.zeros(3)
    return vector / norm * (2.0 * np.arctan2(norm, w))


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw (radians) -> R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def matrix_to_rpy(matrix: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix -> fixed-axis roll, pitch, yaw (radians), the inverse of :func:`rpy_to_matrix`."""
    m = np.asarray(matrix, dtype=np.float64)
    pitch = float(np.arcsin(np.clip(-m[2, 0], -1.0, 1.0)))
    if abs(np.cos(pitch)) > 1e-9:
        roll = float(np.arctan2(m[2, 1], m[2, 2]))
        yaw = float(np.arctan2(m[1, 0], m[0, 0]))
    else:  # gimbal lock: put everything into yaw
        roll = 0.0
        yaw = float(np.arctan2(-m[0, 1], m[1, 1]))
    return np.array([roll, pitch, yaw])


def rotation_angle(matrix: np.ndarray) -> float:
    """The angle (radians, [0, pi]) of a rotation matrix."""
    return float(np.arccos(np.clip((np.trace(np.asarray(matrix)) - 1.0) / 2.0, -1.0, 1.0)))


def interpolate_rotation(start: np.ndarray, end: np.ndarray, fraction: float) -> np.ndarray:
    """Geodesic interpolation (slerp) between two rotation matrices; ``fraction`` in [0, 1]."""
    relative = matrix_to_rotvec(np.asarray(end) @ np.asarray(start).T)
    return rotvec_to_matrix(relative * float(fraction)) @ np.asarray(start)


def matrix_to_quaternion(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrix -> unit quaternion (x, y, z, w), w >= 0 (geometry_msgs order)."""
    m = np.asarray(matrix, dtype=np.float64)
    trace = float(np.trace(m))
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = np.array([(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4.0])
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + m[i, i] - m[j, j] - m[k, k], _EPS))
        q = np.empty(4)
        q[i] = s / 4.0
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        q[3] = (m[k, j] - m[j, k]) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) -> rotation matrix."""
    x, y, z, w = (float(v) for v in np.asarray(q, dtype=np.float64) / np.linalg.norm(q))
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
