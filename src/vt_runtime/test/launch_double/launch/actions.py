"""``launch.actions`` subset: DeclareLaunchArgument, OpaqueFunction (signatures as in jazzy)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any


class DeclareLaunchArgument:
    """``DeclareLaunchArgument(name, *, default_value=None, description=None, choices=None, **kwargs)``.

    Executing it fails, as the real action does, when the argument was not given and has no default.
    """

    def __init__(self, name: str, *, default_value: Any = None, description: str | None = None,
                 choices: list[str] | None = None, **kwargs: Any) -> None:
        self.name = name
        self.default_value = default_value
        self.description = description
        self.choices = choices

    def execute(self, context: Any) -> None:
        if self.name not in context.launch_configurations:
            if self.default_value is None:
                raise RuntimeError(f"Required launch argument '{self.name}' (description: '{self.description}') "
                                   'was not provided')
            context.launch_configurations[self.name] = str(self.default_value)
        value = context.launch_configurations[self.name]
        if self.choices is not None and value not in self.choices:
            raise RuntimeError(f"Argument '{self.name}' provided value '{value}' is not valid")
        return None


class OpaqueFunction:
    """``OpaqueFunction(*, function, args=None, kwargs=None, **left_over_kwargs)``."""

    def __init__(self, *, function: Callable[..., Any], args: Iterable[Any] | None = None,
                 kwargs: dict[str, Any] | None = None, **left_over_kwargs: Any) -> None:
        if not callable(function):
            raise TypeError(f"OpaqueFunction expected a callable for 'function', got '{type(function)}'")
        self._function = function
        self._args = list(args or [])
        self._kwargs = dict(kwargs or {})

    def execute(self, context: Any) -> list[Any] | None:
        return self._function(context, *self._args, **self._kwargs)
