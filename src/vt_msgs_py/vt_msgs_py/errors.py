"""One root for every error the workspace raises on purpose.

Callers that want to survive any of our failures catch :class:`VtError`; everything that is
not a ``VtError`` is a bug. Each subclass builds its message from the offending value, so the
text alone tells a user which file, field or byte was wrong.
"""

from __future__ import annotations

from typing import Any


class VtError(Exception):
    """Root of every deliberate error in the Visible Touch workspace.

    Errors cross process boundaries (replay and export workers send them back to the parent).
    Pickle rebuilds an exception by calling its class with ``args``, which holds only the built
    message, so a subclass whose ``__init__`` takes its parts (``ConfigError(source, field,
    problem)``) could not be unpickled: the worker pool's result thread died on it and the
    parent waited forever. Every subclass is therefore rebuilt from its message and attributes,
    without calling ``__init__`` again.
    """

    def __reduce__(self) -> tuple[Any, ...]:
        return _rebuild, (type(self), self.args, self.__dict__)


def _rebuild(cls: type[VtError], args: tuple[Any, ...], state: dict[str, Any]) -> VtError:
    error = cls.__new__(cls)
    error.args = args
    error.__dict__.update(state)
    return error


class ConfigError(VtError):
    """A configuration file or parameter is wrong; the message names file, field and value."""

    def __init__(self, source: str, field: str, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        where = f'{source}: {field}' if field else source
        super().__init__(f'{where}: {problem}')


class ConversionError(VtError):
    """A message cannot be turned into an array (or back): wrong encoding, size or values."""


class BagError(VtError):
    """A recording cannot be read or written; the message names the file."""
