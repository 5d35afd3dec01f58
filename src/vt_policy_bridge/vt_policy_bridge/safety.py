"""The safety layer between decoded actions and the robot.

Rules, each counted per occurrence under its reason:

==================  ===============================================================  ==========
reason              rule                                                             effect
==================  ===============================================================  ==========
non_finite          a NaN/Inf anywhere in the command                                refused
estop               any command while the e-stop is latched                          refused
step_translation    target farther than ``max_step_translation_m`` from the last     clamped
step_rotation       rotation step above ``max_step_rotation_rad``                    clamped
workspace           target position outside the base-frame box                       clamped
joint_step          a joint target step above ``max_step_joint_rad``; or a pose      clamped /
                    step whose predicted joint move exceeds ``max_step_joint_rad``   refused
                    or the URDF velocity x control period (near a singularity): the
                    pose step is scaled towards the last target until it does not
joint_limit         joint target outside [lower + margin, upper - margin], or a      clamped /
                    pose step whose IK (iterated from the measured joints) drives    refused
                    a joint further past that band
stale_observation   an input older than its limit                                    hold
server_lost         no chunk because the policy server is unreachable or failing     hold
backend_error       the backend raised :class:`BackendError` for a pose, joint or    hold
                    gripper command, or its ``health()`` failures grew in a tick
==================  ===============================================================  ==========

A refused command or a hold calls the backend's ``hold()``; the e-stop calls ``stop()`` at
once and latches until :meth:`SafetyLayer.reset_estop`. :meth:`SafetyLayer.send` returns what was
actually sent after clamping (``None`` when nothing was). A failing robot command never leaves
:meth:`SafetyLayer.send`: it is counted, the arm holds, and :attr:`SafetyLayer.consecutive_failures`
lets the episode end after a few in a row (the gripper goes first, so a failing gripper leaves the
arm where it was instead of moving it without its grasp).

The joint rules (``joint_step``, ``joint_limit``) are :class:`~vt_policy_bridge.joint_guard.JointGuard`'s:
the joint move of a pose target is predicted once per step and judged against the per-step joint
bound and the limit band; only a step that has to be scaled is predicted again.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np

from vt_policy_bridge.actions import Command, Pose
from vt_policy_bridge.backends.base import RobotBackend
from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.joint_guard import JointGuard
from vt_policy_bridge.kinematics import EeKinematics, JointLimit
from vt_policy_bridge.rotations import interpolate_rotation, rotation_angle

_LOG = logging.getLogger('vt.policy.safety')

REASONS = ('non_finite', 'estop', 'step_translation', 'step_rotation', 'workspace', 'joint_step', 'joint_limit',
           'stale_observation', 'server_lost', 'backend_error')


@dataclasses.dataclass(frozen=True)
class SafetyLimits:
    """Limits in the robot base frame (metres, radians), per control step.

    :param workspace_min: lower corner of the allowed TCP box, metres, base frame.
    :param workspace_max: upper corner, metres, base frame.
    :param max_step_translation_m: the largest TCP move per step, metres.
    :param max_step_rotation_rad: the largest TCP rotation per step, radians.
    :param max_step_joint_rad: the largest joint move per step (joint targets, and the predicted joint
        move of a pose target), radians.
    :param joint_margin_rad: keep joints this far inside their URDF limits, radians.
    """

    workspace_min: tuple[float, float, float] = (0.15, -0.45, 0.0)
    workspace_max: tuple[float, float, float] = (0.75, 0.45, 0.65)
    max_step_translation_m: float = 0.03
    max_step_rotation_rad: float = 0.15
    max_step_joint_rad: float = 0.25
    joint_margin_rad: float = 0.05

    def __post_init__(self) -> None:
        low, high = np.asarray(self.workspace_min), np.asarray(self.workspace_max)
        if low.shape != (3,) or high.shape != (3,) or np.any(low >= high):
            raise ValueError(f'workspace_min {self.workspace_min} must be below workspace_max {self.workspace_max}')
        for name in ('max_step_translation_m', 'max_step_rotation_rad', 'max_step_joint_rad'):
            if not getattr(self, name) > 0:
                raise ValueError(f'{name} must be positive, got {getattr(self, name)!r}')


class Intervention(NamedTuple):
    reason: str
    detail: str
    stamp_ns: int


@dataclasses.dataclass(frozen=True)
class SentCommand:
    """What reached the backend: the (clamped) targets and the rules that changed them.

    :param pose: the pose target sent, base frame (``None`` for joint targets).
    :param joints: the joint targets sent, radians (``None`` for pose targets).
    :param gripper_closure: the gripper command sent this step (``None``: unchanged, not resent).
    :param clamped: reasons of the rules that modified the command.
    """

    pose: Pose | None
    joints: dict[str, float] | None
    gripper_closure: float | None
    clamped: tuple[str, ...]
    stamp_ns: int


def _joint_rule(name: str, doc: str) -> property:
    """An attribute of :class:`SafetyLayer` that is its :class:`JointGuard`'s ``name``."""
    return property(lambda layer: getattr(layer.joints, name),
                    lambda layer, value: setattr(layer.joints, name, value), doc=doc)


