"""Fixtures for the vt_overlay tests (helpers and constants: overlay_testkit.py, importable from here)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from overlay_testkit import BENCH_URDF, bench_rig_text


@pytest.fixture
def bench_rig(tmp_path: Path) -> Path:
    (tmp_path / 'bench.urdf').write_text(BENCH_URDF)
    path = tmp_path / 'rig.yaml'
    path.write_text(bench_rig_text())
    return path


@pytest.fixture
def write_rig(tmp_path: Path):
    """Write a bench rig with some blocks replaced; returns its path."""
    (tmp_path / 'bench.urdf').write_text(BENCH_URDF)

    def write(name: str = 'rig.yaml', **overrides: str) -> Path:
        path = tmp_path / name
        path.write_text(bench_rig_text(**overrides))
        return path

    return write
