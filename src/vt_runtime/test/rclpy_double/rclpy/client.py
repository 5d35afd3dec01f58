"""rclpy/rclpy/client.py: Client.call_async(request) -> Future, service_is_ready(), srv_name.

The response reaches the caller's future when the executor takes it from the client (as rclpy's
``_take_client`` does), so only while the client's callback group can execute.
"""

from __future__ import annotations

import collections
from typing import Any

from rclpy.task import Future


class Client:
    def __init__(self, graph: Any, srv_type: Any, srv_name: str, qos_profile: Any) -> None:
        self._graph = graph
        self.srv_type = srv_type
        self._srv_name = srv_name
        self.qos_profile = qos_profile
        #: (caller's future, the service's answer) waiting to be taken by the executor
        self._responses: collections.deque = collections.deque()
        self._wake: Any = None

    @property
    def srv_name(self) -> str:
        return self._srv_name

    def service_is_ready(self) -> bool:
        return self._srv_name in self._graph.services

    def call_async(self, request: Any) -> Future:
        if not isinstance(request, self.srv_type.Request):
            raise TypeError(f'Request must be instance of {self.srv_type.Request}, got {type(request)}')
        future = Future()
        answer = Future()
        answer.add_done_callback(lambda done: self._respond(future, done))
        service = self._graph.services.get(self._srv_name)
        if service is not None:
            service._requests.append((request, answer))
        return future

    def _respond(self, future: Future, answer: Future) -> None:
        self._responses.append((future, answer))
        if self._wake is not None:
            self._wake()

    def destroy(self) -> None:
        pass
