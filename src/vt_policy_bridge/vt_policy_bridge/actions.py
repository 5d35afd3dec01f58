"""One action step -> one robot command, per the schema's action definition.

``ee_delta`` (the paper's): ``xyz_next = xyz + s * dxyz`` and ``R_next = dR(s * drotvec) @ R``
(world-frame left multiplication), ``s`` the task's action scale, from a reference pose that
the episode keeps (the last commanded target, re-anchored to the measured pose after a hold).
``joint_velocity`` (DROID's): ``q_next = q + s * clip(v, -1, 1) * max_joint_delta``, each joint
clipped on its own as openpi's ``examples/droid/main.py`` does (``np.clip(action, -1, 1)``) before
DROID's ``RobotIKSolver.joint_velocity_to_delta``, whose rescaling by ``max|v|`` then never
fires. Rescaling all joints by the largest ``|v|`` instead would shrink the joints within range
and so turn the move, unlike the robots the checkpoint was evaluated on. ``q`` is the measured
joints by default (DROID adds the delta to ``get_joint_positions()``), see ``delta_reference``.

The gripper channel is thresholded with hysteresis: it closes above ``close_above``, opens
below ``open_below`` and otherwise keeps its state, so a value dithering around zero does not
chatter the gripper.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from vt_policy_bridge.rotations import matrix_to_rotvec, rotvec_to_matrix
from vt_policy_bridge.schemas import ActionSpec


@dataclasses.dataclass(frozen=True)
class Pose:
    """A pose in the robot base frame: position in metres, rotation matrix."""

    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_matrix(cls, matrix: np.ndarray) -> Pose:
        m = np.asarray(matrix, dtype=np.float64)
        return cls(m[:3, 3].copy(), m[:3, :3].copy())

    @classmethod
    def from_xyz_rotvec(cls, xyz: Sequence[float], rotvec: Sequence[float]) -> Pose:
        return cls(np.asarray(xyz, dtype=np.float64).copy(), rotvec_to_matrix(np.asarray(rotvec, dtype=np.float64)))

    @property
    def rotvec(self) -> np.ndarray:
        return matrix_to_rotvec(self.rotation)

    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.rotation, self.position
        return m

    def is_finite(self) -> bool:
        return bool(np.all(np.isfinite(self.position)) and np.all(np.isfinite(self.rotation)))


@dataclasses.dataclass(frozen=True)
class Command:
    """What one step asks of the robot (before the safety layer).

    :param pose: end-effector target (``ee_delta`` actions), base frame.
    :param joints: arm joint targets by name, radians (``joint_velocity`` actions).
    :param gripper_closed: the gripper state after hysteresis.
    :param raw: the action step as received (for recording), scaled values not applied.
    """

    pose: Pose | None
    joints: dict[str, float] | None
    gripper_closed: bool
    raw: np.ndarray


class GripperHysteresis:
    """Binary gripper state from a continuous channel; non-finite values keep the state."""

    def __init__(self, close_above: float, open_below: float, closed: bool = False) -> None:
        if open_below > close_above:
            raise ValueError(f'open_below {open_below} > close_above {close_above}')
        self.close_above, self.open_below, self.closed = close_above, open_below, closed

    def update(self, value: float) -> bool:
        if value > self.close_above:
            self.closed = True
        elif value < self.open_below:
            self.closed = False
        return self.closed


class ActionDecoder:
    """Decodes steps of one schema's actions with one task's action scale.

    :param spec: the schema's action definition.
    :param action_scale: multiplies the motion part (not the gripper), e.g. 0.8 for Lift.
    :param arm_joints: joint order of ``joint_velocity`` actions.
    """

    def __init__(self, spec: ActionSpec, action_scale: float, arm_joints: Sequence[str]) -> None:
        self.spec = spec
        self.action_scale = float(action_scale)
        self.arm_joints = tuple(arm_joints)
        self.gripper = GripperHysteresis(spec.gripper.close_above, spec.gripper.open_below)

    def reset(self, gripper_closed: bool) -> None:
        """Start an episode from the measured gripper state."""
        self.gripper.closed = bool(gripper_closed)

    def decode(self, step: np.ndarray, reference_pose: Pose | None,
               reference_joints: Mapping[str, float] | None) -> Command:
        """Turn one (dim,) step into a :class:`Command` relative to the references."""
        step = np.asarray(step, dtype=np.float64).reshape(self.spec.dim)
        closed = self.gripper.update(float(step[self.spec.gripper.index]))
        s = self.action_scale
        if self.spec.kind == 'ee_delta':
            if reference_pose is None:
                raise ValueError('ee_delta actions need a reference pose')
            position = reference_pose.position + s * step[:3]
            rotation = rotvec_to_matrix(s * step[3:6]) @ reference_pose.rotation
            return Command(Pose(position, rotation), None, closed, step)
        if reference_joints is None:
            raise ValueError('joint_velocity actions need reference joints')
        # per joint, as openpi's DROID example; NaN stays NaN, and a NaN/Inf in ``raw`` is refused downstream
        motion = np.clip(np.delete(step, self.spec.gripper.index)[:len(self.arm_joints)], -1.0, 1.0)
        delta = s * motion * self.spec.max_joint_delta_rad
        joints = {n: float(reference_joints[n]) + float(d) for n, d in zip(self.arm_joints, delta, strict=True)}
        return Command(None, joints, closed, step)
