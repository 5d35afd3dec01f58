"""rclpy/rclpy/impl/rcutils_logger.py: RcutilsLogger.debug/info/warning/error/fatal(message, **kwargs).

As in Jazzy's: kwargs are rcutils' filters (``throttle_duration_sec``, ``throttle_time_source_type``,
``skip_first``, ``once``; anything else is a ``TypeError``), and each call site (its ``CallerId``:
function, file, line, bytecode offset) gets one context on its first call: the same site called
with another severity or other filters raises ``ValueError``. Filters run in rclpy's order
(throttle on ``time.monotonic``, skip_first, once). The double records every emitted line in
``records``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

_FILTER_KEYS = ('throttle_duration_sec', 'throttle_time_source_type', 'skip_first', 'once')


class RcutilsLogger:
    def __init__(self, name: str = '') -> None:
        self.name = name
        self.records: list[tuple[str, str]] = []
        self._contexts: dict[tuple[str, str, int, int], dict[str, Any]] = {}

    def _log(self, severity: str, message: str, **kwargs: Any) -> bool:
        unknown = set(kwargs) - set(_FILTER_KEYS)
        if unknown:
            raise TypeError(f'invalid keyword arguments: {sorted(unknown)}')
        frame = sys._getframe(2)  # the caller of debug()/info()/...: rclpy's _find_caller
        caller = (frame.f_code.co_name, frame.f_code.co_filename, frame.f_lineno, frame.f_lasti)
        filters = {key: kwargs[key] for key in ('throttle_duration_sec', 'skip_first', 'once') if kwargs.get(key)}
        context = self._contexts.get(caller)
        if context is None:
            context = self._contexts[caller] = {'severity': severity, 'filters': filters, 'last': 0.0,
                                                'skipped': False, 'logged': False}
        elif context['severity'] != severity:
            raise ValueError('Logger severity cannot be changed between calls.')
        elif context['filters'] != filters:
            raise ValueError('Requested logging filters cannot be changed between calls.')
        if 'throttle_duration_sec' in filters:
            now = time.monotonic()
            if now < context['last'] + filters['throttle_duration_sec']:
                return False
            context['last'] = now
        if 'skip_first' in filters and not context['skipped']:
            context['skipped'] = True
            return False
        if 'once' in filters:
            if context['logged']:
                return False
            context['logged'] = True
        self.records.append((severity, message))
        return True

    def debug(self, message: str, **kwargs: Any) -> bool:
        return self._log('DEBUG', message, **kwargs)

    def info(self, message: str, **kwargs: Any) -> bool:
        return self._log('INFO', message, **kwargs)

    def warning(self, message: str, **kwargs: Any) -> bool:
        return self._log('WARN', message, **kwargs)

    def warn(self, message: str, **kwargs: Any) -> bool:
        return self._log('WARN', message, **kwargs)

    def error(self, message: str, **kwargs: Any) -> bool:
        return self._log('ERROR', message, **kwargs)

    def fatal(self, message: str, **kwargs: Any) -> bool:
        return self._log('FATAL', message, **kwargs)
