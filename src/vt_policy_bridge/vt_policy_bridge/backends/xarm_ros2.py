"""xarm_ros2 backend: the xArm through the ``xarm_api`` driver's services.

Pose targets go to ``<ns>/set_servo_cartesian_aa`` (axis-angle, default) or
``<ns>/set_servo_cartesian`` (roll-pitch-yaw), both ``xarm_msgs/srv/MoveCartesian`` with the
pose in millimetres and radians; the gripper to ``<ns>/set_gripper_position``
(``xarm_msgs/srv/GripperMove``, 0 closed .. 850 open). Servo mode executes only the latest
setpoint, so, as with the SDK backend, targets are interpolated and the service is called at
``servo_rate_hz`` from a timer on the node's context; a call still pending when the next one is
due is not stacked (counted as ``skipped``). A call unanswered in its time (:data:`ANSWER_TIMEOUT_S` for a
setpoint, longer for the gripper and the setup calls) is given up on and counted as a failure (a late
answer is still taken for :data:`LATE_ANSWER_WINDOW_S`, then the call is dropped from its client); after
any stall the stream catches up from the last setpoint it sent, at the targets' own speed and never
faster than the safety step limits allow (``stream_limit``). ``connect()`` puts the arm in mode 1 / state 0 via
``set_mode``/``set_state`` (and ``motion_enable``), and fails (:class:`BackendError` naming them, so
the status shows it) when any of these services is missing: the arm would otherwise stay out of
servo mode while the bridge "connected"; ``stop()`` sends ``set_state(4)``.

The driver publishes the joint states itself (``/xarm/joint_states``, arm and gripper in separate
messages), so this backend reads them from a subscription and the bridge does not republish.
Launch it with ``report_type:=dev``: the arm joints then come at 100 Hz; with the launch default
(``normal``) at 5 Hz, a 200 ms period against the schema's 200 ms age limit (the bridge warns).
The gripper's ``drive_joint`` comes from a start-up thread every 500 ms, always the position read
at start-up, and ``set_gripper_position`` publishes none (only the ``xarm_gripper/gripper_action``
action does, which a :class:`~vt_runtime.context.NodeContext` cannot call): the bridge therefore
takes the grasp state from its own last gripper command (:attr:`reports_gripper` false).

xarm_ros2 creates ``set_servo_cartesian*`` and ``set_gripper_position`` only when enabled in its
``xarm_api/config/xarm_user_params.yaml`` (see this package's README).

Settings: ``namespace`` (``/xarm``), ``rotation`` (``axis_angle`` | ``rpy``), ``servo_rate_hz``
(100), ``joint_states_topic`` (``/xarm/joint_states``).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from vt_msgs_py.convert import stamp_to_ns
from vt_msgs_py.typestore import new_message, register_service
from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends.base import (
    GRIPPER_CLOSED_RAD,
    GRIPPER_JOINT,
    BackendHealth,
    BackendOptions,
    RobotBackend,
    RobotState,
)
from vt_policy_bridge.backends.streaming import PoseInterpolator, limited, pose_to_mm_aa
from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.failure_log import FailureStreak
from vt_policy_bridge.rotations import matrix_to_rpy

_LOG = logging.getLogger('vt.policy.xarm_ros2')

#: a servo setpoint unanswered this long is given up on and counted as a failure (a lost answer must
#: neither stall the stream for good nor keep every later command unconfirmed), seconds
ANSWER_TIMEOUT_S = 0.5
#: the other calls' give-up times, seconds: xarm_ros2 answers ``set_gripper_position`` only after the
#: SDK has waited for the arm to stop (about 0.5 s even when it stands still; longer while it moves),
#: and within the request's own 10 s timeout; set_mode/set_state/motion_enable talk to the controller
GRIPPER_ANSWER_TIMEOUT_S = 12.0
SETUP_ANSWER_TIMEOUT_S = 2.0
#: a call given up on is still listened to this long (a late ``ret 0`` of the gripper still becomes
#: the grasp state), then dropped from the client (``remove_pending_request``): rclpy keeps a pending
#: future until its answer, so a driver that takes calls and never answers would otherwise grow the
#: client's table by two calls a second for as long as the bridge runs, seconds
LATE_ANSWER_WINDOW_S = 10.0
#: the stream counts as stalled when no setpoint went out for this many servo periods
STALL_PERIODS = 2.5

#: xarm_msgs service definitions (fields and defaults as in xarm_ros2's .srv files, comments dropped).
XARM_SERVICES: dict[str, tuple[str, str]] = {
    'xarm_msgs/srv/MoveCartesian': (
        'float32[] pose\nfloat32 speed 0\nfloat32 acc 0\nfloat32 mvtime 0\nbool wait false\n'
        'float32 timeout -1\nfloat32 radius -1\nbool is_tool_coord false\nbool relative false\n'
        'uint8 motion_type 0\n', 'int16 ret\nstring message\n'),
    'xarm_msgs/srv/GripperMove': ('float32 pos\nbool wait false\nfloat32 timeout 10\n', 'int16 ret\nstring message\n'),
    'xarm_msgs/srv/SetInt16': ('int16 data\n', 'int16 ret\nstring message\n'),
    'xarm_msgs/srv/SetInt16ById': ('int16 id\nint16 data\n', 'int16 ret\nstring message\n'),
    'xarm_msgs/srv/Call': ('', 'int32 ret\nstring message\n'),
}


def register_xarm_services() -> None:
    """Make the xarm_msgs services known to the typestore (in-process runs and recordings)."""
    for srvtype, (request, response) in XARM_SERVICES.items():
        register_service(srvtype, request, response)


@dataclasses.dataclass(frozen=True)
class _Call:
    """A service call waiting for its answer."""

    due_s: float  # when it is given up on (the backend's clock)
    timeout_s: float
    client: Any
    future: Any


class XArmRos2Backend(RobotBackend):
    """The xArm via xarm_ros2's ``xarm_api`` services on the node's context."""

    name = 'xarm_ros2'
    publishes_joint_states = False
    retries_connect = True  # connect() only looks for the services: cheap until discovery has found them
    reports_gripper = False  # drive_joint: the start-up reading every 500 ms, never a service call's result

    def __init__(self, options: BackendOptions) -> None:
        super().__init__(options)
        if options.ctx is None:
            raise BackendError('xarm_ros2 backend: needs the node context (it calls ROS services)')
        register_xarm_services()
        settings = options.settings
        ns = '/' + str(settings.get('namespace', '/xarm')).strip('/')
        self.rotation = str(settings.get('rotation', 'axis_angle'))
        if self.rotation not in ('axis_angle', 'rpy'):
            raise BackendError(f'xarm_ros2 backend: rotation {self.rotation!r} is not axis_angle or rpy')
        self.rate_hz = float(settings.get('servo_rate_hz', 100.0))
        ctx = options.ctx
        pose_srv = 'set_servo_cartesian_aa' if self.rotation == 'axis_angle' else 'set_servo_cartesian'
        self._pose_client = ctx.create_client('xarm_msgs/srv/MoveCartesian', f'{ns}/{pose_srv}')
        self._gripper_client = ctx.create_client('xarm_msgs/srv/GripperMove', f'{ns}/set_gripper_position')
        self._mode_client = ctx.create_client('xarm_msgs/srv/SetInt16', f'{ns}/set_mode')
        self._state_client = ctx.create_client('xarm_msgs/srv/SetInt16', f'{ns}/set_state')
        self._enable_client = ctx.create_client('xarm_msgs/srv/SetInt16ById', f'{ns}/motion_enable')
        self._joint_topic = str(settings.get('joint_states_topic', f'{ns}/joint_states'))
        self._joints: dict[str, tuple[float, int]] = {}
        self._subscription = None
        self._timer = None
        self.interpolator = PoseInterpolator(options.period_s)
        self._pending: Any = None
        self._pending_number = 0  # the call number of _pending
        self._stopped = False
        self.calls = 0
        self.answered = 0  # calls whose answer (or failure) has arrived
        self._unanswered: dict[int, _Call] = {}  # call number -> the call, until answered or given up on
        self._abandoned: dict[int, _Call] = {}  # given up on, still listened to for LATE_ANSWER_WINDOW_S
        self.forgotten = 0  # calls given up on and then dropped from their client, never answered
        self._unavailable: dict[str, int] = {}  # service -> calls failed since it was last available
        self._streaks: dict[str, FailureStreak] = {}  # service -> its refused or unanswered calls in a row
        self._setup_missing: tuple[str, ...] = ()  # setup services missing at the last connect attempt
        self._last_sent: tuple[Pose, float] | None = None  # the last setpoint streamed, and when (s)
        self.skipped = 0
        self.failures = 0
        self.gripper_failures = 0
        self.last_error = ''

    # --- service plumbing -------------------------------------------------------------------------
    def _now_s(self) -> float:
        return self.options.clock_ns() / 1e9

    def _call(self, client: Any, srvtype: str, on_done: Callable[[Any, bool], None] | None = None,
              timeout_s: float = SETUP_ANSWER_TIMEOUT_S, **fields: Any) -> Any:
        """Send a service request (counted); ``on_done(future, accepted)`` once its answer arrives, also
        after it was given up on (``timeout_s`` without an answer: counted as a failure then)."""
        name = client.srv_name
        if not client.service_is_ready():
            self.failures += 1
            self.last_error = f'{name} is not available (the driver not running, or not enabled in xarm_user_params.yaml?)'
            refused = self._unavailable.get(name, 0)
            if not refused:  # logged when it goes away, not at every servo tick while it stays away
                _LOG.warning('%s; failing every call to it until it is back', self.last_error)
            self._unavailable[name] = refused + 1
            return None
        refused = self._unavailable.pop(name, 0)
        if refused:
            _LOG.info('%s is available again (%d call(s) failed while it was not)', name, refused)
        future = client.call_async(new_message(f'{srvtype}_Request', **fields))
        self.calls += 1
        number = self.calls
        self._unanswered[number] = _Call(self._now_s() + timeout_s, timeout_s, client, future)

        def check(done: Any) -> None:
            if self._unanswered.pop(number, None) is not None:
                late = False
            elif self._abandoned.pop(number, None) is not None:
                late = True  # given up on: already counted as a failure
            else:  # dropped from the client (an answer rclpy had already taken when it was): nobody waits
                return
            self.answered += 1
            error = done.exception()
            ret = getattr(done.result(), 'ret', 0) if error is None else None
            if error is not None or ret != 0:
                self.failures += 0 if late else 1
                self.gripper_failures += int(not late and client is self._gripper_client)
                kind = type(error).__name__ if error is not None else f'ret {ret}'
                self.last_error = f'{name}: ' + (str(error) if error is not None else kind)
                self._streak(name).failed(self._now_s(), self.last_error + (' (after it was given up on)' if late else ''),
                                          kind)
            elif not late:
                self._streak(name).succeeded(self._now_s())
            if on_done is not None:
                on_done(done, error is None and ret == 0)

        future.add_done_callback(check)
        return future

    def _streak(self, service: str) -> FailureStreak:
        """The failures of ``service`` in a row: logged at their start and then once a second, not at
        the servo rate (an arm in an error state refuses every setpoint)."""
        streak = self._streaks.get(service)
        if streak is None:
            streak = self._streaks[service] = FailureStreak(_LOG, service)
        return streak

    def _on_joint_state(self, msg: Any) -> None:
        stamp = stamp_to_ns(msg.header.stamp) or int(self.options.clock_ns())
        for name, value in zip(msg.name, np.asarray(msg.position, dtype=np.float64), strict=False):
            if np.isfinite(value):
                self._joints[name] = (float(value), stamp)

    def _setup_calls(self) -> None:
        """motion_enable, set_mode(1), set_state(0); none is sent unless all three services are there.

        :raises BackendError: naming the services that are not available (the driver not running,
            another namespace; xarm_ros2 enables all three by default).
        """
        clients = (self._enable_client, self._mode_client, self._state_client)
        missing = [c.srv_name for c in clients if not c.service_is_ready()]
        if missing:
            # counted once while the same services stay missing: the bridge retries every 2 s, and
            # the count (diagnostics' backend_failures) would otherwise grow for as long as it waits
            self.failures += len(set(missing) - set(self._setup_missing))
            self._setup_missing = tuple(missing)
            self.last_error = (f'xarm_ros2 backend: cannot put the arm in servo mode, {", ".join(missing)} '
                               f'{"is" if len(missing) == 1 else "are"} not available (is the xarm_ros2 driver '
                               'running in this namespace?)')
            raise BackendError(self.last_error)
        self._setup_missing = ()
        self._call(self._enable_client, 'xarm_msgs/srv/SetInt16ById', id=8, data=1)
        self._call(self._mode_client, 'xarm_msgs/srv/SetInt16', data=1)
        self._call(self._state_client, 'xarm_msgs/srv/SetInt16', data=0)

    # --- lifecycle ---------------------------------------------------------------------------------
    def connect(self) -> None:
        if self._connected:
            return
        from vt_runtime.context import SENSOR_DATA

        ctx = self.options.ctx
        if self._subscription is None:  # connect() is retried after a failure
            self._subscription = ctx.create_subscription('sensor_msgs/msg/JointState', self._joint_topic,
                                                         self._on_joint_state, SENSOR_DATA)
        self._setup_calls()
        self._timer = ctx.create_timer(1.0 / self.rate_hz, self._stream_once)
        self._connected = True
        self._stopped = False

    def disconnect(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        self._connected = False
        for streak in self._streaks.values():
            streak.close()

    def read_state(self) -> RobotState:
        self._require_connected()
        missing = [n for n in self.options.arm_joints if n not in self._joints]
        if missing:
            raise BackendError(f'xarm_ros2 backend: no {self._joint_topic} for {", ".join(missing)} yet')
        names = list(self.options.arm_joints)
        closure = None
        if GRIPPER_JOINT in self._joints:
            names.append(GRIPPER_JOINT)
            closure = float(np.clip(self._joints[GRIPPER_JOINT][0] / GRIPPER_CLOSED_RAD, 0.0, 1.0))
        stamp = min(self._joints[n][1] for n in names)
        return RobotState(stamp, tuple(names), np.array([self._joints[n][0] for n in names]), closure)

    # --- commands ----------------------------------------------------------------------------------
    def _pose_values(self, pose: Pose) -> list[float]:
        if self.rotation == 'axis_angle':
            return pose_to_mm_aa(pose)
        return [*(float(v) for v in pose.position * 1000.0), *(float(v) for v in matrix_to_rpy(pose.rotation))]

    def _expire(self) -> None:
        """Give up on calls unanswered in their time: each is a failure (counted, named). Calls given
        up on :data:`LATE_ANSWER_WINDOW_S` ago are dropped from their client."""
        if not self._unanswered and not self._abandoned:
            return
        now = self._now_s()
        for number, call in list(self._unanswered.items()):
            if now >= call.due_s:
                del self._unanswered[number]
                self._abandoned[number] = call
                self.failures += 1
                self.gripper_failures += int(call.client is self._gripper_client)
                self.last_error = f'{call.client.srv_name}: no answer within {call.timeout_s:g} s'
                self._streak(call.client.srv_name).failed(now, self.last_error, 'no answer')
        for number, call in list(self._abandoned.items()):
            if now >= call.due_s + LATE_ANSWER_WINDOW_S:
                del self._abandoned[number]
                call.client.remove_pending_request(call.future)
                self.forgotten += 1

    def _stream_once(self) -> None:
        self._expire()
        if self._stopped or not self.interpolator.ready:
            return
        if self._pending is not None and not self._pending.done() and self._pending_number in self._unanswered:
            self.skipped += 1
            return
        now = self._now_s()
        if self._last_sent is not None and now - self._last_sent[1] > STALL_PERIODS / self.rate_hz:
            # stalled (a slow or given-up answer): catch up from the last setpoint sent, at the speed
            # the targets asked for, instead of jumping to where the ramp got to meanwhile
            self.interpolator.ramp_from(self._last_sent[0], now, now - self._last_sent[1])
        pose = self.interpolator.setpoint(now)
        if self._last_sent is not None:  # never further from the last setpoint than the safety limits' speed
            pose = limited(self._last_sent[0], pose, 1.0 / self.rate_hz, self.options.stream_bound)
        self._pending = self._call(self._pose_client, 'xarm_msgs/srv/MoveCartesian', None, ANSWER_TIMEOUT_S,
                                   pose=np.asarray(self._pose_values(pose), dtype=np.float32), timeout=-1.0, radius=-1.0)
        self._pending_number = self.calls
        self._last_sent = (pose, now)

    def send_pose_target(self, pose: Pose) -> None:
        self._require_connected()
        if self._stopped:
            raise BackendError('xarm_ros2 backend: target refused, the arm is stopped (clear_stop() first)')
        now = self._now_s()
        if not self.interpolator.ready:
            self.interpolator.reset(self._measured_pose() or pose, now)
        self.interpolator.set_target(pose, now)

    def _measured_pose(self) -> Pose | None:
        """FK of the latest joint states: where the ramp to the first target starts."""
        kinematics = self.options.kinematics
        if kinematics is None or any(n not in self._joints for n in self.options.arm_joints):
            return None
        return Pose.from_matrix(kinematics.pose({n: v for n, (v, _) in self._joints.items()}))

    def send_gripper(self, closure: float) -> None:
        """``set_gripper_position``; raises when the service is missing. The closure becomes the grasp
        state (:attr:`gripper_listener`) only once the driver answers ``ret 0``; a refusal is counted
        in :meth:`health` (the safety layer then re-sends it, and aborts when it keeps failing)."""
        self._require_connected()
        closure = float(closure)
        pulses = float(np.clip(850.0 * (1.0 - closure), 0.0, 850.0))

        def accepted(_: Any, ok: bool) -> None:
            if ok and self.gripper_listener is not None:
                self.gripper_listener(closure)

        if self._call(self._gripper_client, 'xarm_msgs/srv/GripperMove', accepted, GRIPPER_ANSWER_TIMEOUT_S,
                      pos=pulses, wait=False, timeout=10.0) is None:
            raise BackendError(f'xarm_ros2 backend: {self.last_error}')

    def hold(self) -> None:
        """Stand still where the arm was last sent (the ramp is ahead of it while a setpoint is stalled)."""
        if self._last_sent is not None and self.interpolator.ready:
            self.interpolator.reset(self._last_sent[0], self._now_s())
        else:
            self.interpolator.hold(self._now_s())

    def stop(self) -> Any:
        """``set_state(4)``; returns its future (the driver's ``ret``), raises when it cannot be sent."""
        self._stopped = True
        future = self._call(self._state_client, 'xarm_msgs/srv/SetInt16', data=4)
        if future is None:
            raise BackendError(f'xarm_ros2 backend: {self.last_error}')
        return future

    def health(self) -> BackendHealth:
        self._expire()
        settled = min(self._unanswered) - 1 if self._unanswered else self.calls
        return BackendHealth(self.failures, self.last_error, issued=self.calls, settled=settled,
                             gripper_failures=self.gripper_failures)

    def clear_stop(self) -> None:
        """Re-enable (the setup calls); :raises BackendError: when their services are missing."""
        self._setup_calls()
        self._stopped = False
        self.interpolator = PoseInterpolator(self.options.period_s)
        self._last_sent = None  # the arm may have been moved by hand meanwhile: start from the measured pose
