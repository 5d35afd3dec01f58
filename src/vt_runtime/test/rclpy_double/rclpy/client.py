"""rclpy/rclpy/client.py: Client.call_async(request) -> Future, service_is_ready(), srv_name."""

from __future__ import annotations

from typing import Any

from rclpy.task import Future


class Client:
    def __init__(self, graph: Any, srv_type: Any, srv_name: str, qos_profile: Any) -> None:
        self._graph = graph
        self.srv_type = srv_type
        self._srv_name = srv_name
        self.qos_profile = qos_profile

    @property
    def srv_name(self) -> str:
        return self._srv_name

    def service_is_ready(self) -> bool:
        return self._srv_name in self._graph.services

    def call_async(self, request: Any) -> Future:
        if not isinstance(request, self.srv_type.Request):
            raise TypeError(f'Request must be instance of {self.srv_type.Request}, got {type(request)}')
        future = Future()
        service = self._graph.services.get(self._srv_name)
        if service is not None:
            service._requests.append((request, future))
        return future

    def destroy(self) -> None:
        pass
