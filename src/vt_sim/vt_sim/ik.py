"""Inverse kinematics for the sim's Cartesian commands: damped least squares on the URDF (Pinocchio).

The sim robot backend receives Cartesian targets (a pose of the tool frame in the base frame, as
the xArm SDK's ``set_position`` does) and turns them into joint position targets here, on the
same URDF the overlay's forward kinematics uses (:class:`vt_overlay.kinematics.RobotModel`). Only
the arm joints move; gripper joints are held at the configuration passed in.

Damped least squares (``dq = J^T (J J^T + lambda^2 I)^-1 e``, with the 6-D error in the tool frame)
stays well-behaved near singularities and at unreachable targets: it returns the closest pose it
found and the remaining error, and the caller decides whether that is good enough.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from vt_overlay.kinematics import RobotModel
from vt_sim.config import ARM_JOINTS
from vt_sim.errors import SimModelError


@dataclasses.dataclass(frozen=True)
class IkResult:
    """:param q: arm joint positions (radians), joint1..joint7.
    :param position_error: metres between the reached and the target tool position.
    :param rotation_error: radians between the reached and the target orientation.
    :param iterations: solver iterations used.
    """

    q: np.ndarray
    position_error: float
    rotation_error: float
    iterations: int

    def converged(self, position_tol: float = 1e-3, rotation_tol: float = 1e-2) -> bool:
        return self.position_error <= position_tol and self.rotation_error <= rotation_tol


class IkSolver:
    """DLS IK for one tool frame of ``robot``.

    :param robot: the shared Pinocchio model (read-only); this solver owns its ``data``.
    :param tool_link: the URDF link whose pose is commanded (``link_tcp`` or ``link_eef``).
    :param damping: lambda of damped least squares (metres / radians).
    """

    def __init__(self, robot: RobotModel, tool_link: str = 'link_tcp', base_link: str = 'link_base',
                 damping: float = 1e-2) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.create_data()
        self.tool_id = robot.frame_id(tool_link, 'tool_link')
        self.base_id = robot.frame_id(base_link, 'base_link')
        self.damping = float(damping)
        self._v_idx = []
        self._q_idx = []
        for name in ARM_JOINTS:
            if not self.model.existJointName(name):
                raise SimModelError(f'{robot.source}: no joint {name!r} for IK')
            joint = self.model.joints[self.model.getJointId(name)]
            self._v_idx.append(int(joint.idx_v))
            self._q_idx.append(int(joint.idx_q))
        self._lower = self.model.lowerPositionLimit[self._q_idx]
        self._upper = self.model.upperPositionLimit[self._q_idx]

    def tool_pose(self, q_full: np.ndarray) -> np.ndarray:
        """4x4 pose of the tool frame in the base frame at configuration ``q_full`` (Pinocchio order)."""
        pin.forwardKinematics(self.model, self.data, q_full)
        base = pin.updateFramePlacement(self.model, self.data, self.base_id)
        tool = pin.updateFramePlacement(self.model, self.data, self.tool_id)
        return (base.actInv(tool)).homogeneous

    def full_q(self, positions: dict[str, float]) -> np.ndarray:
        """Pinocchio configuration from joint positions by name (arm + drive_joint; mimics filled)."""
        return self.robot.q_from_positions(positions)

    def solve(self, base_M_target: np.ndarray, seed: dict[str, float], max_iterations: int = 100,  # noqa: N803
              position_tol: float = 1e-4, rotation_tol: float = 1e-3, max_step: float = 0.2) -> IkResult:
        """Arm joint positions that put the tool frame at ``base_M_target``.

        :param base_M_target: 4x4 target pose of the tool frame in the base frame (metres).
        :param seed: current joint positions by name (radians): the start, and the gripper's value.
        :param max_step: largest joint change per iteration, radians (keeps the iteration stable).
        """
        target = pin.SE3(np.asarray(base_M_target[:3, :3], dtype=float), np.asarray(base_M_target[:3, 3], dtype=float))
        q = self.full_q(seed).copy()
        err_pos = err_rot = float('inf')
        iteration = 0
        for iteration in range(1, max_iterations + 1):  # noqa: B007 - reported in the result
            pin.forwardKinematics(self.model, self.data, q)
            base = pin.updateFramePlacement(self.model, self.data, self.base_id)
            tool = pin.updateFramePlacement(self.model, self.data, self.tool_id)
            current = base.actInv(tool)
            error = pin.log6(current.actInv(target)).vector
            err_pos = float(np.linalg.norm(target.translation - current.translation))
            err_rot = float(np.linalg.norm(error[3:]))
            if err_pos <= position_tol and err_rot <= rotation_tol:
                break
            jac = pin.computeFrameJacobian(self.model, self.data, q, self.tool_id, pin.LOCAL)[:, self._v_idx]
            dq = jac.T @ np.linalg.solve(jac @ jac.T + self.damping**2 * np.eye(6), error)
            largest = float(np.max(np.abs(dq)))
            if largest > max_step:
                dq *= max_step / largest
            q[self._q_idx] = np.clip(q[self._q_idx] + dq, self._lower, self._upper)
        return IkResult(q[self._q_idx].copy(), err_pos, err_rot, iteration)

    def arm_seed(self, arm: Sequence[float], gripper: float = 0.0) -> dict[str, float]:
        """A seed dict from arm joint positions (radians) and the drive_joint value."""
        seed = dict(zip(ARM_JOINTS, (float(v) for v in arm), strict=True))
        seed['drive_joint'] = float(gripper)
        return seed
