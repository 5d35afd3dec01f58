"""One root for every error the workspace raises on purpose.

Callers that want to survive any of our failures catch :class:`VtError`; everything that is
not a ``VtError`` is a bug. Each subclass builds its message from the offending value, so the
text alone tells a user which file, field or byte was wrong.
"""

from __future__ import annotations


class VtError(Exception):
    """Root of every deliberate error in the Visible Touch workspace."""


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
