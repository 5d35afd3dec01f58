"""The deterministic in-process executor: the same node classes as on the robot, without ROS.

Two clocks, as DESIGN.md asks:

* ``realtime=False`` (replay, tests): the clock jumps to the next event, so an hour of bag runs
  as fast as the callbacks allow, and two runs produce the same messages in the same order;
* ``realtime=True`` (the demo, anything with a pty, a socket or a policy server in the loop): the
  wall clock; other threads may publish, complete futures and ``call_soon_threadsafe``.

On the wall clock, stamps are the system time (as ROS stamps with it), but waiting is measured
on the steady clock: when the system clock is stepped (NTP or chrony at boot, an operator),
every pending deadline moves with the step, as rcl moves its timers on a time jump, so a
backward step of an hour does not freeze the graph for an hour and a forward step does not fire
an hour of timer periods or bag messages at once. Steps are counted in
:attr:`Executor.clock_step_ns` and logged; the NTP slew of a few hundred ppm is not a step.

Every message is delivered in stamp order (its publish time on this clock), FIFO within one
stamp, to every subscription whose resolved topic matches; messages are passed by reference,
as ROS intra-process delivery does, so subscribers must not mutate them. Callbacks run on the
thread that spins. A callback that raises is counted in :attr:`Executor.callback_errors` and
logged (:mod:`vt_runtime.callback_failures`: a callback failing on every message neither grows
memory nor floods the log), and does not stop the graph.
"""

from __future__ import annotations

import heapq
import inspect
import itertools
import logging
import threading
import time
from collections.abc import Callable, Coroutine, Iterable, Mapping
from typing import Any

from vt_runtime.callback_failures import CallbackFailures
from vt_runtime.context import QoS
from vt_runtime.inprocess_context import InProcessContext, TopicBus

_LOG = logging.getLogger('vt.executor')
#: How often pending coroutines are re-polled on the wall clock while nothing else happens.
_TASK_POLL_S = 0.001
#: A change of (system time - steady time) larger than this is a step of the system clock. ntpd
#: steps only offsets over 128 ms and chrony's makestep is usually 1 s: smaller ones are slewed.
CLOCK_STEP_NS = 50_000_000
#: Longest wait on the wall clock before looking at the system clock again.
_MAX_WAIT_S = 0.5

Tap = Callable[[str, str, Any, int], None]


