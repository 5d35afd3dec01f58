"""A node logger with rclpy's call shape and rules (``throttle_duration_sec``, ``skip_first``, ``once``,
one severity per call site) on Python logging.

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
    """``get_logger()`` of the in-process runtime: one Python logger per node, named ``vt.<node>``.

    It keeps rclpy's rules (``rclpy/impl/rcutils_logger.py``), so a test fails where the robot
    would: every call site (function, file, line and bytecode offset, rclpy's ``CallerId``) has one
    severity and one set of filters (``throttle_duration_sec``, ``skip_first``, ``once``, applied
    in that order), and calling it with another severity, other filters or another throttle period
    raises ``ValueError``, an unknown keyword ``TypeError``. Unlike rclpy's, the throttle runs on
    the node's clock (module docstring).
    """

    def __init__(self, node_name: str, now_ns: Callable[[], int]) -> None:
        self._logger = logging.getLogger(f'vt.{node_name.strip("/").replace("/", ".") or "node"}')
        self._now_ns = now_ns
        self._lock = threading.Lock()
        self._sites: dict[tuple[str, str, int, int], _Site] = {}

    @property
    def name(self) -> str:
        return self._logger.name

    def _emit(self, level: int, message: str, *, throttle_duration_sec: float | None = None,
              throttle_time_source_type: str = 'RCUTILS_STEADY_TIME', skip_first: bool = False,
              once: bool = False) -> bool:
        if throttle_time_source_type != 'RCUTILS_STEADY_TIME':
            raise ValueError(f'throttle_time_source_type {throttle_time_source_type!r}: only RCUTILS_STEADY_TIME is supported')
        caller = sys._getframe(2)  # the caller of debug()/info()/warning()/error()/fatal()
        key = (caller.f_code.co_name, caller.f_code.co_filename, caller.f_lineno, caller.f_lasti)
        filters = (throttle_duration_sec or None, bool(skip_first), bool(once))
        with self._lock:
            site = self._sites.get(key)
            if site is None:
                site = self._sites[key] = _Site(level, filters)
            elif site.level != level:
                raise ValueError(f'Logger severity cannot be changed between calls ({caller.f_code.co_filename}:'
                                 f'{caller.f_lineno} logs at {logging.getLevelName(site.level)}, now at'
                                 f' {logging.getLevelName(level)}: rclpy raises this on the robot)')
            elif site.filters != filters:
                raise ValueError(f'Requested logging filters cannot be changed between calls ({caller.f_code.co_filename}:'
                                 f'{caller.f_lineno}: {site.filters} then {filters}; rclpy raises this on the robot)')
            if not site.should_log(self._now_ns()):
                return False
        self._logger.log(level, message)
        return True

    def debug(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.DEBUG, message, **kwargs)

    def info(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.INFO, message, **kwargs)

    def warning(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.WARNING, message, **kwargs)

    def warn(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.WARNING, message, **kwargs)

    def error(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.ERROR, message, **kwargs)

    def fatal(self, message: str, **kwargs: Any) -> bool:
        return self._emit(logging.CRITICAL, message, **kwargs)


class _Site:
    """One call site's severity, filters and their state (rclpy's per-``CallerId`` context)."""

    __slots__ = ('filters', 'last_ns', 'level', 'logged', 'skipped')

    def __init__(self, level: int, filters: tuple[float | None, bool, bool]) -> None:
        self.level, self.filters = level, filters
        self.last_ns: int | None = None
        self.skipped = self.logged = False

    def should_log(self, now_ns: int) -> bool:
        """rclpy's filters in its order (throttle, skip_first, once): the first that says no ends the
        check, the ones before it have updated their state (a throttle restarts even for a line that
        ``once`` then stops), as in rclpy."""
        period, skip_first, once = self.filters
        if period:
            # a clock stepped back (the real-time executor's is the system clock) does not silence it
            if self.last_ns is not None and self.last_ns <= now_ns < self.last_ns + period * 1e9:
                return False
            self.last_ns = now_ns
        if skip_first and not self.skipped:
            self.skipped = True
            return False
        if once:
            if self.logged:
                return False
            self.logged = True
        return True
