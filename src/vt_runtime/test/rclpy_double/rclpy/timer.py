"""rclpy/rclpy/timer.py: Timer(callback, callback_group, timer_period_ns, clock, *, context=None,
autostart=True) with cancel(), is_canceled(), reset(), timer_period_ns."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


class Timer:
    def __init__(self, callback: Callable[[], Any] | None, callback_group: Any, timer_period_ns: int,
                 clock: Any, *, context: Any = None, autostart: bool = True) -> None:
        self.callback = callback
        self.callback_group = callback_group
        self._period_ns = timer_period_ns
        self._clock = clock
        self._canceled = not autostart
        self._next = time.monotonic_ns() + timer_period_ns

    @property
    def timer_period_ns(self) -> int:
        return self._period_ns

    def cancel(self) -> None:
        self._canceled = True

    def is_canceled(self) -> bool:
        return self._canceled

    def reset(self) -> None:
        self._canceled = False
        self._next = time.monotonic_ns() + self._period_ns

    def _due(self) -> bool:
        return not self._canceled and time.monotonic_ns() >= self._next

    def _advance(self) -> None:
        self._next += self._period_ns

    def destroy(self) -> None:
        self._canceled = True
