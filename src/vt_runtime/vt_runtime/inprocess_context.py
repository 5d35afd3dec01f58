"""The in-process implementation of :class:`~vt_runtime.context.NodeContext`.

Topics live on a :class:`TopicBus` owned by the executor. Parameters enforce their
descriptors the way rclpy does (type, ``read_only``, ranges), so a misconfigured graph fails
the same way in replay as on the robot. Latched (transient-local) publishers replay their last
messages to late transient-local subscribers, which is how ``/robot_description`` reaches a
node that starts after the publisher.
"""

from __future__ import annotations

import collections
import itertools
import threading
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import new_message, serialize
from vt_runtime.context import (
    Durability,
    Future,
    Parameter,
    ParameterDescriptor,
    QoS,
    SetParametersResult,
)
from vt_runtime.names import RemapSpec, remap_node, remap_rules, resolve_name
from vt_runtime.node_logger import NodeLogger
from vt_runtime.params import check_value

if TYPE_CHECKING:
    from vt_runtime.executor import Executor



class _Subscription:
    def __init__(self, ctx: InProcessContext, topic: str, msg_type: str, callback: Callable[[Any], None],
                 qos: QoS, raw: bool = False) -> None:
        self.ctx, self.topic_name, self.msg_type, self.qos, self.raw = ctx, topic, msg_type, qos, raw
        # a raw subscription gets CDR bytes, as from rclpy's raw=True (serialized once per message)
        self.callback = (lambda msg: callback(serialize(msg, msg_type))) if raw else callback
        self.active = True


class _Publisher:
    def __init__(self, bus: TopicBus, topic: str, msg_type: str, qos: QoS) -> None:
        self._bus, self.topic_name, self.msg_type, self.qos = bus, topic, msg_type, qos
        self.latched: collections.deque[tuple[Any, int]] = collections.deque(maxlen=max(qos.depth, 1))

    def publish(self, msg: Any) -> None:
        # stamped and queued under the executor's lock: a step of the system clock cannot fall between
        stamp = self._bus.executor.schedule_now(
            lambda stamp: self._bus.deliver(self.topic_name, self.msg_type, msg, stamp))
        if self.qos.durability is Durability.TRANSIENT_LOCAL:
            self.latched.append((msg, stamp))

    def get_subscription_count(self) -> int:
        return sum(1 for s in self._bus.subscriptions[self.topic_name] if s.active)


class TopicBus:
    """Topic name -> publishers and subscriptions; delivery to subscriptions and taps."""

    def __init__(self, executor: Executor) -> None:
        self.executor = executor
        self.publishers: dict[str, list[_Publisher]] = collections.defaultdict(list)
        self.subscriptions: dict[str, list[_Subscription]] = collections.defaultdict(list)
        self.types: dict[str, str] = {}
        self.taps: list[Callable[[str, str, Any, int], None]] = []
        self.delivered: collections.Counter[str] = collections.Counter()

    def check_type(self, topic: str, msg_type: str, who: str) -> None:
        known = self.types.setdefault(topic, msg_type)
        if known != msg_type:
            raise ConfigError(topic, 'type', f'{who} uses {msg_type} but the topic carries {known}')

    def deliver(self, topic: str, msg_type: str, msg: Any, stamp_ns: int) -> None:
        self.delivered[topic] += 1
        for tap in self.taps:
            self.executor.run_callback(f'tap on {topic}', tap, topic, msg_type, msg, stamp_ns)
        for sub in list(self.subscriptions.get(topic, ())):
            if sub.active:
                self.executor.run_callback(f'{sub.ctx.name} subscription {topic}', sub.callback, msg)


