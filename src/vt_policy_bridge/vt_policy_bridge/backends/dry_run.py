"""Dry-run backend: logs every command and integrates it into a simulated arm, so the loop closes.

Pose targets are reached within the step (the IK of :class:`~vt_policy_bridge.kinematics.EeKinematics`
from the current joints, clamped to the URDF limits), joint targets and the gripper are taken as
given, and the joint states it reports are consistent with the targets, so the bridge's FK-based
state, the overlay and a recording all see a moving arm without hardware.

Settings: ``log_commands`` (bool, default True: one INFO line per command).
"""

from __future__ import annotations

import collections
import logging
from collections.abc import Mapping
from typing import Any

import numpy as np

from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends.base import (
    GRIPPER_CLOSED_RAD,
    GRIPPER_JOINT,
    BackendOptions,
    RobotBackend,
    RobotState,
)
from vt_policy_bridge.errors import BackendError

_LOG = logging.getLogger('vt.policy.dry_run')

#: Arm joints putting link_tcp at (0.4, 0, 0.3) m in link_base, pointing down (xArm7 default kinematics).
HOME_JOINTS = {'joint1': 0.0, 'joint2': -0.2685, 'joint3': 0.0, 'joint4': 1.0956, 'joint5': 0.0,
               'joint6': 1.3641, 'joint7': 0.0}


class DryRunBackend(RobotBackend):
    """A simulated arm that does exactly what it is told (and says so in the log)."""

    name = 'dry_run'
    publishes_joint_states = True
    supports_joint_targets = True

    def __init__(self, options: BackendOptions) -> None:
        super().__init__(options)
        start = dict(options.initial_joints or {n: HOME_JOINTS.get(n, 0.0) for n in options.arm_joints})
        self._joints = {n: float(start.get(n, 0.0)) for n in options.arm_joints}
        self._gripper = 0.0
        self._stopped = False
        self._log = bool(options.settings.get('log_commands', True))
        #: every command, newest last: (kind, stamp_ns, value)
        self.commands: collections.deque[tuple[str, int, Any]] = collections.deque(maxlen=10_000)
        self.ik_failures = 0

    def connect(self) -> None:
        self._connected = True
        self._stopped = False
        self._record('connect', None)

    def disconnect(self) -> None:
        if self._connected:
            self._record('disconnect', None)
        self._connected = False

    def _record(self, kind: str, value: Any) -> None:
        stamp = int(self.options.clock_ns())
        self.commands.append((kind, stamp, value))
        if self._log:
            _LOG.info('dry-run %s %s', kind, '' if value is None else value)

    def _refuse_when_stopped(self, what: str) -> None:
        self._require_connected()
        if self._stopped:
            raise BackendError(f'dry_run backend: {what} refused, the arm is e-stopped (clear_stop() first)')

    def read_state(self) -> RobotState:
        self._require_connected()
        names = (*self._joints, GRIPPER_JOINT)
        positions = np.array([*self._joints.values(), self._gripper * GRIPPER_CLOSED_RAD])
        return RobotState(int(self.options.clock_ns()), names, positions, self._gripper)

    def send_pose_target(self, pose: Pose) -> None:
        self._refuse_when_stopped('pose target')
        self._record('pose', (np.round(pose.position, 5).tolist(), np.round(pose.rotvec, 5).tolist()))
        kinematics = self.options.kinematics
        if kinematics is None:
            raise BackendError('dry_run backend: pose targets need kinematics (a URDF)')
        result = kinematics.solve_ik(pose.matrix(), self._joints)
        if not result.converged:
            self.ik_failures += 1
            _LOG.warning('dry-run IK did not converge: %.1f mm, %.3f rad left', result.position_error_m * 1000,
                         result.rotation_error_rad)
        self._joints.update(result.positions)

    def send_joint_target(self, positions: Mapping[str, float]) -> None:
        self._refuse_when_stopped('joint target')
        self._record('joints', {n: round(float(v), 5) for n, v in positions.items()})
        kinematics = self.options.kinematics
        clamped = kinematics.clamp(positions) if kinematics is not None else dict(positions)
        self._joints.update({n: float(v) for n, v in clamped.items() if n in self._joints})

    def send_gripper(self, closure: float) -> None:
        self._refuse_when_stopped('gripper command')
        self._record('gripper', round(float(closure), 4))
        self._gripper = float(np.clip(closure, 0.0, 1.0))

    def hold(self) -> None:
        self._record('hold', None)

    def stop(self) -> None:
        self._stopped = True
        self._record('stop', None)

    def clear_stop(self) -> None:
        self._require_connected()
        self._stopped = False
        self._record('clear_stop', None)
