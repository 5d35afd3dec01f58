"""rclpy/rclpy/context.py: Context(init, ok, shutdown, try_shutdown, on_shutdown).

The double's context also holds the in-process graph (``_graph``): what DDS discovery
would connect, with QoS request-vs-offered matching (see :mod:`rclpy._graph`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from rclpy._graph import Graph


class Context:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._ok = False
        self._callbacks: list[Callable[[], None]] = []
        self._graph = Graph()
        self.args: list[str] = []
        self.domain_id: int | None = None
        self.signal_handler_options = None

    # context.py: def init(self, args: Optional[List[str]] = None, *, initialize_logging=True, domain_id=None)
    def init(self, args: list[str] | None = None, *, initialize_logging: bool = True,
             domain_id: int | None = None) -> None:
        with self._lock:
            if self._ok:
                raise RuntimeError('Context.init() must only be called once')
            self._ok = True
        self.args = list(args or [])
        self.domain_id = domain_id

    def ok(self) -> bool:
        with self._lock:
            return self._ok

    def shutdown(self) -> None:
        with self._lock:
            if not self._ok:
                raise RuntimeError('Context must be initialized before it can be shutdown')
            self._ok = False
            callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback()

    def try_shutdown(self) -> None:
        with self._lock:
            was_ok = self._ok
        if was_ok:
            self.shutdown()

    def on_shutdown(self, callback: Callable[[], None]) -> None:
        with self._lock:
            self._callbacks.append(callback)
