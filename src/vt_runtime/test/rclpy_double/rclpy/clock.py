"""rclpy/rclpy/clock.py: Clock.now() -> Time; ROSClock (system time unless use_sim_time).

The double's clock can be pinned (``set_now_ns``) so tests control what the node reads.
"""

from __future__ import annotations

import time as _time

from rclpy.time import Time


class Clock:
    def __init__(self) -> None:
        self._fixed_ns: int | None = None

    def now(self) -> Time:
        return Time(nanoseconds=self._fixed_ns if self._fixed_ns is not None else _time.time_ns())

    def set_now_ns(self, ns: int | None) -> None:
        """Double-only: pin the clock (``None`` releases it)."""
        self._fixed_ns = ns


class ROSClock(Clock):
    pass