class _Timer:
    def __init__(self, ctx: InProcessContext, period_s: float, callback: Callable[[], Any]) -> None:
        if not period_s > 0:
            raise ConfigError(f'node {ctx.name!r}', 'timer period', f'{period_s!r} s is not positive')
        self._ctx, self.period_ns, self._callback = ctx, int(period_s * 1e9), callback
        self.cancelled = False
        # each deadline is computed by the executor under its lock (schedule_when), after any step
        # of the system clock is followed: computed outside, a step in between would leave it off
        ctx.executor.schedule_when(self._first_due, self._fire)

    def _first_due(self) -> int:
        self._due = self._ctx.executor.now_ns() + self.period_ns
        self._steps_ns = self._ctx.executor.clock_step_ns  # the executor moves the queued deadline with later steps
        return self._due

    def _next_due(self) -> int:
        """The next deadline from the previous one (no drift), moved with any step of the system clock
        as the executor moved the queued one; in real time missed periods are skipped."""
        executor = self._ctx.executor
        now = executor.now_ns()
        self._due += self.period_ns + executor.clock_step_ns - self._steps_ns
        self._steps_ns = executor.clock_step_ns
        if executor.realtime and self._due < now:
            self._due += ((now - self._due) // self.period_ns + 1) * self.period_ns
        return self._due

    def _fire(self) -> None:
        if self.cancelled or self._ctx.destroyed:
            return
        executor = self._ctx.executor
        executor.schedule_when(self._next_due, self._fire)
        executor.run_callback(f'{self._ctx.name} timer', self._callback)

    def cancel(self) -> None:
        self.cancelled = True


class _Service:
    def __init__(self, ctx: InProcessContext, srv_type: str, srv_name: str, callback: Callable[..., Any]) -> None:
        self.ctx, self.srv_type, self.srv_name, self.callback = ctx, srv_type, srv_name, callback

    def handle(self, request: Any, future: Future) -> None:
        response = new_message(f'{self.srv_type}_Response')
        executor = self.ctx.executor
        try:
            result = self.callback(request, response)
        except Exception as exc:  # noqa: BLE001 - reported to the caller, as rclpy would log it
            executor.record_error(f'service {self.srv_name}', exc)
            future.set_exception(exc)
            return
        if hasattr(result, 'send') and hasattr(result, '__await__'):
            async def finish() -> None:
                try:
                    future.set_result(await result)
                except Exception as exc:
                    future.set_exception(exc)
                    raise
            executor.start_task(f'service {self.srv_name}', finish())
        else:
            future.set_result(result)


class _Client:
    """rclpy's client semantics in process: each call's future is pending until its answer, and an
    answer to a call removed with :meth:`remove_pending_request` is dropped."""

    def __init__(self, ctx: InProcessContext, srv_type: str, srv_name: str) -> None:
        self.ctx, self.srv_type, self.srv_name = ctx, srv_type, srv_name
        self._lock = threading.Lock()
        #: the futures still waiting for their answer (rclpy's ``Client._pending_requests``)
        self.pending: set[Future] = set()

    def service_is_ready(self) -> bool:
        return self.srv_name in self.ctx.executor.bus_services

    def call_async(self, request: Any) -> Future:
        future, answer = Future(), Future()
        executor = self.ctx.executor
        with self._lock:
            self.pending.add(future)
        answer.add_done_callback(lambda done: self._deliver(future, done))

        def dispatch() -> None:
            service = executor.bus_services.get(self.srv_name)
            if service is None:
                answer.set_exception(ConfigError(self.srv_name, 'service', 'no server for this service'))
                return
            if service.srv_type != self.srv_type:
                answer.set_exception(ConfigError(self.srv_name, 'service type',
                                                 f'client uses {self.srv_type}, server {service.srv_type}'))
                return
            service.handle(request, answer)

        executor.call_soon_threadsafe(dispatch)
        return future

    def remove_pending_request(self, future: Future) -> None:
        with self._lock:
            self.pending.discard(future)

    def _deliver(self, future: Future, answer: Future) -> None:
        with self._lock:
            if future not in self.pending:
                return  # removed: nobody waits for it any more
            self.pending.discard(future)
        if answer.exception() is not None:
            future.set_exception(answer.exception())  # type: ignore[arg-type]
        else:
            future.set_result(answer.result())


class InProcessContext:
    """One node's view of the in-process graph (see :class:`~vt_runtime.context.NodeContext`)."""

    _ids = itertools.count()

    def __init__(self, executor: Executor, name: str, namespace: str, overrides: dict[str, Any],
                 remappings: RemapSpec | None, override_origins: Mapping[str, str] | None = None) -> None:
        self.executor = executor
        # Rules are kept as given and resolved per name, exactly as rcl does (node-specific
        # rules, ``~`` and ``{node}`` on either side, ``__ns``/``__node`` renaming the node).
        self._remap = remap_rules(remappings)
        self._name, self._namespace = remap_node(name, namespace or '/', self._remap)
        self._overrides = overrides
        self._override_origins = dict(override_origins or {})
        self._params: dict[str, Any] = {}
        self._descriptors: dict[str, tuple[ParameterDescriptor, type]] = {}
        self._param_callbacks: list[Callable[[list[Parameter]], SetParametersResult]] = []
        self._logger = NodeLogger(self.fully_qualified_name, executor.now_ns)
        self._timers: list[_Timer] = []
        self._subscriptions: list[_Subscription] = []
        self.destroyed = False

    # --- identity, clock, logging ----------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._name

    @property
    def namespace(self) -> str:
        return self._namespace

    @property
    def fully_qualified_name(self) -> str:
        return f"{self._namespace.rstrip('/')}/{self._name}"

    def get_logger(self) -> NodeLogger:
        return self._logger

    def now_ns(self) -> int:
        return self.executor.now_ns()

    def resolve_topic_name(self, topic: str) -> str:
        return resolve_name(topic, self._namespace, self._name, self._remap)

    def resolve_service_name(self, service: str) -> str:
        return resolve_name(service, self._namespace, self._name, self._remap, kind='service')

    # --- parameters ----------------------------------------------------------------------------
    def declare_parameter(self, name: str, value: Any, descriptor: ParameterDescriptor) -> Any:
        if name in self._params:
            raise ConfigError(f'node {self._name!r}', name, 'parameter declared twice')
        chosen = self._overrides.get(name, value)
        expected = type(value) if value is not None else object
        if expected is float and isinstance(chosen, int) and not isinstance(chosen, bool):
            # rclpy (Jazzy) refuses an integer for a double parameter, so a params file that
            # writes ``alpha: 1`` fails on the robot: fail here too, with the fix in the message.
            raise ConfigError(self.parameter_source(name), name,
                              f'{chosen!r} is an integer but the parameter is a double: write {float(chosen)!r}')
        self._descriptors[name] = (descriptor, expected)
        self._params[name] = chosen
        return chosen

    def parameter_source(self, name: str) -> str:
        """What a declare-time error about ``name`` names: the node, after the file and line (or
        graph entry, or ``--param``) its override came from."""
        origin = self._override_origins.get(name) if name in self._overrides else None
        return f'{origin}: node {self._name!r} parameters' if origin else f'node {self._name!r} parameters'

    def get_parameter(self, name: str) -> Any:
        try:
            return self._params[name]
        except KeyError:
            raise ConfigError(f'node {self._name!r}', name, 'parameter not declared') from None

    def add_on_set_parameters_callback(self, callback: Callable[[list[Parameter]], SetParametersResult]) -> None:
        self._param_callbacks.append(callback)

    def set_parameters(self, values: dict[str, Any]) -> SetParametersResult:
        """Change parameters at runtime (``ros2 param set``): descriptors first, then node callbacks."""
        changes = []
        for name, value in values.items():
            if name not in self._descriptors:
                return SetParametersResult(False, f'parameter {name!r} is not declared')
            descriptor, expected = self._descriptors[name]
            if descriptor.read_only:
                return SetParametersResult(False, f'parameter {name!r} is read-only')
            reason = check_value(name, value, descriptor, expected if expected in (int, float, str, bool) else None)
            if reason:
                return SetParametersResult(False, reason)
            changes.append(Parameter(name, value))
        for callback in self._param_callbacks:
            result = callback(changes)
            if not result.successful:
                return result
        for change in changes:
            self._params[change.name] = change.value
        return SetParametersResult(True)

    # --- topics ----------------------------------------------------------------------------------
    def create_publisher(self, msg_type: str, topic: str, qos: QoS) -> _Publisher:
        resolved = self.resolve_topic_name(topic)
        bus = self.executor.bus
        bus.check_type(resolved, msg_type, f'publisher of node {self._name!r}')
        publisher = _Publisher(bus, resolved, msg_type, qos)
        bus.publishers[resolved].append(publisher)
        return publisher

    def create_subscription(self, msg_type: str, topic: str, callback: Callable[[Any], None],
                            qos: QoS, *, raw: bool = False) -> _Subscription:
        resolved = self.resolve_topic_name(topic)
        bus = self.executor.bus
        bus.check_type(resolved, msg_type, f'subscription of node {self._name!r}')
        sub = _Subscription(self, resolved, msg_type, callback, qos, raw)
        callback = sub.callback
        bus.subscriptions[resolved].append(sub)
        self._subscriptions.append(sub)
        if qos.durability is Durability.TRANSIENT_LOCAL:
            for publisher in bus.publishers[resolved]:
                if publisher.qos.durability is Durability.TRANSIENT_LOCAL:
                    for msg, _stamp in list(publisher.latched):
                        self.executor.call_soon_threadsafe(
                            lambda m=msg: self.executor.run_callback(f'{self._name} latched {resolved}', callback, m))
        return sub

    def get_topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        """Every topic with a publisher, a subscription, an injection or a played bag's announcement."""
        return [(name, [msg_type]) for name, msg_type in sorted(self.executor.bus.types.items())]

    def publishers_qos(self, topic: str) -> list[QoS]:
        return [publisher.qos for publisher in self.executor.bus.publishers.get(self.resolve_topic_name(topic), ())]

    # --- services, timers, threads -------------------------------------------------------------
    def create_service(self, srv_type: str, srv_name: str, callback: Callable[..., Any]) -> _Service:
        resolved = self.resolve_service_name(srv_name)
        services = self.executor.bus_services
        if resolved in services:
            raise ConfigError(resolved, 'service', f'already served by node {services[resolved].ctx.name!r}')
        service = _Service(self, srv_type, resolved, callback)
        services[resolved] = service
        return service

    def create_client(self, srv_type: str, srv_name: str) -> _Client:
        return _Client(self, srv_type, self.resolve_service_name(srv_name))

    def create_timer(self, period_s: float, callback: Callable[[], Any]) -> _Timer:
        timer = _Timer(self, period_s, callback)
        self._timers.append(timer)
        return timer

    def call_soon_threadsafe(self, callback: Callable[[], Any]) -> None:
        self.executor.call_soon_threadsafe(lambda: self.executor.run_callback(f'{self._name} call_soon', callback))

    def request_shutdown(self, reason: str = '') -> None:
        self._logger.info(f'requests the end of the run: {reason}' if reason else 'requests the end of the run')
        self.executor.request_shutdown(f'{self.fully_qualified_name}: {reason}' if reason else self.fully_qualified_name)

    def destroy(self) -> None:
        """Cancel timers and subscriptions (the node is gone from the graph)."""
        self.destroyed = True
        for timer in self._timers:
            timer.cancel()
        for sub in self._subscriptions:
            sub.active = False
        services = self.executor.bus_services
        for name in [n for n, s in services.items() if s.ctx is self]:
            del services[name]
