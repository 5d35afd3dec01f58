"""The joint-space rules of the safety layer: ``joint_step`` and ``joint_limit`` (see :mod:`vt_policy_bridge.safety`).

A pose step that is small at the TCP can be a large joint move near a singularity (a 0.15 rad
rotation at the wrist singularity needs 0.55 rad, 5.5 rad/s at 10 Hz), and a pose step that stays
in the workspace box can still drive a joint through its limit. So the joint move of every pose
target is predicted (:meth:`EeKinematics.predict_joint_step`, IK iterated from the measured
joints), judged against the per-step joint bound (``max_step_joint_rad``, or the URDF velocity x
the control period if that is smaller) and the limit band, and the step is scaled back towards the
last target until it passes; only a step that has to be scaled is predicted again. Joint targets
are clamped to the same bound and band directly.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from vt_policy_bridge.actions import Pose
from vt_policy_bridge.kinematics import EeKinematics, JointLimit
from vt_policy_bridge.rotations import interpolate_rotation

if TYPE_CHECKING:
    from vt_policy_bridge.safety import SafetyLimits

#: counts an intervention: (reason, detail, stamp_ns)
Intervene = Callable[[str, str, int], None]


class JointGuard:
    """Judges steps in joint space; every intervention goes to ``intervene``.

    :param limits: the safety layer's limits (``max_step_joint_rad``, ``joint_margin_rad``, the
        workspace box a scaled step stays in).
    :param joint_limits: URDF position limits of the arm joints, radians.
    :param kinematics: predicts the joint move of a pose target; without it only the measured
        joints are checked against the limit band.
    :param period_s: the control period, seconds: URDF velocity x this bounds a step.
    """

    def __init__(self, limits: SafetyLimits, joint_limits: Mapping[str, JointLimit],
                 kinematics: EeKinematics | None, period_s: float, intervene: Intervene) -> None:
        self.limits = limits
        self.joint_limits = dict(joint_limits)
        self.kinematics = kinematics
        self.period_s = period_s
        self._intervene = intervene
        #: URDF velocity limits of the arm joints, rad/s (from the kinematics; none: unbounded)
        self.velocity_limits: dict[str, float] = dict(getattr(kinematics, 'velocity_limits', {}))

    def check_pose_step(self, measured: Mapping[str, float], target: Pose, last: Pose | None,
                        clamped: list[str], stamp_ns: int) -> Pose | None:
        """Judge the predicted joint move of ``target``: scaled towards ``last`` (the last target sent)
        to the joint step limits, refused past the limit band (``None``: refused and counted)."""
        deltas = self._predict(measured, target)
        if deltas is not None:
            ratio, worst = self._step_ratio(deltas)
            if ratio < 1.0:
                scaled = self._scale_to_joint_steps(measured, target, last, deltas, ratio, worst, stamp_ns)
                if scaled is None:
                    return None
                target, deltas = scaled
                clamped.append('joint_step')
        if self._drives_past_joint_limit(measured, deltas, stamp_ns):
            return None
        return target

    def _predict(self, measured: Mapping[str, float], target: Pose) -> dict[str, float] | None:
        """The arm-joint move that reaches ``target`` from ``measured`` (``None``: no kinematics or joints)."""
        if self.kinematics is None or not all(n in measured for n in self.kinematics.arm_joints):
            return None
        step = self.kinematics.predict_joint_step(measured, target.matrix())
        return {n: float(d) for n, d in zip(self.kinematics.arm_joints, step, strict=True)}

    def _joint_step_limit(self, name: str) -> float:
        """The largest joint move per step: ``max_step_joint_rad`` or URDF velocity x period, radians."""
        return min(self.limits.max_step_joint_rad, self.velocity_limits.get(name, math.inf) * self.period_s)

    def _step_ratio(self, deltas: Mapping[str, float]) -> tuple[float, str]:
        """(smallest limit / |step| over the joints, that joint); a ratio >= 1 is within every limit."""
        ratio, worst = math.inf, ''
        for name, dq in deltas.items():
            if dq != 0.0 and self._joint_step_limit(name) / abs(dq) < ratio:
                ratio, worst = self._joint_step_limit(name) / abs(dq), name
        return ratio, worst

    def _scale_to_joint_steps(self, measured: Mapping[str, float], target: Pose, last: Pose | None,
                              deltas: Mapping[str, float], ratio: float, worst: str,
                              stamp_ns: int) -> tuple[Pose, dict[str, float]] | None:
        """Move ``target`` back towards ``last`` until its predicted joint move is within limits.

        The fraction of the step kept is the limit ratio with 2 % to spare, re-predicted (the move
        grows faster than linearly near a singularity), at most three times; refused without a last
        target, or when even that is not enough (the measured joints lag the last target).
        """
        dq, limit = deltas[worst], self._joint_step_limit(worst)
        detail = (f'{worst} step {dq:.3f} rad ({abs(dq) / self.period_s:.2f} rad/s) above its {limit:.3f} rad '
                  f'limit (max_step_joint_rad {self.limits.max_step_joint_rad:.3f}, URDF velocity '
                  f'{self.velocity_limits.get(worst, math.inf):.2f} rad/s x {self.period_s:.3f} s)')
        if last is not None:
            low, high = np.asarray(self.limits.workspace_min), np.asarray(self.limits.workspace_max)
            fraction = 1.0
            for _ in range(3):
                fraction *= 0.98 * ratio
                candidate = Pose(np.clip(last.position + fraction * (target.position - last.position), low, high),
                                 interpolate_rotation(last.rotation, target.rotation, fraction))
                predicted = self._predict(measured, candidate) or {}  # never None: same joints as before
                ratio, _ = self._step_ratio(predicted)
                if ratio >= 1.0:
                    self._intervene('joint_step', f'{detail}: pose step scaled to {fraction:.2f}', stamp_ns)
                    return candidate, predicted
        self._intervene('joint_step', f'{detail}: refused', stamp_ns)
        return None

    def _drives_past_joint_limit(self, measured: Mapping[str, float], deltas: Mapping[str, float] | None,
                                 stamp_ns: int) -> bool:
        margin = self.limits.joint_margin_rad
        names = [n for n in self.joint_limits if n in measured]
        if not names:
            return False
        deltas = deltas if deltas is not None else dict.fromkeys(names, 0.0)
        for name in names:
            low, high = self.joint_limits[name]
            q, dq = float(measured[name]), float(deltas.get(name, 0.0))
            predicted = q + dq
            if (predicted < low + margin and dq <= 0) or (predicted > high - margin and dq >= 0):
                self._intervene('joint_limit', f'{name} at {q:.3f} rad would move to {predicted:.3f} rad, '
                                f'limits [{low:.3f}, {high:.3f}] - {margin:.3f} margin: refused', stamp_ns)
                return True
        return False

    def clamp_joint_targets(self, joints: Mapping[str, float], last: Mapping[str, float] | None,
                            clamped: list[str], stamp_ns: int) -> dict[str, float]:
        """Joint targets clamped to ``max_step_joint_rad`` from ``last`` (the last joint targets sent)
        and into the limit band, each clamp counted."""
        out: dict[str, float] = {}
        margin = self.limits.joint_margin_rad
        for name, value in joints.items():
            target = float(value)
            if last is not None and name in last:
                previous = last[name]
                step = target - previous
                if abs(step) > self.limits.max_step_joint_rad:
                    target = previous + np.sign(step) * self.limits.max_step_joint_rad
                    clamped.append('joint_step')
                    self._intervene('joint_step', f'{name} step {step:.3f} rad clamped', stamp_ns)
            if name in self.joint_limits:
                low, high = self.joint_limits[name]
                bounded = min(max(target, low + margin), high - margin)
                if bounded != target:
                    clamped.append('joint_limit')
                    self._intervene('joint_limit', f'{name} target {target:.3f} rad clamped to {bounded:.3f}', stamp_ns)
                    target = bounded
            out[name] = float(target)
        return out
