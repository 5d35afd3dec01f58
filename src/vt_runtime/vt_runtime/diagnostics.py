"""``/diagnostics`` for every node, and the counters most nodes report there.

DESIGN.md's rules for bad input say a frame that passes through unchanged carries its reason
on ``/diagnostics``, and hardware faults are "survived, counted, reported". This module is
that reporting path, kept small and ROS-shaped: statuses are
``diagnostic_msgs/msg/DiagnosticStatus`` with rclpy's level bytes (OK=0, WARN=1, ERROR=2,
STALE=3), named ``'<node name>: <name>'`` as diagnostic_updater names them, with string
``KeyValue`` pairs, published together as one ``DiagnosticArray`` every ``period_s`` on the
node's clock (so a replay reports exactly as the robot would have).
"""

from __future__ import annotations

import collections
import math
import threading
from collections.abc import Callable, Mapping
from typing import Any

from vt_msgs_py.convert.stamps import make_header
from vt_msgs_py.typestore import msg_class
from vt_runtime.context import RELIABLE, NodeContext

DIAGNOSTICS_TOPIC = '/diagnostics'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
LEVELS: dict[str, int] = {'OK': 0, 'WARN': 1, 'ERROR': 2, 'STALE': 3}


def level_value(level: str | int) -> int:
    """The DiagnosticStatus byte of ``'OK'|'WARN'|'ERROR'|'STALE'`` (or an int 0..3).

    :raises ValueError: for anything else, naming the value.
    """
    if isinstance(level, str):
        try:
            return LEVELS[level.upper()]
        except KeyError:
            raise ValueError(f'diagnostic level {level!r} is not one of {", ".join(LEVELS)}') from None
    if isinstance(level, int) and not isinstance(level, bool) and level in LEVELS.values():
        return level
    raise ValueError(f'diagnostic level {level!r} is not one of {", ".join(LEVELS)} (0..3)')


def _format_value(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.6g}' if math.isfinite(value) else str(value)
    return str(value)


class DiagnosticsPublisher:
    """Collects a node's statuses and publishes them as one ``DiagnosticArray`` per period.

    :param ctx: the node's context (clock, publisher, timer).
    :param hardware_id: ``DiagnosticStatus.hardware_id`` (e.g. the serial port or camera name).
    :param period_s: publication period, seconds of the node's clock; ``None``: no timer, the
        node calls :meth:`publish` itself (e.g. right after refreshing its statuses).
    :param stale_after_s: a status not updated for this long is published as STALE
        (``None``: never).
    """

    def __init__(self, ctx: NodeContext, hardware_id: str, period_s: float | None = 1.0,
                 stale_after_s: float | None = None) -> None:
        if period_s is not None and not period_s > 0:
            raise ValueError(f'diagnostics period {period_s!r} s is not positive')
        self._ctx = ctx
        self.hardware_id = hardware_id
        self._stale_after_ns = None if stale_after_s is None else int(stale_after_s * 1e9)
        self._lock = threading.Lock()
        self._statuses: dict[str, tuple[int, str, dict[str, str], int]] = {}
        self._status_cls = msg_class('diagnostic_msgs/msg/DiagnosticStatus')
        self._kv_cls = msg_class('diagnostic_msgs/msg/KeyValue')
        self._array_cls = msg_class(DIAGNOSTIC_ARRAY)
        self._publisher = ctx.create_publisher(DIAGNOSTIC_ARRAY, DIAGNOSTICS_TOPIC, RELIABLE)
        self._timer = ctx.create_timer(period_s, self.publish) if period_s is not None else None
        self.published = 0

    def update(self, name: str, level: str | int, message: str, values: Mapping[str, Any] | None = None) -> None:
        """Set the status ``name`` (thread-safe); it goes out with the next periodic publication.

        :param level: ``'OK'``, ``'WARN'``, ``'ERROR'`` or ``'STALE'`` (or the byte 0..3).
        :param values: shown as ``KeyValue`` strings (floats with 6 significant digits).
        """
        byte = level_value(level)
        pairs = {str(key): _format_value(value) for key, value in (values or {}).items()}
        with self._lock:
            self._statuses[name] = (byte, message, pairs, self._ctx.now_ns())

    def remove(self, name: str) -> None:
        with self._lock:
            self._statuses.pop(name, None)

    def statuses(self) -> dict[str, tuple[int, str, dict[str, str]]]:
        """The current ``{name: (level, message, values)}``, as they would be published now.

        A status stamped after now was set before the clock stepped back (chrony's makestep, an
        operator's ``date -s``): its age is counted from now, so a status that is not updated
        again goes STALE ``stale_after_s`` after the step instead of after the step's length.
        """
        now = self._ctx.now_ns()
        with self._lock:
            for name, (level, message, values, stamp) in list(self._statuses.items()):
                if stamp > now:
                    self._statuses[name] = (level, message, values, now)
            items = list(self._statuses.items())
        return {name: self._effective(entry, now) for name, entry in items}

    def _effective(self, entry: tuple[int, str, dict[str, str], int], now: int) -> tuple[int, str, dict[str, str]]:
        level, message, values, stamp = entry
        if self._stale_after_ns is not None and now - stamp > self._stale_after_ns:
            age = (now - stamp) / 1e9
            return LEVELS['STALE'], f'no update for {age:.1f} s (last: {message})', values
        return level, message, values

    def build(self) -> Any:
        """The ``DiagnosticArray`` that :meth:`publish` sends (stamped with the node's clock)."""
        now = self._ctx.now_ns()
        status = []
        for name, (level, message, values) in sorted(self.statuses().items()):
            status.append(self._status_cls(
                level=level,
                name=f'{self._ctx.name}: {name}',
                message=message,
                hardware_id=self.hardware_id,
                values=[self._kv_cls(key=k, value=v) for k, v in values.items()],
            ))
        return self._array_cls(header=make_header(now, ''), status=status)

    def publish(self) -> None:
        """Publish every status now (also called by the periodic timer); nothing if none is set."""
        with self._lock:
            empty = not self._statuses
        if empty:
            return
        self._publisher.publish(self.build())
        self.published += 1

    def cancel(self) -> None:
        """Stop the periodic publication (node shutdown)."""
        if self._timer is not None:
            self._timer.cancel()


