"""rclpy/rclpy/client.py: Client.call_async(request) -> Future, service_is_ready(), srv_name,
remove_pending_request(future).

The response reaches the caller's future when the executor takes it from the client (as rclpy's
``_take_client`` does), so only while the client's callback group can execute. As in rclpy, the
client keeps each call's future in ``_pending_requests`` until then; a response to a request
removed from it is dropped (rclpy's executor catches the ``KeyError`` of ``get_pending_request``).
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
        #: sequence number -> the caller's future, until its response is taken (rclpy's own table)
        self._pending_requests: dict[int, Future] = {}
        self._sequence = 0

    @property
    def srv_name(self) -> str:
        return self._srv_name

    def service_is_ready(self) -> bool:
        return self._srv_name in self._graph.services

    def call_async(self, request: Any) -> Future:
        if not isinstance(request, self.srv_type.Request):
            raise TypeError(f'Request must be instance of {self.srv_type.Request}, got {type(request)}')
        future = Future()
        self._sequence += 1
        self._pending_requests[self._sequence] = future
        future.add_done_callback(self.remove_pending_request)
        answer = Future()
        answer.add_done_callback(lambda done: self._respond(future, done))
        service = self._graph.services.get(self._srv_name)
        if service is not None:
            service._requests.append((request, answer))
        return future

    def remove_pending_request(self, future: Future) -> None:
        for sequence, pending in self._pending_requests.items():
            if pending is future:
                del self._pending_requests[sequence]
                break

    def _respond(self, future: Future, answer: Future) -> None:
        self._responses.append((future, answer))
        if self._wake is not None:
            self._wake()

    def destroy(self) -> None:
        pass
