"""The rclpy adapter: a :class:`~vt_runtime.context.NodeContext` on top of an ``rclpy.node.Node``.

Written against ROS 2 Jazzy's rclpy (``rclpy/rclpy/node.py``, ``qos.py``, ``parameter.py``,
``executors.py``, ``utilities.py``; rosidl_generator_py's message classes) and kept thin:

* types come from strings (``'sensor_msgs/msg/Image'`` -> ``sensor_msgs.msg.Image``), and
  messages a node publishes (typestore dataclasses) are converted to the rclpy class by
  :mod:`vt_runtime.rclpy_messages`; messages received are handed to the node as they are;
* QoS: SENSOR_DATA / RELIABLE / LATCHED map onto ``QoSProfile`` (keep-last ``depth``);
* parameters are declared with an ``rcl_interfaces/ParameterDescriptor`` (rclpy itself then
  refuses read-only and out-of-range sets); ``choices`` are enforced by an on-set callback;
* callbacks: every entity the adapter creates (subscriptions, services, clients, timers, the
  guard condition of ``call_soon_threadsafe``) is in one ``ReentrantCallbackGroup`` per node.
  rclpy holds an entity's group until its callback returns, a coroutine's until it finishes
  (``executors.py`` ``_make_handler``), so in the node's default, mutually exclusive group an
  async service awaiting a future (the driver's ``/vt/zero`` waits for the reader thread) would
  keep the guard condition, the timer and the client response that complete it from ever
  running. Under the default ``SingleThreadedExecutor`` callbacks still run one at a time, and
  coroutines interleave at their awaits, as in the in-process executor; a node that asks for
  the ``MultiThreadedExecutor`` gets its callbacks concurrently and must be thread-safe;
* a failing callback is counted and logged instead of ending ``spin`` (the first failure of each
  callback with its traceback, then throttled per callback: :mod:`vt_runtime.callback_failures`)
  — the same contract as the in-process executor, so a replayed graph and the robot graph
  behave alike.

This is the only module that imports rclpy. It is exercised here only against a test double
of rclpy's API (``test/rclpy_double``), never against a live ROS graph.
"""

from __future__ import annotations

import array
import collections
import inspect
import sys
import traceback
from collections.abc import Callable
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, SetParametersResult
from rcl_interfaces.msg import ParameterDescriptor as RclParameterDescriptor
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from vt_msgs_py.errors import ConfigError, VtError
from vt_runtime.callback_failures import CallbackFailures
from vt_runtime.context import (
    Durability,
    Parameter,
    ParameterDescriptor,
    QoS,
    Reliability,
)
from vt_runtime.context import SetParametersResult as VtSetParametersResult
from vt_runtime.rclpy_messages import import_type, to_rclpy


def to_qos_profile(qos: QoS) -> QoSProfile:
    """Our QoS (reliability, durability, keep-last depth) as an rclpy ``QoSProfile``."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if qos.reliability is Reliability.RELIABLE
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if qos.durability is Durability.TRANSIENT_LOCAL
        else DurabilityPolicy.VOLATILE,
    )


def from_qos_profile(profile: QoSProfile) -> QoS:
    """An rclpy ``QoSProfile`` (e.g. a discovered publisher's) as our QoS."""
    return QoS(Reliability.RELIABLE if profile.reliability == ReliabilityPolicy.RELIABLE else Reliability.BEST_EFFORT,
               Durability.TRANSIENT_LOCAL if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
               else Durability.VOLATILE, max(int(profile.depth), 1))


def to_parameter_descriptor(descriptor: ParameterDescriptor, value: Any) -> RclParameterDescriptor:
    """``rcl_interfaces/msg/ParameterDescriptor`` for a declaration.

    An empty-list default gets ``dynamic_typing``: rclpy would type ``[]`` as BYTE_ARRAY
    (``parameter.py`` ``from_parameter_value``) and then refuse every real override.
    """
    rcl = RclParameterDescriptor(
        description=descriptor.description,
        additional_constraints=descriptor.additional_constraints,
        read_only=descriptor.read_only,
        dynamic_typing=isinstance(value, (list, tuple)) and len(value) == 0,
    )
    if descriptor.integer_range is not None:
        low, high, step = descriptor.integer_range
        rcl.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=int(step))]
    if descriptor.floating_point_range is not None:
        low, high, step = descriptor.floating_point_range
        rcl.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high),
                                                       step=float(step))]
    return rcl


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (array.array, tuple)) else value


class _Publisher:
    def __init__(self, publisher: Any, cls: type) -> None:
        self._publisher, self._cls = publisher, cls

    @property
    def topic_name(self) -> str:
        return self._publisher.topic_name

    def publish(self, msg: Any) -> None:
        self._publisher.publish(to_rclpy(msg, self._cls))

    def get_subscription_count(self) -> int:
        return self._publisher.get_subscription_count()


