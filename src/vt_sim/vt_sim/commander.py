"""Arm and gripper commands for the simulated xArm: Cartesian or joint targets -> servo set-points.

Like the xArm controller in its streaming modes, a new target is reached smoothly: the joint
set-points move from where they are to the target's IK solution over ``blend_s`` seconds of sim
time (the bridge's control period), and a target the arm cannot reach is refused with a count
and a reason instead of sending the arm somewhere else. Pose targets go through damped least
squares IK on the rig's URDF (:class:`vt_sim.ik.IkSolver`, seeded with the current set-point), so
the overlay's FK and the sim agree on where "the tool" is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from vt_sim.config import ARM_JOINTS, GRIPPER_JOINT
from vt_sim.ik import IkSolver
from vt_sim.model import SimRig

#: drive_joint at closure 1.0 (the xArm gripper's "closed").
GRIPPER_CLOSED_RAD = 0.85


@dataclasses.dataclass
class CommandStats:
    """What the commander did, for ``/diagnostics``."""

    pose_targets: int = 0
    joint_targets: int = 0
    gripper_targets: int = 0
    holds: int = 0
    refused: int = 0
    last_refusal: str = ''
    last_ik_error_m: float = 0.0


class ArmCommander:
    """Owns the servo set-points of ``sim``; call :meth:`update` before every physics chunk.

    :param sim: the simulated rig.
    :param ik: IK for the commanded tool frame.
    :param blend_s: seconds over which a new target is blended in (0: at once).
    :param max_ik_error_m: refuse pose targets IK cannot reach closer than this, metres.
    """

    def __init__(self, sim: SimRig, ik: IkSolver, blend_s: float = 0.1, max_ik_error_m: float = 0.005) -> None:
        self.sim, self.ik = sim, ik
        self.blend_s = float(blend_s)
        self.max_ik_error_m = float(max_ik_error_m)
        self.stats = CommandStats()
        self._from = sim.arm_target()
        self._to = self._from.copy()
        self._t0 = sim.time
        self._grip_from = self._grip_to = sim.gripper_target()

    def _blend_to(self, q: np.ndarray | None, drive: float | None = None) -> None:
        now_q, now_g = self._current()
        self._from, self._grip_from = now_q, now_g
        self._to = self._to if q is None else np.asarray(q, dtype=float)
        self._grip_to = self._grip_to if drive is None else float(drive)
        self._t0 = self.sim.time

    def _current(self) -> tuple[np.ndarray, float]:
        a = 1.0 if self.blend_s <= 0 else min(1.0, (self.sim.time - self._t0) / self.blend_s)
        return self._from + a * (self._to - self._from), self._grip_from + a * (self._grip_to - self._grip_from)

    def set_pose_target(self, base_M_tool: np.ndarray) -> bool:  # noqa: N803
        """Blend towards the IK solution for a 4x4 tool pose in the base frame; ``False`` if refused."""
        pose = np.asarray(base_M_tool, dtype=float)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            return self._refuse(f'pose target is not a finite 4x4 transform: {pose!r}')
        seed = self.ik.arm_seed(self._to, self.sim.joint_positions()[GRIPPER_JOINT])
        result = self.ik.solve(pose, seed)
        self.stats.last_ik_error_m = result.position_error
        if result.position_error > self.max_ik_error_m or result.rotation_error > 10 * self.max_ik_error_m:
            return self._refuse(f'IK cannot reach {np.round(pose[:3, 3], 4).tolist()} m: '
                                f'{result.position_error * 1000:.1f} mm / {result.rotation_error:.3f} rad left')
        self.stats.pose_targets += 1
        self._blend_to(result.q)
        return True

    def set_joint_target(self, positions: Mapping[str, float]) -> bool:
        """Blend the named arm joints (radians) towards ``positions``; others keep their target."""
        q = self._to.copy()
        for name, value in positions.items():
            if name == GRIPPER_JOINT:
                continue
            if name not in ARM_JOINTS or not np.isfinite(value):
                return self._refuse(f'joint target {name}={value!r} is not a finite arm joint position')
            q[ARM_JOINTS.index(name)] = float(value)
        self.stats.joint_targets += 1
        drive = positions.get(GRIPPER_JOINT)
        self._blend_to(q, None if drive is None else float(drive))
        return True

    def set_gripper_closure(self, closure: float) -> bool:
        """0 = open .. 1 = closed (drive_joint 0 .. 0.85 rad); clipped."""
        if not np.isfinite(closure):
            return self._refuse(f'gripper closure {closure!r} is not finite')
        self.stats.gripper_targets += 1
        self._blend_to(None, GRIPPER_CLOSED_RAD * float(np.clip(closure, 0.0, 1.0)))
        return True

    def hold(self) -> None:
        """Stop where the arm is now: the set-points become the measured joint positions."""
        self.stats.holds += 1
        self._from = self._to = self.sim.arm_positions()
        self._grip_from = self._grip_to = self.sim.gripper_target()
        self._t0 = self.sim.time

    def reset(self) -> None:
        """Forget targets: hold the sim's current set-points (after :meth:`SimRig.reset`)."""
        self._from = self._to = self.sim.arm_target()
        self._grip_from = self._grip_to = self.sim.gripper_target()
        self._t0 = self.sim.time

    def update(self) -> None:
        """Write the blended set-points for the current sim time into the servos."""
        q, drive = self._current()
        self.sim.set_arm_target(q)
        self.sim.set_gripper_target(drive)

    def _refuse(self, reason: str) -> bool:
        self.stats.refused += 1
        self.stats.last_refusal = reason
        return False
