"""``launch.substitutions`` subset: LaunchConfiguration (signature as in jazzy)."""

from __future__ import annotations

from typing import Any


class SubstitutionFailure(RuntimeError):  # noqa: N818 - launch's own name
    """``launch.substitutions.substitution_failure.SubstitutionFailure``."""


class LaunchConfiguration:
    """``LaunchConfiguration(variable_name, *, default=None)``; ``perform(context)`` -> str."""

    def __init__(self, variable_name: str, *, default: Any = None) -> None:
        self.variable_name = variable_name
        self.default = default

    def perform(self, context: Any) -> str:
        if self.variable_name in context.launch_configurations:
            return context.launch_configurations[self.variable_name]
        if self.default is None:
            raise SubstitutionFailure(f"launch configuration '{self.variable_name}' does not exist")
        return str(self.default)
