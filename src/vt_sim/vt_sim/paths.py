"""Where the sim finds its default rig file and data, in a checkout and in a colcon install."""

from __future__ import annotations

from pathlib import Path

#: The checkout root when vt_sim runs from the source tree (editable install): src/vt_sim/vt_sim/ -> ../../..
_CHECKOUT = Path(__file__).resolve().parents[3]
_PACKAGE_DATA = Path(__file__).resolve().parent / 'data'


def workspace_root() -> Path:
    """The workspace checkout this module runs from (the directory holding ``config/rig``)."""
    return _CHECKOUT


def default_rig_file() -> Path:
    """``config/rig/sim_xarm7.yaml`` of the checkout."""
    return _CHECKOUT / 'config' / 'rig' / 'sim_xarm7.yaml'


def default_scale_file() -> Path:
    """The per-channel scale of the simulated pads (``vt-sim make-scale`` writes it), package data."""
    return _PACKAGE_DATA / 'sim_scale.yaml'
