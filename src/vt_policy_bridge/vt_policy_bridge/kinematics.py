"""End-effector kinematics for the bridge: FK from vt_overlay's Pinocchio model, plus a small IK.

The state's ``ee_position``/``ee_axis_angle`` are the FK of ``ee_frame`` in ``base_frame`` from
the joint positions, computed with the overlay's :class:`vt_overlay.kinematics.RobotModel` so the
policy and the overlay agree on every pose. All FK goes through :meth:`EeKinematics.pose`, the
one seam to swap if the kinematics move.

The inverse (damped least squares on a finite-difference Jacobian, arm joints only, clamped to
the URDF limits) exists for the dry-run backend, whose simulated arm receives pose targets and
must report joint states consistent with them; it is not used on the robot, whose controller
does its own IK.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.rotations import matrix_to_rotvec

DEFAULT_ARM_JOINTS = ('joint1', 'joint2', 'joint3', 'joint4', 'joint5', 'joint6', 'joint7')


class JointLimit(NamedTuple):
    lower: float
    upper: float


class IkResult(NamedTuple):
    positions: dict[str, float]
    converged: bool
    position_error_m: float
    rotation_error_rad: float


def _urdf_joints(urdf_text: str, source: str) -> dict[str, ET.Element]:
    """The URDF's ``<joint>`` elements by name."""
    try:
        root = ET.fromstring(urdf_text)
    except ET.ParseError as exc:
        raise ConfigError(source, '', f'not valid URDF XML: {exc}') from None
    return {j.get('name', ''): j for j in root.findall('joint')}


def urdf_joint_limits(urdf_text: str, joints: Sequence[str], source: str) -> dict[str, JointLimit]:
    """``<limit lower upper>`` of each joint (continuous joints: unbounded)."""
    found = _urdf_joints(urdf_text, source)
    limits: dict[str, JointLimit] = {}
    for name in joints:
        joint = found.get(name)
        if joint is None:
            raise ConfigError(source, 'arm_joints', f'{name!r} is not a URDF joint')
        tag = joint.find('limit')
        if joint.get('type') == 'continuous' or tag is None:
            limits[name] = JointLimit(-math.inf, math.inf)
        else:
            limits[name] = JointLimit(float(tag.get('lower', '-inf')), float(tag.get('upper', 'inf')))
    return limits


def urdf_velocity_limits(urdf_text: str, joints: Sequence[str], source: str) -> dict[str, float]:
    """``<limit velocity>`` of each joint, rad/s (absent, zero or unparsable: unbounded).

    The safety layer bounds the joint move a pose step needs by ``velocity x control period``.
    """
    found = _urdf_joints(urdf_text, source)
    velocities: dict[str, float] = {}
    for name in joints:
        tag = found[name].find('limit') if name in found else None
        try:
            value = float(tag.get('velocity', 'inf')) if tag is not None else math.inf
        except ValueError:
            raise ConfigError(source, f'joint {name} limit velocity',
                              f'{tag.get("velocity")!r} is not a number') from None
        velocities[name] = value if value > 0 else math.inf
    return velocities


