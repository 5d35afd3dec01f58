"""The one interface every robot backend implements (xArm SDK, xarm_ros2, sim, dry-run).

Modelled on LeRobot's ``Robot``: ``connect``/``disconnect`` (also as a context manager), no I/O
in the constructor, and a method per command. Units are the bridge's everywhere: metres and
radians in the robot base frame, the gripper as a closure in [0, 1] (0 open); each backend
converts to its wire units (the SDK's millimetres and 0-850 pulses) at the edge.

Every backend reports the arm and gripper joints it reads (:meth:`RobotBackend.read_state`); the
bridge publishes them on ``/joint_states`` when :attr:`RobotBackend.publishes_joint_states` is
true (with the SDK backend nothing else publishes them).
"""

from __future__ import annotations

import abc
import dataclasses
import enum
import functools
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np

from vt_policy_bridge.actions import Pose
from vt_policy_bridge.errors import BackendError, NotConnectedError

#: The xArm gripper's URDF drive joint: 0 rad open, 0.85 rad closed.
GRIPPER_JOINT = 'drive_joint'
GRIPPER_CLOSED_RAD = 0.85


@dataclasses.dataclass(frozen=True)
class RobotState:
    """One read of the robot.

    :param stamp_ns: when it was read, node clock.
    :param joint_names: arm joints (and the gripper drive joint when known), URDF names.
    :param joint_positions: radians, same order.
    :param gripper_closure: 0 open .. 1 closed, ``None`` when the backend has no gripper reading.
    :param ee_pose: the controller's own end-effector pose if it reports one (base frame).
    :param gripper_stamp_ns: when the gripper joint was read, if that was earlier than ``stamp_ns``
        (a backend that reads the gripper less often than the arm); ``None``: at ``stamp_ns``.
    """

    stamp_ns: int
    joint_names: tuple[str, ...]
    joint_positions: np.ndarray
    gripper_closure: float | None = None
    ee_pose: Pose | None = None
    gripper_stamp_ns: int | None = None

    def positions(self) -> dict[str, float]:
        return dict(zip(self.joint_names, (float(v) for v in self.joint_positions), strict=True))


@dataclasses.dataclass(frozen=True)
class BackendHealth:
    """The backend's survived faults, for the status and diagnostics.

    :param failures: calls that failed so far (counted, never raised into the control loop).
    :param last_error: the latest failure, naming the call or service ('' before the first).
    :param issued: calls sent so far, for a backend whose calls are answered later (service calls);
        0 for one whose calls fail or succeed before they return.
    :param settled: every call up to this number has been answered or given up on: a command is
        known to have gone through once ``settled`` reaches the ``issued`` count read right after it.
    :param gripper_failures: those of ``failures`` that were gripper commands answered with a refusal
        or not in time (the gripper command is then sent again; other failures leave it alone).
    """

    failures: int = 0
    last_error: str = ''
    issued: int = 0
    settled: int = 0
    gripper_failures: int = 0


class _Default(enum.Enum):
    """:attr:`BackendOptions.stream_limit` when none is given (an enum member: it stays itself
    through ``copy.deepcopy`` and pickle, where a bare ``object()`` becomes another object)."""

    SAFETY_LIMITS = 'the safety layer\'s default step limits'


_SAFETY_DEFAULTS: Any = _Default.SAFETY_LIMITS


