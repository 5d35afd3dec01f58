"""The magnet grid, read from the same ``sensor.layout`` block the rig file uses (DESIGN.md, **contract**).

A pad that is cast and the taxels that are drawn must not disagree, so there is exactly one
description of where the magnets are: the rig file's ``layout`` block, either copied into the pad
file (``layout: {rows: 3, cols: 3, pitch: 0.009}`` or ``layout: {positions: [[x, y, z], ...]}``,
metres, pad frame) or read from the rig itself (``--rig``, through ``vt_overlay.rig.load_rig``).
Semantics are DESIGN.md's: taxel ``i = r*cols + c`` sits at
``((c - (cols-1)/2) * pitch, (r - (rows-1)/2) * pitch, 0)``; explicit ``positions`` win over a grid.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.errors import ConfigError

_LOG = logging.getLogger('vt.pad_mold.layout')


@dataclasses.dataclass(frozen=True)
class Layout:
    """Magnet (= taxel) positions in taxel-index order, and where they were read."""

    #: (N, 3) positions in the pad frame, metres (DESIGN.md units).
    positions: np.ndarray
    rows: int | None
    cols: int | None
    #: file the layout came from, for error messages (``pad_3x3.yaml``, ``xarm7_d435.yaml``).
    source: str
    #: dotted field of the block in that file (``layout`` or ``sensor.layout``).
    field: str

    @property
    def count(self) -> int:
        return int(self.positions.shape[0])

    @property
    def xy_mm(self) -> np.ndarray:
        """(N, 2) magnet centres in the pad frame's x-y plane, millimetres (the CAD unit)."""
        return np.asarray(self.positions[:, :2], dtype=float) * 1000.0

    def describe(self) -> str:
        """``3x3 grid, 9 mm pitch`` or ``7 explicit positions``, for logs and the casting sheet."""
        if self.rows is not None and self.cols is not None:
            pitch = _grid_pitch_mm(self)
            return f'{self.rows}x{self.cols} grid, {pitch:g} mm pitch' if pitch else f'{self.rows}x{self.cols} grid'
        return f'{self.count} explicit positions'

    def same_as(self, other: Layout, tol_m: float = 1e-9) -> bool:
        """True when both put the same number of magnets at the same x-y places (metres, ``tol_m``)."""
        return self.count == other.count and bool(
            np.all(np.abs(self.positions[:, :2] - other.positions[:, :2]) <= tol_m)
        )


def _grid_pitch_mm(layout: Layout) -> float | None:
    xy = layout.xy_mm
    if layout.cols and layout.cols > 1:
        return round(float(xy[1, 0] - xy[0, 0]), 6)
    if layout.rows and layout.rows > 1 and layout.cols:
        return round(float(xy[layout.cols, 1] - xy[0, 1]), 6)
    return None


def grid_positions(rows: int, cols: int, pitch: float) -> np.ndarray:
    """DESIGN.md's grid: (rows*cols, 3) metres, taxel i = r*cols + c at ((c-(cols-1)/2)p, (r-(rows-1)/2)p, 0).

    :param pitch: centre-to-centre spacing, metres.
    """
    r, c = np.divmod(np.arange(rows * cols), cols)
    return np.stack([(c - (cols - 1) / 2) * pitch, (r - (rows - 1) / 2) * pitch, np.zeros(rows * cols)], axis=1)


def _integer(block: dict[str, Any], key: str, source: str, field: str) -> int:
    value = block.get(key)
    if value is None:
        raise ConfigError(source, f'{field}.{key}', 'missing (give rows, cols and pitch, or positions)')
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(source, f'{field}.{key}', f'expected an integer, got {value!r}')
    if value < 1:
        raise ConfigError(source, f'{field}.{key}', f'{value!r} is below 1')
    return value


def parse_layout(block: Any, source: str, field: str = 'layout') -> Layout:
    """Read a ``layout`` block with the rig file's field names, units (metres) and checks.

    :param block: the parsed YAML mapping.
    :param source: file name for error messages.
    :param field: dotted name of the block in that file.
    :raises ConfigError: naming ``source`` and ``field.key`` for any bad value.
    """
    if not isinstance(block, dict):
        raise ConfigError(source, field, f'expected a mapping (rows, cols, pitch or positions), got {block!r}')
    unknown = sorted(set(block) - {'rows', 'cols', 'pitch', 'positions'})
    if unknown:
        raise ConfigError(source, f'{field}.{unknown[0]}', 'unknown field (known: rows, cols, pitch, positions)')
    if block.get('positions') is not None:
        raw = block['positions']
        try:
            positions = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(source, f'{field}.positions', f'expected [[x, y, z], ...] in metres, got {raw!r}') from None
        if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
            raise ConfigError(source, f'{field}.positions', f'expected [[x, y, z], ...] in metres, got {raw!r}')
        if not np.isfinite(positions).all():
            raise ConfigError(source, f'{field}.positions', 'positions must be finite')
        layout = Layout(positions, None, None, source, field)
    else:
        rows = _integer(block, 'rows', source, field)
        cols = _integer(block, 'cols', source, field)
        pitch = block.get('pitch')
        if isinstance(pitch, bool) or not isinstance(pitch, (int, float)) or not math.isfinite(pitch):
            raise ConfigError(source, f'{field}.pitch', f'expected a finite number in metres, got {pitch!r}')
        if not 1e-5 <= pitch <= 1.0:
            raise ConfigError(source, f'{field}.pitch', f'{pitch!r} is outside [1e-05, 1] metres')
        layout = Layout(grid_positions(rows, cols, float(pitch)), rows, cols, source, field)
    _warn_depth(layout)
    return layout


def _warn_depth(layout: Layout) -> None:
    """The molds place every magnet at ``magnet.seat_depth_mm``; a layout z is only drawn, never cast."""
    z = layout.positions[:, 2]
    if np.any(np.abs(z) > 1e-9):
        _LOG.warning('%s: %s: the z of the positions (%s m) is ignored; the magnets are seated at '
                     'magnet.seat_depth_mm', layout.source, layout.field, np.unique(np.round(z, 6)).tolist())


def layout_from_rig(path: str | Path) -> Layout:
    """The ``sensor.layout`` of a rig file, loaded (and fully checked) by vt_overlay's rig loader.

    :raises ConfigError: whatever ``load_rig`` refuses, naming the rig file and field.
    """
    from vt_overlay.rig import load_rig  # the one rig parser; imported here so pad files need no rig

    rig = load_rig(path)
    sensor = rig.sensor
    layout = Layout(np.asarray(sensor.positions, dtype=float), sensor.rows, sensor.cols, rig.source.name,
                    'sensor.layout')
    _warn_depth(layout)
    return layout
