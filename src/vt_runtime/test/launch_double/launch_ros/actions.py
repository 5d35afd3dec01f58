"""``launch_ros.actions.Node`` (signature as in jazzy's ``launch_ros/actions/node.py``).

The double records its arguments; executing it is starting the process, which the test double of
the launch service counts (``is_process``).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class Node:
    """``Node(*, executable, package=None, name=None, namespace=None, exec_name=None, parameters=None,
    remappings=None, ros_arguments=None, arguments=None, **kwargs)``."""

    is_process = True

    def __init__(self, *, executable: str, package: str | None = None, name: str | None = None,
                 namespace: str | None = None, exec_name: str | None = None,
                 parameters: Iterable[Any] | None = None, remappings: Iterable[tuple[str, str]] | None = None,
                 ros_arguments: Iterable[str] | None = None, arguments: Iterable[str] | None = None,
                 **kwargs: Any) -> None:
        self.arguments = {'package': package, 'executable': executable, 'name': name, 'namespace': namespace,
                          'parameters': list(parameters) if parameters is not None else None,
                          'remappings': list(remappings) if remappings is not None else None, **kwargs}
        extra = {'exec_name': exec_name, 'ros_arguments': ros_arguments, 'arguments': arguments}
        self.arguments.update({key: value for key, value in extra.items() if value is not None})

    def execute(self, context: Any) -> None:
        return None
