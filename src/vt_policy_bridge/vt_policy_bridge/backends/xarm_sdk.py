"""xArm Python SDK backend (``xarm-python-sdk``, ``from xarm.wrapper import XArmAPI``).

Two ways to follow the policy's 10 Hz pose targets:

* ``mode: 1`` (servo, default): the controller executes only the latest
  ``set_servo_cartesian_aa`` setpoint, with no interpolation, so a
  :class:`~vt_policy_bridge.backends.streaming.ServoStreamer` thread ramps from the current
  setpoint to each new target over one control period and streams setpoints at
  ``servo_rate_hz`` (>= 100 Hz, default 200);
* ``mode: 7`` (Cartesian online trajectory planning): each target is one
  ``set_position_aa(..., wait=False)`` that the controller re-plans on the fly, at a speed that
  covers the step in one period.

Units at this edge: millimetres and radians (the API is opened with ``is_radian=True``), the
gripper 0 (closed) .. 850 (open) pulses. Every call's return code is checked; a failing setup
call raises :class:`~vt_policy_bridge.errors.BackendError` naming the call and its code, a failing
setpoint is counted (``streamer.stats``) and reported, never raised into the control loop.

Reading the state must not hold up the setpoint stream: every SDK command goes over one socket
under the SDK's own lock, so a command read blocks the next setpoint for its round trip. The
arm's joints and TCP pose are therefore taken from the SDK's report stream (``report_type``
``'real'``: the controller pushes them at 100 Hz on port 30003; ``api.angles`` and
``api.position`` are its cache, no command), trusted once it agrees with a ``get_servo_angle``
command read (before the first report the cache holds the SDK's defaults), and replaced by that
command read whenever the report socket is down; the gripper, whose position is a Modbus command through the controller,
is read at most every ``gripper_read_period_s`` and reported with its own stamp.

The controller's TCP offset must make its reported pose the URDF's ``ee_frame`` (the bridge's
FK and safety limits are in that frame, the servo ramp starts from the controller's pose): when the
backend has the kinematics (the node passes them), :meth:`XArmSdkBackend.connect` and
:meth:`XArmSdkBackend.clear_stop` compare ``get_position_aa`` with FK(``ee_frame``) of
``get_servo_angle`` and refuse with a :class:`~vt_policy_bridge.errors.BackendError` naming both
poses when they differ by more than ``TCP_TOLERANCE_M`` / ``TCP_TOLERANCE_RAD`` (UFACTORY's default
TCP offset of 0 reports the flange, 172 mm short of link_tcp: the first servo ramp would cover
those 172 mm in one period).

Settings: ``ip`` (required), ``mode`` (1 or 7), ``servo_rate_hz`` (200), ``gripper_speed``
(pulses/s, 2000), ``mode7_speed_min_mm_s`` (10), ``mode7_mvacc_mm_s2`` (1000),
``report_type`` (``'real'``), ``gripper_read_period_s`` (0.1), ``stream_thread`` (True; tests
drive ``streamer.step()`` themselves with False), and ``api_factory`` (tests pass a recording
double of ``XArmAPI``; called with the ip and ``report_type``).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends.base import (
    GRIPPER_CLOSED_RAD,
    GRIPPER_JOINT,
    BackendHealth,
    BackendOptions,
    RobotBackend,
    RobotState,
)
from vt_policy_bridge.backends.streaming import PoseInterpolator, ServoStreamer, mm_aa_to_pose, pose_to_mm_aa
from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.rotations import rotation_angle, rpy_to_matrix

_LOG = logging.getLogger('vt.policy.xarm_sdk')

GRIPPER_OPEN_PULSES = 850.0
SERVO_MODE = 1
ONLINE_PLANNING_MODE = 7
STOP_STATE = 4
#: the largest disagreement between the controller's TCP pose and FK(ee_frame) accepted at connect
TCP_TOLERANCE_M = 0.005
TCP_TOLERANCE_RAD = 0.02


def _default_factory(ip: str, report_type: str = 'real') -> Any:
    try:
        from xarm.wrapper import XArmAPI
    except ImportError:
        raise BackendError('xarm_sdk backend: the xArm Python SDK is not installed '
                           '(pip install xarm-python-sdk)') from None
    try:
        return XArmAPI(ip, is_radian=True, report_type=report_type)
    except Exception as exc:  # noqa: BLE001 - the SDK raises a bare Exception ('connect socket failed', 'failed to check version')
        raise BackendError(f'xarm_sdk backend: cannot connect to the xArm at {ip}: {exc}') from None


class XArmSdkBackend(RobotBackend):
    """An xArm7 over UFACTORY's Python SDK, servo-streamed (mode 1) or online-planned (mode 7)."""

    name = 'xarm_sdk'
    publishes_joint_states = True

    def __init__(self, options: BackendOptions) -> None:
        super().__init__(options)
        settings = options.settings
        self.ip = str(settings.get('ip', ''))
        self.mode = int(settings.get('mode', SERVO_MODE))
        if self.mode not in (SERVO_MODE, ONLINE_PLANNING_MODE):
            raise BackendError(f'xarm_sdk backend: mode {self.mode} is not 1 (servo) or 7 (online planning)')
        self.gripper_speed = float(settings.get('gripper_speed', 2000.0))
        self._factory: Callable[..., Any] = settings.get('api_factory') or _default_factory
        self.report_type = str(settings.get('report_type', 'real'))
        self.gripper_read_period_s = float(settings.get('gripper_read_period_s', 0.1))
        self._use_thread = bool(settings.get('stream_thread', True))
        self._speed_min = float(settings.get('mode7_speed_min_mm_s', 10.0))
        self._mvacc = float(settings.get('mode7_mvacc_mm_s2', 1000.0))
        self._clock: Callable[[], float] = settings.get('clock') or time.monotonic
        self.api: Any = None
        self._lock = threading.RLock()
        self.interpolator = PoseInterpolator(options.period_s)
        self.streamer = ServoStreamer(self._send_servo, self.interpolator, float(settings.get('servo_rate_hz', 200.0)),
                                      self._clock, options.stream_bound)
        self._last_target: Pose | None = None
        self.faults = 0
        self.last_error = ''
        # the last gripper read: (closure, stamp ns, clock s)
        self._gripper_read: tuple[float, int, float] | None = None
        # the last command read of the arm joints, and whether the report cache has matched one
        self._commanded_angles: list[float] | None = None
        self._report_valid = False

    # --- SDK calls, each checked ------------------------------------------------------------------
    def _call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            result = getattr(self.api, name)(*args, **kwargs)
        code = result[0] if isinstance(result, (tuple, list)) else result
        if code not in (0, None):
            self.faults += 1
            self.last_error = f'xarm_sdk backend: {name}() returned code {code} (see the SDK\'s API code table)'
            raise BackendError(self.last_error)
        return result

    def health(self) -> BackendHealth:
        """Every failed SDK call (setpoints of the streaming thread included) and the latest one."""
        return BackendHealth(self.faults, self.last_error)

    def _check_tcp(self, pose_mm_aa: list[float], angles: list[float]) -> None:
        """Refuse when the controller's TCP pose is not FK(ee_frame) of its own joint readings."""
        kinematics = self.options.kinematics
        if kinematics is None:
            return
        controller = mm_aa_to_pose(pose_mm_aa)
        fk = Pose.from_matrix(kinematics.pose(dict(zip(self.options.arm_joints, angles, strict=True))))
        distance = float(np.linalg.norm(controller.position - fk.position))
        angle = rotation_angle(controller.rotation @ fk.rotation.T)
        if distance > TCP_TOLERANCE_M or angle > TCP_TOLERANCE_RAD:
            raise BackendError(
                f'xarm_sdk backend: the controller reports its TCP at {np.round(pose_to_mm_aa(controller), 1).tolist()} '
                f'(mm, axis-angle rad) but FK({kinematics.ee_frame}) of its joints is '
                f'{np.round(pose_to_mm_aa(fk), 1).tolist()}: {distance * 1000:.1f} mm and {angle:.3f} rad apart '
                f'(limit {TCP_TOLERANCE_M * 1000:g} mm, {TCP_TOLERANCE_RAD:g} rad); set the controller\'s TCP '
                f'offset to the URDF\'s {kinematics.ee_frame} (UFACTORY Studio, or set_tcp_offset) before moving')

    def _send_servo(self, pose: Pose) -> None:
        self._call('set_servo_cartesian_aa', pose_to_mm_aa(pose), is_radian=True)

    def _enable(self) -> None:
        self._call('clean_warn')
        self._call('clean_error')
        self._call('motion_enable', enable=True)
        self._call('set_mode', self.mode)
        self._call('set_state', state=0)

    # --- lifecycle ----------------------------------------------------------------------------------
    def connect(self) -> None:
        if self._connected:
            return
        if not self.ip:
            raise BackendError('xarm_sdk backend: no robot ip (parameter xarm_ip)')
        self.api = self._factory(self.ip, self.report_type)
        self._gripper_read = None
        self._report_valid = False
        if not getattr(self.api, 'connected', True):
            raise BackendError(f'xarm_sdk backend: cannot connect to the xArm at {self.ip}')
        self._enable()
        self._call('set_gripper_mode', 0)
        self._call('set_gripper_enable', True)
        self._call('set_gripper_speed', self.gripper_speed)
        _, pose = self._call('get_position_aa', is_radian=True)
        try:
            self._check_tcp(pose, self._read_arm_by_command())
        except BackendError:
            with self._lock:
                self.api.disconnect()
            self.api = None
            raise
        with self.streamer.lock:  # the measured pose: where the ramp and the speed bound start
            self.interpolator.reset(mm_aa_to_pose(pose), self._clock())
            self.streamer.last_pose = mm_aa_to_pose(pose)
        self._connected = True
        if self.mode == SERVO_MODE and self._use_thread:
            self.streamer.start()
        _LOG.info('xArm at %s ready in mode %d', self.ip, self.mode)

    def disconnect(self) -> None:
        if self.api is None:
            return
        self.streamer.stop()
        if self._connected:
            for name, args in (('set_mode', (0,)), ('set_state', ())):
                try:
                    self._call(name, *args, **({'state': 0} if name == 'set_state' else {}))
                except BackendError as exc:
                    _LOG.warning('leaving servo mode: %s', exc)
        with self._lock:
            self.api.disconnect()
        self._connected = False
        self.api = None

    # --- state --------------------------------------------------------------------------------------
    def read_state(self) -> RobotState:
        """Arm joints (and TCP pose) from the report stream, the gripper at most every period.

        No command is sent for the arm while the report socket is up, so reading never delays a
        servo setpoint; the gripper's Modbus read is one command per ``gripper_read_period_s``.
        """
        self._require_connected()
        stamp = int(self.options.clock_ns())
        arm, pose = self._read_arm()
        closure, gripper_stamp = self._read_gripper(stamp)
        names = (*self.options.arm_joints, GRIPPER_JOINT)
        return RobotState(stamp, names, np.array([*arm, closure * GRIPPER_CLOSED_RAD]), closure, pose,
                          gripper_stamp_ns=gripper_stamp)

    def _read_arm(self) -> tuple[list[float], Pose | None]:
        """Joint angles (rad) and TCP pose: the report cache when live and validated, else a command."""
        n_arm = len(self.options.arm_joints)
        reported = bool(getattr(getattr(self.api, 'arm', None), 'reported', False))
        if not reported:
            self._report_valid = False
        else:
            arm = [float(a) for a in list(self.api.angles)[:n_arm]]
            if not self._report_valid and self._commanded_angles is not None and len(arm) == n_arm:
                # before its first report the SDK's cache holds defaults: trust it once it agrees
                self._report_valid = bool(np.allclose(arm, self._commanded_angles, atol=0.01))
            if self._report_valid:
                self._check_angles(arm)
                position = [float(v) for v in list(self.api.position)[:6]]
                return arm, Pose(np.array(position[:3]) / 1000.0, rpy_to_matrix(np.array(position[3:6])))
        return self._read_arm_by_command(), None

    def _read_arm_by_command(self) -> list[float]:
        _, angles = self._call('get_servo_angle', is_radian=True)
        arm = [float(a) for a in list(angles)[:len(self.options.arm_joints)]]
        self._check_angles(arm)
        self._commanded_angles = arm
        return arm

    def _check_angles(self, arm: list[float]) -> None:
        if len(arm) != len(self.options.arm_joints) or not all(np.isfinite(arm)):
            raise BackendError(f'xarm_sdk backend: joint angles {arm} for {len(self.options.arm_joints)} arm joints')

    def _read_gripper(self, stamp_ns: int) -> tuple[float, int]:
        """(closure, stamp) of the gripper, read anew when the last read is a period old."""
        now = self._clock()
        last = self._gripper_read
        if last is None or now - last[2] >= self.gripper_read_period_s:
            _, pulses = self._call('get_gripper_position')
            closure = float(np.clip((GRIPPER_OPEN_PULSES - float(pulses)) / GRIPPER_OPEN_PULSES, 0.0, 1.0))
            last = self._gripper_read = (closure, stamp_ns, now)
        return last[0], last[1]

    # --- commands -----------------------------------------------------------------------------------
    def send_pose_target(self, pose: Pose) -> None:
        self._require_connected()
        if self.mode == SERVO_MODE:
            with self.streamer.lock:
                self.interpolator.set_target(pose, self._clock())
            return
        previous = self._last_target or pose
        distance_mm = float(np.linalg.norm(pose.position - previous.position)) * 1000.0
        speed = max(self._speed_min, distance_mm / self.options.period_s)
        self._call('set_position_aa', pose_to_mm_aa(pose), speed=speed, mvacc=self._mvacc, is_radian=True,
                   wait=False)
        self._last_target = pose

    def send_gripper(self, closure: float) -> None:
        self._require_connected()
        pulses = float(np.clip(GRIPPER_OPEN_PULSES * (1.0 - float(closure)), 0.0, GRIPPER_OPEN_PULSES))
        self._call('set_gripper_position', pulses, wait=False)

    def hold(self) -> None:
        if not self._connected:
            return
        if self.mode == SERVO_MODE:
            self.streamer.hold(self._clock())
        else:
            self._last_target = None

    def stop(self) -> None:
        """``emergency_stop()`` at once (state 4); streaming pauses until :meth:`clear_stop`.

        :raises BackendError: no link to send it over, or the controller's report still shows
            another state than 4 afterwards.
        """
        self.streamer.pause()
        if self.api is None or not getattr(self.api, 'connected', True):
            self.faults += 1
            self.last_error = f'xarm_sdk backend: no link to the xArm at {self.ip}: emergency_stop() not sent'
            raise BackendError(self.last_error)
        with self._lock:
            self.api.emergency_stop()
        state = getattr(self.api, 'state', STOP_STATE)
        if bool(getattr(getattr(self.api, 'arm', None), 'reported', False)) and state != STOP_STATE:
            self.faults += 1
            self.last_error = f'xarm_sdk backend: state {state} after emergency_stop() (4 expected)'
            raise BackendError(self.last_error)

    def clear_stop(self) -> None:
        self._require_connected()
        self._enable()
        _, pose = self._call('get_position_aa', is_radian=True)
        self._check_tcp(pose, self._read_arm_by_command())
        with self.streamer.lock:  # the measured pose: where the ramp and the speed bound start
            self.interpolator.reset(mm_aa_to_pose(pose), self._clock())
            self.streamer.last_pose = mm_aa_to_pose(pose)
        self.streamer.resume()
