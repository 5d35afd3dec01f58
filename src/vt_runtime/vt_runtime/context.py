"""The node seam: what a Visible Touch node may ask of the middleware, and nothing more.

A node class takes a :class:`NodeContext` in its constructor and never imports rclpy. The same
class then runs under ROS 2 (``vt_runtime.ros_adapter`` wraps an ``rclpy.node.Node``) and in the
deterministic in-process executor (``vt_runtime.executor``) used for replay, tests and the demo.

The method names and argument orders follow rclpy's ``Node`` so that a ROS 2 developer reads a
node without a glossary. Three deliberate differences:

* message and service types are strings (``'sensor_msgs/msg/Image'``); messages a node builds
  are the dataclasses of :func:`vt_msgs_py.typestore.msg_class`, and messages it receives are
  read by attribute only (rclpy objects on ROS, dataclasses off it);
* every publisher and subscription names its QoS (there is no default, as in rclpy);
* time is integer nanoseconds of the node's clock (:meth:`NodeContext.now_ns`): ROS time on the
  robot, the executor's clock in replay.
"""

from __future__ import annotations

import dataclasses
import enum
import threading
from collections.abc import Awaitable, Callable, Generator
from typing import Any, NamedTuple, Protocol, runtime_checkable


class Reliability(enum.Enum):
    """rclpy's ``ReliabilityPolicy`` values we use."""

    RELIABLE = 'reliable'
    BEST_EFFORT = 'best_effort'


class Durability(enum.Enum):
    """rclpy's ``DurabilityPolicy`` values we use (transient-local: late subscribers get the last)."""

    VOLATILE = 'volatile'
    TRANSIENT_LOCAL = 'transient_local'


@dataclasses.dataclass(frozen=True)
class QoS:
    """The QoS policies we set; history is always keep-last ``depth``."""

    reliability: Reliability
    durability: Durability = Durability.VOLATILE
    depth: int = 5


#: Subscriptions to sensor streams: best-effort matches every publisher (rclpy's
#: ``qos_profile_sensor_data`` is best-effort, volatile, keep-last 5).
SENSOR_DATA = QoS(Reliability.BEST_EFFORT, Durability.VOLATILE, 5)
#: Our publications: reliable keep-last 5 matches every subscriber, so remapping an output into
#: an existing node just works.
RELIABLE = QoS(Reliability.RELIABLE, Durability.VOLATILE, 5)
#: ``/robot_description`` and other latched topics.
LATCHED = QoS(Reliability.RELIABLE, Durability.TRANSIENT_LOCAL, 1)


@dataclasses.dataclass(frozen=True)
class ParameterDescriptor:
    """Mirror of ``rcl_interfaces/msg/ParameterDescriptor``: what the middleware enforces.

    :param description: one line shown by ``ros2 param describe``.
    :param read_only: set at start, refused afterwards (e.g. a serial ``port``).
    :param integer_range: inclusive ``(from_value, to_value, step)``; step 0 means any.
    :param floating_point_range: inclusive ``(from_value, to_value, step)``; step 0 means any.
    :param additional_constraints: free text, e.g. the allowed values of an enum.
    :param choices: allowed values of a string parameter (checked by us, listed in
        ``additional_constraints`` on ROS).
    """

    description: str
    read_only: bool = False
    integer_range: tuple[int, int, int] | None = None
    floating_point_range: tuple[float, float, float] | None = None
    additional_constraints: str = ''
    choices: tuple[str, ...] | None = None


class Parameter(NamedTuple):
    """One parameter change handed to an on-set callback (rclpy's ``Parameter``: name, value)."""

    name: str
    value: Any


class SetParametersResult(NamedTuple):
    """What an on-set callback answers (``rcl_interfaces/msg/SetParametersResult``)."""

    successful: bool
    reason: str = ''


class Future:
    """A result that arrives later, awaitable from a service or timer coroutine.

    ``__await__`` yields ``None`` until done, which is exactly what rclpy's ``Task`` expects
    from an awaitable, so the same ``async def`` callback runs under rclpy and in-process.
    Thread-safe: a serial thread may complete a future the executor awaits.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._done = False
        self._result: Any = None
        self._exception: BaseException | None = None
        self._callbacks: list[Callable[[Future], None]] = []

    def done(self) -> bool:
        """True once a result or an exception is set."""
        return self._done

    def result(self) -> Any:
        """The result; raises the stored exception, or ``RuntimeError`` if not done."""
        if not self._done:
            raise RuntimeError('future is not done')
        if self._exception is not None:
            raise self._exception
        return self._result

    def exception(self) -> BaseException | None:
        """The stored exception, or ``None`` (also while not done)."""
        return self._exception

    def set_result(self, result: Any) -> None:
        """Complete with ``result`` and run the done callbacks (a second completion is ignored)."""
        self._finish(result, None)

    def set_exception(self, exception: BaseException) -> None:
        """Complete with ``exception`` (raised by :meth:`result` and by ``await``)."""
        self._finish(None, exception)

    def add_done_callback(self, callback: Callable[[Future], None]) -> None:
        """Call ``callback(self)`` on completion, on the completing thread (at once if already done)."""
        with self._lock:
            if not self._done:
                self._callbacks.append(callback)
                return
        callback(self)

    def _finish(self, result: Any, exception: BaseException | None) -> None:
        with self._lock:
            if self._done:
                return
            self._result, self._exception, self._done = result, exception, True
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(self)

    def __await__(self) -> Generator[None, None, Any]:
        while not self._done:
            yield None
        return self.result()


@runtime_checkable
class Logger(Protocol):
    """rclpy's ``RcutilsLogger`` subset: ``throttle_duration_sec`` and ``once`` as keywords."""

    def debug(self, message: str, **kwargs: Any) -> bool: ...
    def info(self, message: str, **kwargs: Any) -> bool: ...
    def warning(self, message: str, **kwargs: Any) -> bool: ...
    def error(self, message: str, **kwargs: Any) -> bool: ...