class _Client:
    def __init__(self, client: Any, srv_cls: Any) -> None:
        self._client, self._srv_cls = client, srv_cls

    @property
    def srv_name(self) -> str:
        return self._client.srv_name

    def call_async(self, request: Any) -> Any:
        return self._client.call_async(to_rclpy(request, self._srv_cls.Request))

    def service_is_ready(self) -> bool:
        return self._client.service_is_ready()

    def remove_pending_request(self, future: Any) -> None:
        self._client.remove_pending_request(future)


class RclpyContext:
    """:class:`~vt_runtime.context.NodeContext` for one ``rclpy.node.Node``.

    :param node: the rclpy node; this context creates its entities on it.
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._choices: dict[str, tuple[str, ...]] = {}
        self._queue: collections.deque[Callable[[], Any]] = collections.deque()
        #: every entity's group (module docstring: an async callback must not block the others)
        self._group = ReentrantCallbackGroup()
        self._guard = node.create_guard_condition(self._drain, callback_group=self._group)
        #: every callback failure, counted; the first few kept whole
        self.callback_errors = CallbackFailures()
        node.add_on_set_parameters_callback(self._check_choices)

    # --- identity, clock, logger ---------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._node.get_name()

    @property
    def namespace(self) -> str:
        return self._node.get_namespace()

    @property
    def node(self) -> Node:
        return self._node

    def get_logger(self) -> Any:
        return self._node.get_logger()

    def now_ns(self) -> int:
        return self._node.get_clock().now().nanoseconds

    def resolve_topic_name(self, topic: str) -> str:
        return self._node.resolve_topic_name(topic)

    # --- parameters ----------------------------------------------------------------------------
    def declare_parameter(self, name: str, value: Any, descriptor: ParameterDescriptor) -> Any:
        try:
            parameter = self._node.declare_parameter(name, value, to_parameter_descriptor(descriptor, value))
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ConfigError(f'node {self.name!r} parameters', name, str(exc.args[0] if exc.args else exc)) from None
        chosen = _plain(parameter.value)
        if descriptor.choices:
            self._choices[name] = tuple(descriptor.choices)
            if chosen not in descriptor.choices:
                raise ConfigError(f'node {self.name!r} parameters', name,
                                  f'{chosen!r} is not one of {", ".join(descriptor.choices)}')
        return chosen

    def get_parameter(self, name: str) -> Any:
        return _plain(self._node.get_parameter(name).value)

    def add_on_set_parameters_callback(
        self, callback: Callable[[list[Parameter]], VtSetParametersResult]
    ) -> None:
        def wrapped(parameters: list[Any]) -> SetParametersResult:
            result = callback([Parameter(p.name, _plain(p.value)) for p in parameters])
            return SetParametersResult(successful=bool(result.successful), reason=str(result.reason))
        self._node.add_on_set_parameters_callback(wrapped)
        # rclpy runs the newest callback first; keep the choices check in front so a node's
        # callback never sees (and applies) a value that is then refused
        self._node.remove_on_set_parameters_callback(self._check_choices)
        self._node.add_on_set_parameters_callback(self._check_choices)

    def _check_choices(self, parameters: list[Any]) -> SetParametersResult:
        for parameter in parameters:
            allowed = self._choices.get(parameter.name)
            if allowed is not None and parameter.value not in allowed:
                return SetParametersResult(successful=False,
                                           reason=f'{parameter.name}: {parameter.value!r} is not one of '
                                                  f'{", ".join(allowed)}')
        return SetParametersResult(successful=True)

    # --- callbacks: failures are logged and counted, not fatal ---------------------------------
    def _guarded(self, label: str, callback: Callable[..., Any]) -> Callable[..., Any]:
        if inspect.iscoroutinefunction(callback):
            async def run_async(*args: Any) -> Any:
                try:
                    return await callback(*args)
                except Exception as exc:  # noqa: BLE001 - one failing callback must not end spin (module docstring)
                    self._record(label, exc)
                    return args[-1] if label.startswith('service') else None
            return run_async

        def run(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - one failing callback must not end spin (module docstring)
                self._record(label, exc)
                return args[-1] if label.startswith('service') else None
        return run

    def _record(self, label: str, exc: BaseException) -> None:
        # throttled here, per callback: rclpy's throttle_duration_sec is per call site, so one
        # failing callback would hide every other one's failures
        line = self.callback_errors.add(label, exc)
        if line is not None:
            text = line.text
            if line.first:
                text += '\n' + ''.join(traceback.format_exception(exc)).rstrip()
            self._node.get_logger().error(text)

    # --- topics ----------------------------------------------------------------------------------
    def create_publisher(self, msg_type: str, topic: str, qos: QoS) -> _Publisher:
        cls = import_type(msg_type)
        return _Publisher(self._node.create_publisher(cls, topic, to_qos_profile(qos)), cls)

    def create_subscription(self, msg_type: str, topic: str, callback: Callable[[Any], None], qos: QoS, *,
                            raw: bool = False) -> Any:
        return self._node.create_subscription(import_type(msg_type), topic,
                                              self._guarded(f'subscription {topic}', callback), to_qos_profile(qos),
                                              callback_group=self._group, raw=raw)

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        return [(name, list(types)) for name, types in self._node.get_topic_names_and_types()]

    def publishers_qos(self, topic: str) -> list[QoS]:
        return [from_qos_profile(info.qos_profile) for info in self._node.get_publishers_info_by_topic(topic)]

    # --- services ------------------------------------------------------------------------------
    def create_service(self, srv_type: str, srv_name: str, callback: Callable[[Any, Any], Any]) -> Any:
        srv_cls = import_type(srv_type)
        response_cls = srv_cls.Response
        guarded = self._guarded(f'service {srv_name}', callback)
        if inspect.iscoroutinefunction(guarded):
            async def handle_async(request: Any, response: Any) -> Any:
                return to_rclpy(await guarded(request, response), response_cls)
            return self._node.create_service(srv_cls, srv_name, handle_async, callback_group=self._group)

        def handle(request: Any, response: Any) -> Any:
            return to_rclpy(guarded(request, response), response_cls)
        return self._node.create_service(srv_cls, srv_name, handle, callback_group=self._group)

    def create_client(self, srv_type: str, srv_name: str) -> _Client:
        srv_cls = import_type(srv_type)
        return _Client(self._node.create_client(srv_cls, srv_name, callback_group=self._group), srv_cls)

    # --- timers, threads -----------------------------------------------------------------------
    def create_timer(self, period_s: float, callback: Callable[[], Any]) -> Any:
        if not period_s > 0:
            raise ConfigError(f'node {self.name!r}', 'timer period', f'{period_s!r} s is not positive')
        return self._node.create_timer(period_s, self._guarded('timer', callback), callback_group=self._group)

    def request_shutdown(self, reason: str = '') -> None:
        """Shut the node's rclpy context down (``Node.context.try_shutdown()``): ``spin_node`` returns."""
        self._node.get_logger().info(f'requests shutdown: {reason}' if reason else 'requests shutdown')
        self._node.context.try_shutdown()

    def call_soon_threadsafe(self, callback: Callable[[], Any]) -> None:
        """Queue ``callback`` and trigger the guard condition; it runs on the spinning thread."""
        self._queue.append(callback)
        self._guard.trigger()

    def _drain(self) -> None:
        while self._queue:
            callback = self._queue.popleft()
            if inspect.iscoroutinefunction(callback):
                # rclpy Executor.create_task(callback) runs a coroutine function as a Task
                executor = self._node.executor
                if executor is None:
                    self._record('call_soon_threadsafe', RuntimeError('node is not added to an executor'))
                    continue
                executor.create_task(self._guarded('call_soon_threadsafe', callback))
            else:
                self._guarded('call_soon_threadsafe', callback)()