class SafetyLayer:
    """Checks, clamps, counts, and forwards to a backend.

    :param backend: where commands go.
    :param limits: the limits above.
    :param joint_limits: URDF limits of the arm joints, radians.
    :param kinematics: predicts the joint move of a pose target (joint-limit rule; IK iterated from
        the measured joints to convergence); optional.
    :param on_intervention: called with every :class:`Intervention` (publishing, recording).
    :param period_s: the control period, seconds (default: the backend's ``options.period_s``); the
        URDF velocity limits x this bound the joint move of one pose step.
    """

    def __init__(self, backend: RobotBackend, limits: SafetyLimits, joint_limits: Mapping[str, JointLimit],
                 kinematics: EeKinematics | None = None,
                 on_intervention: Callable[[Intervention], None] | None = None,
                 period_s: float | None = None) -> None:
        self.backend = backend
        self.on_intervention = on_intervention
        #: the joint rules (``joint_step``, ``joint_limit``)
        self.joints = JointGuard(limits, joint_limits, kinematics,
                                 float(period_s if period_s is not None else backend.options.period_s), self._intervene)
        self.counts: collections.Counter[str] = collections.Counter()
        self.estopped = False
        self._last_pose: Pose | None = None
        self._last_joints: dict[str, float] | None = None
        self._gripper_sent: float | None = None
        #: robot commands that failed in a row (reset once a command is known to have gone through:
        #: see :meth:`check_backend`)
        self.consecutive_failures = 0
        self._unconfirmed = False  # a command was sent whose success is not known yet
        self._confirm_at = 0  # ... known once the backend's health().settled reaches this
        self._gripper_failures_seen = 0  # health().gripper_failures already acted on
        #: the last robot command error ('' before the first)
        self.last_backend_error = ''
        self._failures_seen = 0  # the backend's health().failures already counted (check_backend)

    # the joint rules' settings, read and set on the layer, where a lab (and the bridge, on a
    # parameter change) looks for them: one copy, so that what is set is what is enforced
    limits = _joint_rule('limits', 'The limits above (the joint rules read the same).')
    joint_limits = _joint_rule('joint_limits', 'URDF position limits of the arm joints, radians.')
    kinematics = _joint_rule('kinematics', 'Predicts the joint move of a pose target (``None``: none).')
    velocity_limits = _joint_rule('velocity_limits', 'URDF velocity limits of the arm joints, rad/s (none: unbounded).')
    period_s = _joint_rule('period_s', 'The control period, seconds: URDF velocity x this bounds a joint step.')

    # --- bookkeeping --------------------------------------------------------------------------------
    def _intervene(self, reason: str, detail: str, stamp_ns: int) -> None:
        self.counts[reason] += 1
        _LOG.debug('intervention %s: %s', reason, detail)
        if self.on_intervention is not None:
            self.on_intervention(Intervention(reason, detail, stamp_ns))

    def anchor(self, pose: Pose | None, joints: Mapping[str, float] | None, new_episode: bool = False) -> None:
        """Set the reference of the per-step limits to the measured robot (episode start, after a hold);
        ``new_episode`` also forgets the last gripper command, so the first step sends it."""
        self._last_pose = pose
        self._last_joints = dict(joints) if joints is not None else None
        if new_episode:
            self._gripper_sent = None

    @property
    def total_interventions(self) -> int:
        return sum(self.counts.values())

    # --- holds and the e-stop --------------------------------------------------------------------------
    def hold(self, reason: str, detail: str, stamp_ns: int) -> None:
        """Hold the arm for ``reason`` (stale_observation, server_lost, ...), counted."""
        self._intervene(reason, detail, stamp_ns)
        if not self.estopped:
            self.backend.hold()

    def estop(self, detail: str, stamp_ns: int) -> Any:
        """Stop the arm at once and latch: every later command is refused until :meth:`reset_estop`.

        The latch holds even when the stop could not be sent: the operator must hear that (the
        e-stop service answers ``success: False``), and nothing may move the arm afterwards.

        :returns: the backend's ``stop()`` result: ``None``, or a future of the controller's answer.
        :raises BackendError: the stop command could not be sent (counted under ``backend_error``).
        """
        try:
            return self.backend.stop()
        except BackendError as exc:
            self.last_backend_error = str(exc)
            self._intervene('backend_error', f'e-stop not sent: {exc}', stamp_ns)
            raise
        finally:
            self.estopped = True
            self._intervene('estop', detail, stamp_ns)

    def reset_estop(self) -> None:
        """Unlatch after the operator has made the scene safe; the backend is re-enabled."""
        if self.estopped:
            self.backend.clear_stop()
        self.estopped = False

    def reset_failures(self) -> None:
        """Start a new count (episode start): earlier faults of the backend are not this episode's."""
        self.consecutive_failures = 0
        self._unconfirmed = False
        health = self.backend.health()
        self._failures_seen, self._gripper_failures_seen = health.failures, health.gripper_failures

    def check_backend(self, stamp_ns: int) -> bool:
        """Once per tick: new ``health().failures`` (streamed setpoints, service answers: never raised into
        :meth:`send`) are a failed command (counted, held; the gripper command re-sent next when it was
        the one that failed); True then (caller holds).

        A sent command counts as gone through (resetting :attr:`consecutive_failures`) only here, once
        no failure grew and the calls it made are answered (``health().settled``): a service refusal
        arrives after :meth:`send` returned, so a command that is re-sent and refused every time still
        adds up to an abort. Calls made later (a servo stream) do not delay this.
        """
        health = self.backend.health()
        if health.failures <= self._failures_seen:
            if self._unconfirmed and health.settled >= self._confirm_at:
                self.consecutive_failures = 0
                self._unconfirmed = False
            return False
        self._unconfirmed = False
        if health.gripper_failures > self._gripper_failures_seen:  # the gripper command itself failed: again
            self._gripper_sent = None
        self._gripper_failures_seen = health.gripper_failures
        self._command_failed(BackendError(health.last_error or f'{self.backend.name}: a command failed'), stamp_ns)
        return True

    # --- commands ---------------------------------------------------------------------------------------
    def send(self, command: Command, measured_joints: Mapping[str, float], stamp_ns: int) -> SentCommand | None:
        """Check and clamp ``command``, send it, and return what was sent (``None``: refused, arm held).

        :param command: the decoded step (pose or joint target, gripper state).
        :param measured_joints: the arm's joint positions now, radians (joint-limit rule).
        :param stamp_ns: node time, for the intervention records.
        """
        if self.estopped:
            self._intervene('estop', 'command refused: e-stop latched', stamp_ns)
            return None
        closure = 1.0 if command.gripper_closed else 0.0
        if not np.all(np.isfinite(command.raw)) or (command.pose is not None and not command.pose.is_finite()) or (
                command.joints is not None and not all(np.isfinite(v) for v in command.joints.values())):
            self._intervene('non_finite', f'action {np.array2string(command.raw, precision=4)} refused', stamp_ns)
            self.backend.hold()
            return None
        clamped: list[str] = []
        pose: Pose | None = None
        joints: dict[str, float] | None = None
        if command.pose is not None:
            checked = self.joints.check_pose_step(measured_joints, self._clamp_pose(command.pose, clamped, stamp_ns),
                                                  self._last_pose, clamped, stamp_ns)
            if checked is None:
                self.backend.hold()
                return None
            pose = checked
        else:
            joints = self.joints.clamp_joint_targets(command.joints or {}, self._last_joints, clamped, stamp_ns)
        gripper = None
        try:
            if self._gripper_sent is None or closure != self._gripper_sent:
                self.backend.send_gripper(closure)
                self._gripper_sent = gripper = closure
            if pose is not None:
                self.backend.send_pose_target(pose)
                self._last_pose = pose
            else:
                self.backend.send_joint_target(joints or {})
                self._last_joints = joints
        except BackendError as exc:
            self._command_failed(exc, stamp_ns)
            return None
        self._unconfirmed = True  # gone through once a check_backend sees its calls answered, no failure
        self._confirm_at = self.backend.health().issued
        return SentCommand(pose, joints, gripper, tuple(clamped), stamp_ns)

    def _command_failed(self, exc: BackendError, stamp_ns: int) -> None:
        """A robot command failed: count it, remember why, hold (the hold itself may fail too); the
        backend's own count of it is taken as seen, so :meth:`check_backend` does not count it again."""
        self.consecutive_failures += 1
        self._unconfirmed = False
        self.last_backend_error = str(exc)
        self._intervene('backend_error', f'robot command failed ({self.consecutive_failures} in a row): {exc}',
                        stamp_ns)
        try:
            self.backend.hold()
        except BackendError as hold_exc:
            _LOG.error('holding after a failed command failed too: %s', hold_exc)
        self._failures_seen = self.backend.health().failures

    def _clamp_pose(self, pose: Pose, clamped: list[str], stamp_ns: int) -> Pose:
        position, rotation = pose.position.copy(), pose.rotation
        last = self._last_pose
        if last is not None:
            step = position - last.position
            distance = float(np.linalg.norm(step))
            if distance > self.limits.max_step_translation_m:
                position = last.position + step * (self.limits.max_step_translation_m / distance)
                clamped.append('step_translation')
                self._intervene('step_translation', f'{distance * 1000:.1f} mm step clamped to '
                                f'{self.limits.max_step_translation_m * 1000:.1f} mm', stamp_ns)
            angle = rotation_angle(rotation @ last.rotation.T)
            if angle > self.limits.max_step_rotation_rad:
                rotation = interpolate_rotation(last.rotation, rotation, self.limits.max_step_rotation_rad / angle)
                clamped.append('step_rotation')
                self._intervene('step_rotation', f'{angle:.3f} rad step clamped to '
                                f'{self.limits.max_step_rotation_rad:.3f} rad', stamp_ns)
        low, high = np.asarray(self.limits.workspace_min), np.asarray(self.limits.workspace_max)
        inside = np.clip(position, low, high)
        if not np.array_equal(inside, position):
            clamped.append('workspace')
            self._intervene('workspace', f'target {np.round(position, 4).tolist()} m clamped to '
                            f'{np.round(inside, 4).tolist()} m', stamp_ns)
        return Pose(inside, rotation)
