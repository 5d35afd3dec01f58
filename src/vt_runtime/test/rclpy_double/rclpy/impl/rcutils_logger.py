"""rclpy/rclpy/impl/rcutils_logger.py: RcutilsLogger.debug/info/warning/error/fatal(message, **kwargs).

kwargs are rcutils' features: ``throttle_duration_sec``, ``throttle_time_source_type``,
``skip_first``, ``once``. The double records every emitted line in ``records``.
"""

from __future__ import annotations

import time
from typing import Any


class RcutilsLogger:
    def __init__(self, name: str = '') -> None:
        self.name = name
        self.records: list[tuple[str, str]] = []
        self._once: set[tuple[str, str]] = set()
        self._last: dict[tuple[str, str], float] = {}

    def _log(self, severity: str, message: str, **kwargs: Any) -> bool:
        unknown = set(kwargs) - {'throttle_duration_sec', 'throttle_time_source_type', 'skip_first', 'once'}
        if unknown:
            raise TypeError(f'invalid keyword arguments: {sorted(unknown)}')
        key = (severity, message)
        if kwargs.get('once'):
            if key in self._once:
                return False
            self._once.add(key)
        period = kwargs.get('throttle_duration_sec')
        if period:
            now = time.monotonic()
            if key in self._last and now - self._last[key] < period:
                return False
            self._last[key] = now
        self.records.append((severity, message))
        return True

    def debug(self, message: str, **kwargs: Any) -> bool:
        return self._log('DEBUG', message, **kwargs)

    def info(self, message: str, **kwargs: Any) -> bool:
        return self._log('INFO', message, **kwargs)

    def warning(self, message: str, **kwargs: Any) -> bool:
        return self._log('WARN', message, **kwargs)

    warn = warning

    def error(self, message: str, **kwargs: Any) -> bool:
        return self._log('ERROR', message, **kwargs)

    def fatal(self, message: str, **kwargs: Any) -> bool:
        return self._log('FATAL', message, **kwargs)