def spin_node(node_class: type, node_name: str, args: list[str] | None = None, *,
              multithreaded: bool | None = None) -> int:
    """Run ``node_class(RclpyContext(node))`` under rclpy: the Jazzy ``main`` idiom.

    ``rclpy.init(args=args)``; a ``Node(node_name)``; spin (a ``MultiThreadedExecutor`` if
    ``multithreaded`` or the class sets ``multithreaded_executor = True``); Ctrl-C and an
    external shutdown end it quietly; finally the node's ``shutdown()``, ``destroy_node()``
    and ``rclpy.try_shutdown()``.

    :return: the process exit code (0, or 1 when the node could not start: bad config).
    """
    argv = list(sys.argv if args is None else args)
    rclpy.init(args=argv)
    node: Node | None = None
    instance: Any = None
    code = 0
    try:
        node = Node(node_name)
        extra = remove_ros_args(args=argv)[1:]
        if extra:
            node.get_logger().warning(f'ignoring arguments that are not ROS arguments: {extra}')
        instance = node_class(RclpyContext(node))
        use_threads = getattr(node_class, 'multithreaded_executor', False) if multithreaded is None else multithreaded
        executor = MultiThreadedExecutor() if use_threads else SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except VtError as exc:
        if node is not None:
            node.get_logger().fatal(f'{node_name} cannot start: {exc}')
        code = 1
    finally:
        stop = getattr(instance, 'shutdown', None)
        if stop is not None:
            stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