class Executor:
    """Runs in-process nodes on a bag clock or the wall clock.

    :param realtime: wall clock (``True``) or event-driven simulated clock (``False``).
    :param start_ns: initial time of the simulated clock, nanoseconds (ignored in real time).
    :param system_clock: the system time in ns (default ``time.time_ns``); a test passes a clock it
        can step, since stepping the real one needs root and disturbs the whole machine.
    """

    def __init__(self, realtime: bool = False, start_ns: int = 0,
                 system_clock: Callable[[], int] = time.time_ns) -> None:
        self.realtime = realtime
        self._sim_now_ns = int(start_ns)
        self._system_clock = system_clock
        #: system time - steady time at the last look (what a step changes)
        self._system_minus_steady = self._clock_offset()
        #: Sum of the system-clock steps followed so far (ns; negative: stepped backwards).
        #: Whoever keeps wall-clock deadlines of its own (timers, the bag player) adds its change.
        self.clock_step_ns = 0
        self._cond = threading.Condition(threading.RLock())
        self._events: list[tuple[int, int, Callable[[], Any]]] = []
        self._seq = itertools.count()
        self._tasks: list[Coroutine[Any, Any, Any]] = []
        self._nodes: list[Any] = []
        self._contexts: list[InProcessContext] = []
        self._shutdown = False
        #: Why the run was asked to end (:meth:`request_shutdown`), or ``None`` while it runs.
        self.shutdown_reason: str | None = None
        self.bus = TopicBus(self)
        #: Resolved service name -> server, shared by every context of this executor.
        self.bus_services: dict[str, Any] = {}
        #: every callback failure, counted; the first few kept whole
        self.callback_errors = CallbackFailures()

    # --- clock -------------------------------------------------------------------------------
    def now_ns(self) -> int:
        """Current time of this executor's clock, integer nanoseconds.

        On the wall clock a step of the system clock is followed first (any thread may call this):
        whatever is scheduled from the value returned is on the same side of a step as the heap.
        """
        if self.realtime:
            with self._cond:
                self._follow_clock_steps()
                return self._system_clock()
        return self._sim_now_ns

    def now_and_clock_steps_ns(self) -> tuple[int, int]:
        """``(now_ns(), clock_step_ns)`` read together: a deadline kept outside the heap (a run's
        end) moves by the steps since it was set, and the time it is compared with must be on
        the same side of any step (another thread's look at the clock may follow one in between)."""
        if self.realtime:
            with self._cond:
                self._follow_clock_steps()
                return self._system_clock(), self.clock_step_ns
        return self._sim_now_ns, self.clock_step_ns

    def _clock_offset(self) -> int:
        """system time - steady time, read as a tight pair (a preemption between the reads is retried)."""
        best = None
        for _ in range(3):
            before = time.monotonic_ns()
            system = self._system_clock()
            gap = time.monotonic_ns() - before
            offset = system - (before + gap // 2)
            if best is None or gap < best[0]:
                best = (gap, offset)
            if gap < 1_000_000:
                break
        return best[1]

    def _follow_clock_steps(self) -> None:
        """Move every pending deadline by a step of the system clock (call with ``_cond`` held)."""
        offset = self._clock_offset()
        step = offset - self._system_minus_steady
        self._system_minus_steady = offset  # every look: a slow drift between the clocks never adds up to a step
        if abs(step) < CLOCK_STEP_NS:
            return  # slew (or nothing): deadlines stay on the system clock, which is right
        self.clock_step_ns += step
        # the same shift for every entry keeps the heap ordered
        self._events = [(due + step, seq, action) for due, seq, action in self._events]
        _LOG.warning('the system clock stepped by %+.3f s; %d pending events (timers, bag messages) moved with it',
                     step / 1e9, len(self._events))

    # --- graph construction --------------------------------------------------------------------
    def create_context(
        self,
        name: str,
        namespace: str = '',
        parameters: dict[str, Any] | None = None,
        remappings: dict[str, str] | Iterable[str] | None = None,
        *,
        parameter_origins: Mapping[str, str] | None = None,
    ) -> InProcessContext:
        """A :class:`~vt_runtime.context.NodeContext` for a node (or a test probe) named ``name``.

        :param parameters: overrides of declared parameters, by name.
        :param remappings: ``{'/from': '/to'}`` or ROS rules ``['from:=to', ...]``.
        :param parameter_origins: where each override comes from (``params.yaml:7``), named by
            the error when the node declares the parameter with another type.
        """
        ctx = InProcessContext(self, name, namespace, dict(parameters or {}), remappings, parameter_origins)
        self._contexts.append(ctx)
        return ctx

    def spawn(self, node_class: type, name: str, namespace: str = '',
              parameters: dict[str, Any] | None = None,
              remappings: dict[str, str] | Iterable[str] | None = None, *,
              parameter_origins: Mapping[str, str] | None = None) -> Any:
        """Construct ``node_class(ctx)`` on a new context; :meth:`shutdown` will shut it down."""
        ctx = self.create_context(name, namespace, parameters, remappings, parameter_origins=parameter_origins)
        node = node_class(ctx)
        self._nodes.append(node)
        return node

    def add_tap(self, tap: Tap) -> None:
        """Call ``tap(topic, msg_type, msg, stamp_ns)`` for every message delivered (recording)."""
        self.bus.taps.append(tap)

    def subscription_count(self, topic: str) -> int:
        """Active subscriptions on a resolved topic (a player decodes only topics someone reads)."""
        return sum(1 for sub in self.bus.subscriptions.get(topic, ()) if sub.active)

    def topic_names_and_types(self) -> list[tuple[str, str]]:
        """Every topic the graph has seen, with its type (``ros2 topic list -t``)."""
        return sorted(self.bus.types.items())

    def inject(self, topic: str, msg_type: str, msg: Any, stamp_ns: int) -> None:
        """Deliver ``msg`` on ``topic`` at ``stamp_ns`` as if a publisher outside the graph sent it."""
        self.bus.check_type(topic, msg_type, 'an injected message')
        self.schedule(stamp_ns, lambda: self.bus.deliver(topic, msg_type, msg, stamp_ns))

    # --- events --------------------------------------------------------------------------------
    def schedule(self, due_ns: int, action: Callable[[], Any]) -> None:
        """Run ``action`` on the executor thread at ``due_ns`` (thread-safe)."""
        with self._cond:
            heapq.heappush(self._events, (int(due_ns), next(self._seq), action))
            self._cond.notify_all()

    def schedule_when(self, due: Callable[[], int], action: Callable[[], Any]) -> None:
        """Run ``action`` at the time ``due()`` returns, computed under the lock after any clock step is followed.

        For a deadline derived from the clock (``now + period``, a bag time plus the player's
        offset): computed outside the lock, a step followed by another thread in between would
        leave it off by the step.
        """
        with self._cond:
            if self.realtime:
                self._follow_clock_steps()
            heapq.heappush(self._events, (int(due()), next(self._seq), action))
            self._cond.notify_all()

    def schedule_now(self, action: Callable[[int], Any]) -> int:
        """Run ``action(stamp)`` on the executor thread as soon as possible; returns the stamp (thread-safe).

        The stamp is read and the event queued under one lock, so no step of the system clock
        can fall between them (the event would then wait, or be early, by the step).
        """
        with self._cond:
            stamp = self.now_ns()
            heapq.heappush(self._events, (stamp, next(self._seq), lambda: action(stamp)))
            self._cond.notify_all()
        return stamp

    def call_soon_threadsafe(self, action: Callable[[], Any]) -> None:
        self.schedule_now(lambda _stamp: action())

    def run_callback(self, label: str, callback: Callable[..., Any], *args: Any) -> Any:
        """Run a node callback; coroutines become tasks; exceptions are logged and counted."""
        try:
            result = callback(*args)
        except Exception as exc:  # noqa: BLE001 - one failing callback must not stop the graph
            self.record_error(label, exc)
            return None
        if inspect.iscoroutine(result):
            self._step_task(label, result)
            return None
        return result

    def start_task(self, label: str, coroutine: Coroutine[Any, Any, Any]) -> None:
        self._step_task(label, coroutine)

    def _step_task(self, label: str, coroutine: Coroutine[Any, Any, Any]) -> None:
        try:
            coroutine.send(None)
        except StopIteration:
            return
        except Exception as exc:  # noqa: BLE001
            self.record_error(label, exc)
            return
        with self._cond:
            self._tasks.append(coroutine)

    def record_error(self, label: str, exc: BaseException) -> None:
        """Count a failed callback and log it (the first of its label with the traceback, then throttled)."""
        line = self.callback_errors.add(label, exc)
        if line is not None:
            _LOG.error('callback %s', line.text, exc_info=exc if line.first else None)

    def _poll_tasks(self) -> bool:
        with self._cond:
            tasks, self._tasks = self._tasks, []
        for task in tasks:
            self._step_task(getattr(task, '__qualname__', 'task'), task)
        return bool(tasks)

    # --- spinning ------------------------------------------------------------------------------
    def spin_once(self, timeout_s: float | None = 0.0) -> bool:
        """Process the next due event (waiting up to ``timeout_s`` in real time); True if one ran."""
        action = self._next_action(timeout_s)
        if action is None:
            progressed = self._poll_tasks()
            return progressed
        action()
        self._poll_tasks()
        return True

    def _next_action(self, timeout_s: float | None) -> Callable[[], Any] | None:
        with self._cond:
            if not self.realtime:
                if not self._events:
                    return None
                due, _, action = heapq.heappop(self._events)
                self._sim_now_ns = max(self._sim_now_ns, due)
                return action
            deadline = None if timeout_s is None else time.monotonic() + timeout_s
            while True:
                self._follow_clock_steps()
                now = self._system_clock()
                if self._events and self._events[0][0] <= now:
                    return heapq.heappop(self._events)[2]
                if self._shutdown:
                    return None
                wait = (self._events[0][0] - now) / 1e9 if self._events else None
                if self._tasks:
                    wait = _TASK_POLL_S if wait is None else min(wait, _TASK_POLL_S)
                if deadline is not None:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        return None
                    wait = remaining if wait is None else min(wait, remaining)
                if wait is not None and wait <= 0:
                    continue
                self._cond.wait(_MAX_WAIT_S if wait is None else min(wait, _MAX_WAIT_S))
                if self._tasks:
                    return None  # let the caller poll tasks

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 10.0) -> bool:
        """Process events until ``predicate()`` holds; False after ``timeout_s`` of this clock."""
        deadline = self.now_ns() + int(timeout_s * 1e9)
        steady_deadline = time.monotonic() + timeout_s  # the wall clock's: immune to clock steps
        while not predicate():
            if self._shutdown:
                return False
            if self.realtime:
                remaining = steady_deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self.spin_once(min(remaining, 0.05))
                continue
            if not self._events or self._events[0][0] > deadline:
                # Nothing is due before the deadline: give waiting coroutines one more poll (a
                # future may have completed), then let the clock run out.
                self._poll_tasks()
                if predicate():
                    return True
                if not self._events or self._events[0][0] > deadline:
                    self._sim_now_ns = max(self._sim_now_ns, deadline)
                    return predicate()
                continue
            self.spin_once()
        return True

    def spin_for(self, seconds: float) -> None:
        """Run every event due within the next ``seconds`` of this clock; the clock ends there."""
        if self.realtime:
            end_s = time.monotonic() + seconds  # immune to clock steps
            while (remaining := end_s - time.monotonic()) > 0 and not self._shutdown:
                self.spin_once(remaining)
            return
        end = self.now_ns() + int(seconds * 1e9)
        while self._events and self._events[0][0] <= end and not self._shutdown:
            self.spin_once()
        if self._shutdown:
            return
        self._poll_tasks()
        self._sim_now_ns = max(self._sim_now_ns, end)

    def spin(self) -> None:
        """Real time: until :meth:`request_shutdown`; simulated: until no event is left."""
        if self.realtime:
            while not self._shutdown:
                self.spin_once(0.1)
            return
        while not self._shutdown and self.spin_once():
            pass

    def pending_events(self) -> int:
        with self._cond:
            return len(self._events)

    @property
    def shutdown_requested(self) -> bool:
        return self._shutdown

    def request_shutdown(self, reason: str = '') -> None:
        """Make every spin call return (thread-safe: a node, a signal handler, another thread)."""
        with self._cond:
            if self.shutdown_reason is None:
                self.shutdown_reason = reason
            self._shutdown = True
            self._cond.notify_all()

    def shutdown(self) -> None:
        """Shut down spawned nodes (newest first), then every context."""
        self.request_shutdown('executor shut down')
        for node in reversed(self._nodes):
            stop = getattr(node, 'shutdown', None)
            if stop is not None:
                try:
                    stop()
                except Exception as exc:  # noqa: BLE001 - shut the others down regardless
                    self.record_error(f'{type(node).__name__}.shutdown', exc)
        for ctx in self._contexts:
            ctx.destroy()
        self._nodes.clear()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()


__all__ = ['Executor', 'QoS']
