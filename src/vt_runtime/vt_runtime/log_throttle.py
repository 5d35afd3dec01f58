"""Throttling a log line per thing it is about, where rclpy throttles per call site.

rclpy's ``throttle_duration_sec`` and ``once`` belong to the call site (its ``CallerId``). A call
site that reports on several things (every silent topic, every camera, every kind of safety
intervention) therefore shows only the first of them: a second camera failing every frame, or an
e-stop right after a clamp, never reaches the log. :class:`KeyedThrottle` keeps one throttle per
key instead; the line itself is then logged without rclpy's filters.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable


class KeyedThrottle:
    """Whether a line about ``key`` is due: the first one always, then every ``period_s`` (``None``: once).

    :param now_ns: the node's clock (``ctx.now_ns``), nanoseconds.
    """

    def __init__(self, now_ns: Callable[[], int]) -> None:
        self._now_ns = now_ns
        self._last_ns: dict[Hashable, int] = {}

    def due(self, key: Hashable, period_s: float | None) -> bool:
        """True (and remembered) when a line about ``key`` may be logged now; a clock stepped back is due."""
        now = self._now_ns()
        last = self._last_ns.get(key)
        if last is not None and (period_s is None or last <= now < last + period_s * 1e9):
            return False
        self._last_ns[key] = now
        return True
