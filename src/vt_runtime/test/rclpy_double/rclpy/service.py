"""rclpy/rclpy/service.py: Service(srv_type, srv_name, callback); the executor calls
``callback(request, srv_type.Response())`` and awaits it if it is a coroutine function."""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import Any


class Service:
    def __init__(self, graph: Any, srv_type: Any, srv_name: str, callback: Callable[..., Any],
                 qos_profile: Any) -> None:
        self._graph = graph
        self.srv_type = srv_type
        self._srv_name = srv_name
        self.callback = callback
        self.qos_profile = qos_profile
        self._requests: collections.deque = collections.deque()

    @property
    def srv_name(self) -> str:
        return self._srv_name

    def destroy(self) -> None:
        self._graph.remove(self)
