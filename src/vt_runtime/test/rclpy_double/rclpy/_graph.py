"""Double-only: the in-process stand-in for DDS discovery and delivery.

Matching follows the DDS request-vs-offered rules rclpy users meet (ROS 2 docs, "Quality of
Service settings", QoS compatibilities): a RELIABLE subscription needs a RELIABLE publisher
(a BEST_EFFORT subscription matches both); a TRANSIENT_LOCAL subscription needs a
TRANSIENT_LOCAL publisher, and then receives the publisher's last ``depth`` messages when it
joins late.
"""

from __future__ import annotations

import collections
import threading
from typing import Any

from rclpy.qos import DurabilityPolicy, ReliabilityPolicy


def compatible(offered: Any, requested: Any) -> bool:
    if requested.reliability == ReliabilityPolicy.RELIABLE and offered.reliability != ReliabilityPolicy.RELIABLE:
        return False
    return not (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
                and offered.durability != DurabilityPolicy.TRANSIENT_LOCAL)


class Graph:
    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.publishers: list[Any] = []
        self.subscriptions: list[Any] = []
        self.services: dict[str, Any] = {}
        self.history: dict[int, collections.deque] = {}

    def add_publisher(self, publisher: Any) -> None:
        with self.lock:
            self.publishers.append(publisher)
            self.history[id(publisher)] = collections.deque(maxlen=max(publisher.qos_profile.depth, 1))

    def add_subscription(self, subscription: Any) -> None:
        with self.lock:
            self.subscriptions.append(subscription)
            if subscription.qos_profile.durability != DurabilityPolicy.TRANSIENT_LOCAL:
                return
            for publisher in self.publishers:
                if self._matches(publisher, subscription) and \
                        publisher.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                    for msg in self.history[id(publisher)]:
                        subscription._deliver(msg)

    def remove(self, entity: Any) -> None:
        with self.lock:
            for bucket in (self.publishers, self.subscriptions):
                if entity in bucket:
                    bucket.remove(entity)
            for name, service in list(self.services.items()):
                if service is entity:
                    del self.services[name]

    def _matches(self, publisher: Any, subscription: Any) -> bool:
        return (publisher.topic_name == subscription.topic_name and publisher.msg_type is subscription.msg_type
                and compatible(publisher.qos_profile, subscription.qos_profile))

    def topic_names_and_types(self) -> list[tuple[str, list[str]]]:
        """What discovery knows: every topic with an endpoint, with its types (sorted, as rcl returns)."""
        from rclpy.serialization import type_name

        with self.lock:
            found: dict[str, set[str]] = collections.defaultdict(set)
            for entity in (*self.publishers, *self.subscriptions):
                found[entity.topic_name].add(type_name(entity.msg_type))
        return [(topic, sorted(types)) for topic, types in sorted(found.items())]

    def matched_subscriptions(self, publisher: Any) -> list[Any]:
        with self.lock:
            return [s for s in self.subscriptions if self._matches(publisher, s)]

    def publish(self, publisher: Any, msg: Any) -> None:
        with self.lock:
            self.history[id(publisher)].append(msg)
            targets = self.matched_subscriptions(publisher)
        for subscription in targets:
            subscription._deliver(msg)