class Counters:
    """Named event counters with rates over a sliding window of the node's clock.

    Nodes count what they survive (``crc_errors``, ``frames_passed_through``) and report the
    counts and rates on ``/diagnostics``. Rates use 10 buckets per window, so memory does not
    grow with the event rate; events are taken as uniform within a bucket, so a rate is good to
    about one event per window. When the clock steps back by more than a bucket, the rates start
    again from the step (the buckets before it would lie in the future); totals are kept.
    Thread-safe.

    :param now_ns: the clock (``ctx.now_ns``), integer nanoseconds.
    :param window_s: the rate window, seconds.
    """

    _BUCKETS = 10

    def __init__(self, now_ns: Callable[[], int], window_s: float = 5.0) -> None:
        if not window_s > 0:
            raise ValueError(f'rate window {window_s!r} s is not positive')
        self._now_ns = now_ns
        self._window_ns = int(window_s * 1e9)
        self._bucket_ns = max(self._window_ns // self._BUCKETS, 1)
        self._lock = threading.Lock()
        self._totals: dict[str, int] = {}
        self._buckets: dict[str, collections.deque[list[int]]] = {}
        self._start_ns = now_ns()
        self._latest_ns = self._start_ns

    def _follow_clock(self, now: int) -> None:
        """Start the rates again after a step back of the clock (call with the lock held)."""
        if now < self._latest_ns - self._bucket_ns:
            self._buckets.clear()
            self._start_ns = self._latest_ns = now
        else:
            self._latest_ns = max(self._latest_ns, now)

    def increment(self, name: str, count: int = 1) -> int:
        """Add ``count`` events to ``name``; returns the new total."""
        with self._lock:  # the clock read under the lock: a thread preempted after reading it would look like a step back
            now = self._now_ns()
            bucket = now - now % self._bucket_ns
            self._follow_clock(now)
            total = self._totals.get(name, 0) + count
            self._totals[name] = total
            buckets = self._buckets.setdefault(name, collections.deque())
            if buckets and buckets[-1][0] == bucket:
                buckets[-1][1] += count
            else:
                buckets.append([bucket, count])
            self._trim(buckets, now)
        return total

    inc = increment

    def _trim(self, buckets: collections.deque[list[int]], now: int) -> None:
        while buckets and buckets[0][0] + self._bucket_ns <= now - self._window_ns:
            buckets.popleft()

    def count(self, name: str) -> int:
        """Total events of ``name`` since creation (0 if never counted)."""
        with self._lock:
            return self._totals.get(name, 0)

    def rate(self, name: str) -> float:
        """Events per second of ``name`` over the last window (or since creation, if shorter)."""
        with self._lock:
            now = self._now_ns()
            self._follow_clock(now)
            buckets = self._buckets.get(name)
            if not buckets:
                return 0.0
            self._trim(buckets, now)
            window_start = now - self._window_ns
            events = 0.0
            for start, n in buckets:
                # the oldest bucket may straddle the window's start: count its overlapping share
                overlap = min(1.0, (start + self._bucket_ns - window_start) / self._bucket_ns)
                events += n * overlap
            # at least a bucket: an event just after creation (or a step back) is not a rate of thousands
            span = min(self._window_ns, max(now - self._start_ns, self._bucket_ns))
        return events / (span / 1e9)

    def names(self) -> list[str]:
        with self._lock:
            return sorted(self._totals)

    def snapshot(self) -> dict[str, int]:
        """``{name: total}`` for every counter."""
        with self._lock:
            return dict(self._totals)

    def as_values(self) -> dict[str, str]:
        """``{name: total, 'name rate': 'x Hz'}`` ready for :meth:`DiagnosticsPublisher.update`."""
        values: dict[str, str] = {}
        for name in self.names():
            values[name] = str(self.count(name))
            values[f'{name} rate'] = f'{self.rate(name):.3g} Hz'
        return values
