"""Test double of the ``launch`` subset that ``graph.launch.py`` uses (ros2/launch, jazzy).

Names and signatures as in ``launch/launch/launch_description.py``,
``launch/launch/launch_context.py``, ``launch/launch/actions/declare_launch_argument.py``,
``launch/launch/actions/opaque_function.py`` and ``launch/launch/substitutions/launch_configuration.py``;
behaviour only as far as a launch service exercises it for that file: the service stores the
``name:=value`` arguments in ``LaunchContext.launch_configurations`` and executes the entities in
order, and an ``OpaqueFunction`` returns further entities.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class LaunchContext:
    """``launch.LaunchContext``: here only ``launch_configurations``."""

    def __init__(self, *, argv: Iterable[str] | None = None, noninteractive: bool = False) -> None:
        self.argv = list(argv or [])
        self.noninteractive = noninteractive
        self._launch_configurations: dict[str, str] = {}

    @property
    def launch_configurations(self) -> dict[str, str]:
        return self._launch_configurations


class LaunchDescription:
    """``launch.LaunchDescription(initial_entities=None, *, deprecated_reason=None)``."""

    def __init__(self, initial_entities: Iterable[Any] | None = None, *, deprecated_reason: str | None = None) -> None:
        self._entities = list(initial_entities or [])
        self._deprecated_reason = deprecated_reason

    @property
    def entities(self) -> list[Any]:
        return self._entities


def run(description: LaunchDescription, arguments: dict[str, str]) -> list[Any]:
    """What ``ros2 launch PKG FILE name:=value ...`` does with the description, up to starting processes:
    the entities executed in order (recursively), returning the processes (Node actions) it would start."""
    context = LaunchContext()
    context.launch_configurations.update(arguments)
    started: list[Any] = []
    pending = list(description.entities)
    while pending:
        entity = pending.pop(0)
        produced = entity.execute(context)
        if produced:
            pending[:0] = list(produced)
        if getattr(entity, 'is_process', False):
            started.append(entity)
    return started