class Publisher(Protocol):
    """What ``create_publisher`` returns (rclpy's ``Publisher`` subset)."""

    topic_name: str

    def publish(self, msg: Any) -> None:
        """Send ``msg``; safe to call from any thread."""

    def get_subscription_count(self) -> int:
        """How many subscriptions match this publisher now."""


class Subscription(Protocol):
    """What ``create_subscription`` returns; keep it referenced for as long as it should receive."""

    topic_name: str


class Timer(Protocol):
    """What ``create_timer`` returns."""

    def cancel(self) -> None:
        """Stop calling the callback (idempotent)."""


class Service(Protocol):
    """What ``create_service`` returns."""

    srv_name: str


class Client(Protocol):
    """What ``create_client`` returns (rclpy's ``Client`` subset)."""

    srv_name: str

    def call_async(self, request: Any) -> Future:
        """Send ``request``; the future completes with the response (or fails if there is no server)."""

    def service_is_ready(self) -> bool:
        """True when a server for this service exists now."""

    def remove_pending_request(self, future: Future) -> None:
        """Stop waiting for ``future``'s answer (rclpy's own call): an answer that still comes is
        dropped and its done callbacks never run.

        A caller that gives up on an unanswered call must say so: rclpy keeps every pending future
        until its answer arrives, so a server that takes requests and never answers would otherwise
        grow the client's table by every call given up on.
        """


#: A service callback gets (request, response) and returns the response, directly or from an
#: ``async def`` (so it can ``await`` a :class:`Future` before answering).
ServiceCallback = Callable[[Any, Any], Any | Awaitable[Any]]


class NodeContext(Protocol):
    """Everything a node may use. Implemented by the rclpy adapter and the in-process executor."""

    @property
    def name(self) -> str:
        """The node's name (after ``__node`` remapping)."""

    @property
    def namespace(self) -> str:
        """The node's namespace, absolute (``'/'`` at the root)."""

    def get_logger(self) -> Logger:
        """The node's logger (named after the node; ``throttle_duration_sec``/``once`` supported)."""

    def now_ns(self) -> int:
        """Current time of the node's clock, integer nanoseconds (thread-safe)."""

    def declare_parameter(self, name: str, value: Any, descriptor: ParameterDescriptor) -> Any:
        """Declare ``name`` with default ``value``; return the value in force (override or default)."""

    def get_parameter(self, name: str) -> Any:
        """The current value of a declared parameter."""

    def add_on_set_parameters_callback(
        self, callback: Callable[[list[Parameter]], SetParametersResult]
    ) -> None:
        """Validate (and apply) runtime changes; the callback must accept names it does not know."""

    def resolve_topic_name(self, topic: str) -> str:
        """The fully qualified name after namespace and remapping (``ros2 topic list`` form)."""

    def create_publisher(self, msg_type: str, topic: str, qos: QoS) -> Publisher:
        """Publish ``msg_type`` (``'sensor_msgs/msg/Image'``) on ``topic`` (resolved like a ROS name).

        No default QoS, as in rclpy: callers choose (our publications: :data:`RELIABLE`).
        """

    def create_subscription(
        self, msg_type: str, topic: str, callback: Callable[[Any], None], qos: QoS, *, raw: bool = False
    ) -> Subscription:
        """Call ``callback(msg)`` on the executor thread for each message (sensor streams: :data:`SENSOR_DATA`).

        :param raw: hand the callback the serialized CDR ``bytes`` instead of a message, as rclpy's
            ``raw=True`` does: a recorder writes them unchanged and never pays for a decode.
        """

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        """Topics seen in the graph now, each with its types (``'sensor_msgs/msg/Image'``), sorted.

        As rclpy's ``Node.get_topic_names_and_types()``: discovery for tools (a recorder) that
        subscribe to whatever appears.
        """

    def publishers_qos(self, topic: str) -> list[QoS]:
        """The QoS each publisher of ``topic`` offers now (rclpy's ``get_publishers_info_by_topic``).

        For tools that must match whatever publishes (a recorder subscribes reliable only when
        every publisher is reliable, as ``ros2 bag record`` does); depth is the publisher's.
        """

    def create_service(self, srv_type: str, srv_name: str, callback: ServiceCallback) -> Service:
        """Serve ``srv_type`` (``'std_srvs/srv/Trigger'``); ``callback(request, response)`` may be ``async``."""

    def create_client(self, srv_type: str, srv_name: str) -> Client:
        """A client of ``srv_name`` (resolved like a ROS name)."""

    def create_timer(self, period_s: float, callback: Callable[[], Any]) -> Timer:
        """Call ``callback`` every ``period_s`` seconds of the node's clock (may be ``async``)."""

    def call_soon_threadsafe(self, callback: Callable[[], Any]) -> None:
        """Run ``callback`` on the node's executor thread as soon as possible (from any thread)."""

    def request_shutdown(self, reason: str = '') -> None:
        """End the whole run: a node that judges an episode, or a tool node, says when it is over.

        In-process the executor stops spinning (``vt-graph run`` returns with ``ended_by``); under
        ROS the node's rclpy context is shut down, so ``spin_node`` returns and the process ends
        (pair it with ``on_exit`` shutdown in a launch file to end the whole launch).
        """