class EeKinematics:
    """FK (and dry-run IK) of one end-effector frame.

    :param urdf_text: the URDF XML (a file's text or ``/robot_description``).
    :param source: file name or topic, for messages.
    :param base_frame: frame of every pose (the policy's world frame), e.g. ``link_base``.
    :param ee_frame: the controlled frame, e.g. ``link_tcp`` (must match the arm's TCP offset).
    :param arm_joints: the arm's joints in state order (the gripper is not part of it).
    """

    def __init__(self, urdf_text: str, source: str, base_frame: str = 'link_base', ee_frame: str = 'link_tcp',
                 arm_joints: Sequence[str] = DEFAULT_ARM_JOINTS) -> None:
        from vt_overlay.kinematics import FrameSet, RobotModel  # Pinocchio: imported when needed

        self.source = source
        self.robot = RobotModel(urdf_text, source)
        self._frames = FrameSet(self.robot, [('ee_frame', ee_frame)], base_frame, source, 'base_frame')
        self.base_frame, self.ee_frame = base_frame, ee_frame
        self.arm_joints = tuple(arm_joints)
        self.limits = urdf_joint_limits(urdf_text, self.arm_joints, source)
        #: URDF velocity limits of the arm joints, rad/s (inf where the URDF gives none)
        self.velocity_limits = urdf_velocity_limits(urdf_text, self.arm_joints, source)
        #: actuated joints besides the arm (the gripper's drive joint), defaulted to 0 for FK
        self.other_joints = tuple(n for n in self.robot.actuated if n not in self.arm_joints)

    @classmethod
    def from_file(cls, path: str | Path, **kwargs: object) -> EeKinematics:
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ConfigError(str(path), '', f'cannot read the URDF: {exc.strerror}') from None
        return cls(text, path.name, **kwargs)  # type: ignore[arg-type]

    def pose(self, positions: Mapping[str, float]) -> np.ndarray:
        """``base_M_ee``, a 4x4 pose in metres, from joint positions by name (radians).

        Joints besides the arm's (the gripper) default to 0 when absent: they do not move ``ee_frame``
        for the xArm, and a missing gripper reading must not block the arm's state.
        """
        full = dict.fromkeys(self.other_joints, 0.0)
        full.update(positions)
        return self._frames.compute(full)[0]

    def pose_xyz_rotvec(self, positions: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """FK as (xyz metres, rotation vector radians), base frame."""
        m = self.pose(positions)
        return m[:3, 3].copy(), matrix_to_rotvec(m[:3, :3])

    def clamp(self, positions: Mapping[str, float], margin_rad: float = 0.0) -> dict[str, float]:
        """Arm joints clamped into [lower + margin, upper - margin]."""
        out = dict(positions)
        for name, (low, high) in self.limits.items():
            if name in out:
                out[name] = float(min(max(out[name], low + margin_rad), high - margin_rad))
        return out

    def jacobian(self, positions: Mapping[str, float], step: float = 1e-6) -> np.ndarray:
        """(6, n_arm) finite-difference Jacobian of [position, rotation vector] w.r.t. the arm joints.

        Rotation columns are the world-frame angular displacement per radian.
        """
        base = self.pose(positions)
        jac = np.empty((6, len(self.arm_joints)))
        for i, name in enumerate(self.arm_joints):
            moved = dict(positions)
            moved[name] = float(moved[name]) + step
            m = self.pose(moved)
            jac[:3, i] = (m[:3, 3] - base[:3, 3]) / step
            jac[3:, i] = matrix_to_rotvec(m[:3, :3] @ base[:3, :3].T) / step
        return jac

    def joint_step(self, positions: Mapping[str, float], target: np.ndarray, damping: float = 1e-4) -> np.ndarray:
        """The arm-joint step (radians) that one damped least-squares update towards ``target`` takes."""
        current = self.pose(positions)
        error = np.concatenate([target[:3, 3] - current[:3, 3], matrix_to_rotvec(target[:3, :3] @ current[:3, :3].T)])
        jac = self.jacobian(positions)
        return jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), error)

    def predict_joint_step(self, positions: Mapping[str, float], target: np.ndarray, iterations: int = 6,
                           tolerance_m: float = 1e-5, tolerance_rad: float = 1e-4) -> np.ndarray:
        """The arm-joint move (radians) that reaches ``target`` from ``positions``, not clamped to limits.

        Damped least squares iterated from the measured joints until the pose error is below the
        tolerances (two or three iterations for a 30 mm / 0.15 rad step): the local IK solution a
        controller moving continuously from here ends up at, which is what the joint-limit rule
        must judge. A single linearized step misjudges it by up to ~0.05 rad, the size of the
        margin. Joints beyond the limits are kept as predicted, so the rule sees the violation.
        """
        start = np.array([float(positions[n]) for n in self.arm_joints])
        q = start.copy()
        fixed = {n: float(v) for n, v in positions.items() if n not in self.arm_joints}
        for _ in range(iterations):
            current = {**fixed, **dict(zip(self.arm_joints, q, strict=True))}
            pose = self.pose(current)
            error_m = float(np.linalg.norm(target[:3, 3] - pose[:3, 3]))
            error_rad = float(np.linalg.norm(matrix_to_rotvec(target[:3, :3] @ pose[:3, :3].T)))
            if error_m < tolerance_m and error_rad < tolerance_rad:
                break
            q = q + self.joint_step(current, target)
        return q - start

    def solve_ik(self, target: np.ndarray, seed: Mapping[str, float], iterations: int = 30,
                 damping: float = 1e-3, tolerance_m: float = 1e-5, tolerance_rad: float = 1e-4) -> IkResult:
        """Damped least squares towards ``target`` (4x4, base frame) from ``seed`` (radians).

        :return: the arm joint positions reached (within limits) and the residual errors.
        """
        q = np.array([float(seed[n]) for n in self.arm_joints])
        fixed = {n: float(seed[n]) for n in seed if n not in self.arm_joints}
        step = 1e-6

        def error(qv: np.ndarray) -> np.ndarray:
            m = self.pose({**fixed, **dict(zip(self.arm_joints, qv, strict=True))})
            rot = matrix_to_rotvec(target[:3, :3] @ m[:3, :3].T)
            return np.concatenate([target[:3, 3] - m[:3, 3], rot])

        low = np.array([self.limits[n].lower for n in self.arm_joints])
        high = np.array([self.limits[n].upper for n in self.arm_joints])
        e = error(q)
        for _ in range(iterations):
            if np.linalg.norm(e[:3]) < tolerance_m and np.linalg.norm(e[3:]) < tolerance_rad:
                break
            jac = np.empty((6, len(q)))
            for i in range(len(q)):
                dq = q.copy()
                dq[i] += step
                jac[:, i] = (e - error(dq)) / step
            dq = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), e)
            q = np.clip(q + dq, low, high)
            e = error(q)
        converged = bool(np.linalg.norm(e[:3]) < tolerance_m * 10 and np.linalg.norm(e[3:]) < tolerance_rad * 10)
        return IkResult(dict(zip(self.arm_joints, (float(v) for v in q), strict=True)), converged,
                        float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:])))
