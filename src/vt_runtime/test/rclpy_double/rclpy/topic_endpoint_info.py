"""rclpy/rclpy/topic_endpoint_info.py: TopicEndpointInfo (the double keeps what the adapter reads)."""

from __future__ import annotations

from typing import Any


class TopicEndpointInfo:
    """A discovered endpoint; rclpy's also has node name, namespace, type, GID and endpoint kind."""

    def __init__(self, topic_name: str, qos_profile: Any) -> None:
        self.topic_name = topic_name
        self.qos_profile = qos_profile
