"""rclpy/rclpy/callback_groups.py (Jazzy): CallbackGroup, ReentrantCallbackGroup, MutuallyExclusiveCallbackGroup.

Modelled because it decides what an executor may run: a node's entities land in its default
group (``Node.default_callback_group``, mutually exclusive) unless given another, and the
executor holds an entity's group from ``beginning_execution`` until its callback returns -- for
a coroutine callback, until the coroutine finishes (executors.py ``_make_handler``: ``await
call_coroutine(...)`` then ``finally: entity.callback_group.ending_execution(entity)``). So while
an async service waits in a mutually exclusive group, no timer, guard condition, subscription or
client response of that group runs.
"""

from __future__ import annotations

import threading
import weakref
from typing import Any


class CallbackGroup:
    def __init__(self) -> None:
        self.type = None
        self.entities: set[weakref.ref[Any]] = set()

    def add_entity(self, entity: Any) -> None:
        self.entities.add(weakref.ref(entity))

    def has_entity(self, entity: Any) -> bool:
        return weakref.ref(entity) in self.entities

    def can_execute(self, entity: Any) -> bool:
        raise NotImplementedError()

    def beginning_execution(self, entity: Any) -> bool:
        raise NotImplementedError()

    def ending_execution(self, entity: Any) -> None:
        raise NotImplementedError()


class ReentrantCallbackGroup(CallbackGroup):
    """Allow callbacks to be executed in parallel without restriction."""

    def can_execute(self, entity: Any) -> bool:
        return True

    def beginning_execution(self, entity: Any) -> bool:
        return True

    def ending_execution(self, entity: Any) -> None:
        pass


class MutuallyExclusiveCallbackGroup(CallbackGroup):
    """Allow only one callback to be executing at a time."""

    def __init__(self) -> None:
        super().__init__()
        self._active_entity: Any = None
        self._lock = threading.Lock()

    def can_execute(self, entity: Any) -> bool:
        with self._lock:
            assert weakref.ref(entity) in self.entities
            return self._active_entity is None

    def beginning_execution(self, entity: Any) -> bool:
        with self._lock:
            assert weakref.ref(entity) in self.entities
            if self._active_entity is None:
                self._active_entity = entity
                return True
        return False

    def ending_execution(self, entity: Any) -> None:
        with self._lock:
            assert self._active_entity == entity
            self._active_entity = None
