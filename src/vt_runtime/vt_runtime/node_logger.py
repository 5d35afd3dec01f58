"""A node logger with rclpy's call shape (``throttle_duration_sec``, ``once``) on Python logging.

Throttling is measured on the node's clock, so a replay on a bag's clock throttles exactly as
the robot would have, and a test that runs 60 s of bag time in 1 s sees the same log lines.
"""

from __future__ import annotations

import logging
import sys
import threading
from collections.abc import Callable
from typing import Any


class NodeLogger:
    """``get_logger()`` of the in-process runtime: one Python logger per node, named ``vt.<node>``."""

    def __init__(self, node_name: str, now_ns: Callable[[], int]) -> None:
        self._logger = logging.getLogger(f'vt.{node_name.strip("/").replace("/", ".") or "node"}')
        self._now_ns = now_ns
        self._lock = threading.Lock()
        self._last_ns: dict[tuple[str, int], int] = {}
        self._once: set[tuple[str, int]] = set()

    @property
    def name(self) -> str:
        return self._logger.name

    def _emit(self, level: int, message: str, throttle_duration_sec: float | None = None,
              once: bool = False, **_ignored: Any) -> bool:
        # keyed by call site, as rclpy's RcutilsLogger keys them (its CallerId: the caller's file,
        # function and line): a message that names a count or a value is still one line to throttle
        key: tuple[str, int] = ('', 0)
        if once or throttle_duration_sec:
            caller = sys._getframe(2)  # the caller of debug()/info()/warning()/error()
            key = (caller.f_code.co_filename, caller.f_lineno)
        with self._lock:
            if once:
                if key in self._once:
                    return False
                self._once.add(key)
            if throttle_duration_sec:
                now = self._now_ns()
                last = self._last_ns.get(key)
                if last is not None and now - last < throttle_duration_sec * 1e9:
                    return False
                self._last_ns[key] = now
        self._logger.log(level, message)
        return True

    def debug(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.DEBUG, message, **kwargs)

    def info(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.INFO, message, **kwargs)

    def warning(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.WARNING, message, **kwargs)

    warn = warning

    def error(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.ERROR, message, **kwargs)

    def fatal(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.CRITICAL, message, **kwargs)
