"""rclpy/rclpy/guard_condition.py: GuardCondition(callback, callback_group, context=None).trigger().

``trigger()`` is the thread-safe way to wake an executor; its callback then runs on the
executor's thread.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any


class GuardCondition:
    def __init__(self, callback: Callable[[], Any] | None, callback_group: Any, context: Any = None) -> None:
        self.callback = callback
        self.callback_group = callback_group
        self._lock = threading.Lock()
        self._triggered = False
        self._wake: Callable[[], None] | None = None

    def trigger(self) -> None:
        with self._lock:
            self._triggered = True
        if self._wake is not None:
            self._wake()

    def _take(self) -> bool:
        with self._lock:
            triggered, self._triggered = self._triggered, False
        return triggered

    def destroy(self) -> None:
        pass
