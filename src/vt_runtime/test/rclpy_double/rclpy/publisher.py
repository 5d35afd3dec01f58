"""rclpy/rclpy/publisher.py: Publisher.publish(msg), get_subscription_count(), topic_name, qos_profile.

``publish`` refuses anything that is not an instance of ``msg_type`` (or bytes), exactly as
rclpy's: ``TypeError('Expected {}, got {}')``.
"""

from __future__ import annotations

from typing import Any


class Publisher:
    def __init__(self, graph: Any, msg_type: type, topic: str, qos_profile: Any) -> None:
        self._graph = graph
        self.msg_type = msg_type
        self._topic = topic
        self.qos_profile = qos_profile
        self.published: list[Any] = []  # double-only: what went out

    def publish(self, msg: Any) -> None:
        if not isinstance(msg, self.msg_type):
            raise TypeError(f'Expected {self.msg_type}, got {type(msg)}')
        self.published.append(msg)
        self._graph.publish(self, msg)

    def get_subscription_count(self) -> int:
        return len(self._graph.matched_subscriptions(self))

    @property
    def topic_name(self) -> str:
        return self._topic

    def destroy(self) -> None:
        self._graph.remove(self)
