"""The package's own failures; both are :class:`~vt_msgs_py.errors.VtError` like every deliberate error.

Bad pad files and layouts that do not fit are :class:`~vt_msgs_py.errors.ConfigError` (file, field,
numbers); these cover what is left: a missing optional dependency, geometry that came out wrong
even though the inputs passed every check, and an output that cannot be written.
"""

from __future__ import annotations

from vt_msgs_py.errors import VtError


class CadUnavailableError(VtError):
    """Geometry was requested but the optional ``cad`` extra is not installed."""

    def __init__(self, missing: str) -> None:
        self.missing = missing
        super().__init__(
            f"building pad-mold geometry needs the optional 'cad' extra of vt_pad_mold "
            f"(pip install 'vt_pad_mold[cad]', i.e. manifold3d and trimesh); cannot import {missing!r}"
        )


class GeometryError(VtError):
    """A generated solid failed its own check (empty, not manifold, cavity off its position)."""


class OutputError(VtError):
    """An output file (STL, PNG, sheet) could not be written; the message names it."""
