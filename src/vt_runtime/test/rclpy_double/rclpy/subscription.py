"""rclpy/rclpy/subscription.py: Subscription(msg_type, topic_name, callback, qos_profile, raw)."""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import Any


class Subscription:
    def __init__(self, graph: Any, msg_type: type, topic: str, callback: Callable[[Any], Any],
                 qos_profile: Any, raw: bool = False) -> None:
        self._graph = graph
        self.raw = raw
        self.msg_type = msg_type
        self._topic = topic
        self.callback = callback
        self.qos_profile = qos_profile
        # keep-last history depth, as the middleware queue would hold
        self._queue: collections.deque = collections.deque(maxlen=max(qos_profile.depth, 1))
        self._wake: Callable[[], None] | None = None

    @property
    def topic_name(self) -> str:
        return self._topic

    def _deliver(self, msg: Any) -> None:
        if self.raw:  # what the middleware hands a raw=True subscription: the serialized message
            from rclpy.serialization import serialize_message

            msg = serialize_message(msg)
        self._queue.append(msg)
        if self._wake is not None:
            self._wake()

    def destroy(self) -> None:
        self._graph.remove(self)