@dataclasses.dataclass(frozen=True)
class BackendOptions:
    """What every backend may need; each reads the fields it uses.

    :param clock_ns: the node's clock, for :attr:`RobotState.stamp_ns`.
    :param arm_joints: URDF names of the arm joints, in controller order.
    :param period_s: the control period (the SDK backend interpolates over it), seconds.
    :param settings: backend-specific options (``ip``, ``mode``, service names, ...).
    :param kinematics: an :class:`~vt_policy_bridge.kinematics.EeKinematics` (dry-run needs it).
    :param ctx: the node's context (the xarm_ros2 backend creates service clients on it).
    :param initial_joints: starting joint positions of simulated backends, radians.
    :param stream_limit: the speed bound of streamed setpoints; by default the safety layer's default
        step limits over ``period_s`` (a backend built without the bridge, in a script, is bounded
        too); ``None``: unbounded. Backends read :attr:`stream_bound`.
    :raises ValueError: ``period_s`` is not positive.
    """

    clock_ns: Any
    arm_joints: tuple[str, ...]
    period_s: float = 0.1
    settings: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    kinematics: Any = None
    ctx: Any = None
    initial_joints: Mapping[str, float] | None = None
    #: how fast a streamed servo setpoint may move (:class:`~vt_policy_bridge.backends.streaming.StreamLimit`):
    #: the safety layer's step limits over the control period; ``None``: unbounded
    stream_limit: Any = _SAFETY_DEFAULTS

    def __post_init__(self) -> None:
        if not self.period_s > 0:
            raise ValueError(f'BackendOptions.period_s must be positive (the control period, s), got {self.period_s!r}')

    @functools.cached_property
    def stream_bound(self) -> Any:
        """The :class:`~vt_policy_bridge.backends.streaming.StreamLimit` in force (``None``: unbounded):
        ``stream_limit``, or the safety defaults over ``period_s`` (worked out per instance, so that a
        ``dataclasses.replace`` with another period gets its own)."""
        if self.stream_limit is not _SAFETY_DEFAULTS:
            return self.stream_limit
        from vt_policy_bridge.backends.streaming import StreamLimit
        from vt_policy_bridge.safety import SafetyLimits  # imports this module: not at the top

        defaults = SafetyLimits()
        return StreamLimit.from_steps(defaults.max_step_translation_m, defaults.max_step_rotation_rad, self.period_s)


class RobotBackend(abc.ABC):
    """Connect, read the state, send targets, hold, stop."""

    #: the name used by the ``backend`` parameter
    name: ClassVar[str] = ''
    #: whether the bridge should publish what :meth:`read_state` returns on /joint_states
    publishes_joint_states: ClassVar[bool] = True
    #: whether :meth:`send_joint_target` is implemented (DROID-style joint actions)
    supports_joint_targets: ClassVar[bool] = False
    #: whether the gripper joint the robot reports follows :meth:`send_gripper` (xarm_ros2's does not:
    #: the bridge then takes the grasp state from the gripper commands the controller accepted, which
    #: such a backend reports to :attr:`gripper_listener`)
    reports_gripper: ClassVar[bool] = True
    #: whether the bridge retries :meth:`connect` by itself while it fails (it must then be cheap and
    #: non-blocking: xarm_ros2 only looks for its services; the SDK's TCP connect is retried by a start)
    retries_connect: ClassVar[bool] = False

    def __init__(self, options: BackendOptions) -> None:
        self.options = options
        self._connected = False
        #: with ``reports_gripper`` false: called with each closure (0 open .. 1 closed) the controller
        #: accepted, once its answer arrives (a refused command never becomes the grasp state)
        self.gripper_listener: Callable[[float], None] | None = None

    @property
    def connected(self) -> bool:
        return self._connected

    def _require_connected(self) -> None:
        if not self._connected:
            raise NotConnectedError(f'{self.name} backend: not connected (call connect() first)')

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link and make the arm ready for streaming targets."""

    @abc.abstractmethod
    def disconnect(self) -> None:
        """Stop streaming and close the link (idempotent)."""

    @abc.abstractmethod
    def read_state(self) -> RobotState:
        """The arm and gripper joints now (and the controller's EE pose if it has one)."""

    @abc.abstractmethod
    def send_pose_target(self, pose: Pose) -> None:
        """Move the end effector towards ``pose`` (base frame, metres) within one control period."""

    def send_joint_target(self, positions: Mapping[str, float]) -> None:
        """Move the arm joints towards ``positions`` (radians) within one control period."""
        raise BackendError(f'{self.name} backend does not take joint targets')

    @abc.abstractmethod
    def send_gripper(self, closure: float) -> None:
        """Open (0) or close (1) the gripper; values in between for partial closure."""

    @abc.abstractmethod
    def hold(self) -> None:
        """Stay at the current pose: stop moving towards the last target."""

    @abc.abstractmethod
    def stop(self) -> Any:
        """Emergency stop: halt the arm at once; further targets are refused until :meth:`clear_stop`.

        :returns: ``None`` once the stop was executed, or a future whose result is the
            controller's answer (a service response with ``ret``) when that arrives later.
        :raises BackendError: when the stop could not be sent (no link, service unavailable).
        """

    def health(self) -> BackendHealth:
        """Faults the backend survived without raising (failed setpoints, unavailable services)."""
        return BackendHealth()

    def clear_stop(self) -> None:
        """Make the arm ready again after :meth:`stop` (re-enable, re-enter the streaming mode)."""
        self.connect()

    def __enter__(self) -> RobotBackend:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()
