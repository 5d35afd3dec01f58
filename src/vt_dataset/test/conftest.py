"""Shared fixtures: a synthetic rig and scripted recordings whose every derived number is known."""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_dataset.export import ExportOptions
from vt_dataset.synthetic import ARM_JOINTS, ScriptedDemo, write_demo, write_rig

#: grasp closes at 2.05 s and opens at 3.45 s: closure > 0.5 (contact) for t in (2.15, 3.55).
GOOD = ScriptedDemo(duration=4.0, idle_s=1.0, close_s=2.05, open_s=3.45)
STILL = ScriptedDemo(duration=3.0, idle_s=5.0, close_s=1.0, open_s=2.0)          # never moves
NO_GRASP = ScriptedDemo(duration=3.0, idle_s=0.5, close_s=None, open_s=None)     # never closes
SHORT = ScriptedDemo(duration=3.0, idle_s=1.0, move_until=1.3, close_s=2.0, open_s=2.5)  # 3 moving steps


@pytest.fixture(scope='session')
def rig_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp('rig')
    write_rig(folder)
    return folder


@pytest.fixture(scope='session')
def demos(rig_dir: Path) -> dict[str, Path]:
    """Recordings: two accepted episodes of two tasks, and three rejected ones."""
    root = rig_dir / 'demos'
    return {
        'good_cube': write_demo(root / 'episode_0000', GOOD, task='pick up the cube', operator='alice'),
        'good_tube': write_demo(root / 'episode_0001', GOOD, task='transfer the tube', operator='bob'),
        'still': write_demo(root / 'episode_0002', STILL, task='transfer the tube'),
        'no_grasp': write_demo(root / 'episode_0003', NO_GRASP, task='pick up the cube'),
        'short': write_demo(root / 'episode_0004', SHORT, task='pick up the cube'),
    }


@pytest.fixture(scope='session')
def options(rig_dir: Path) -> ExportOptions:
    return ExportOptions(str(rig_dir / 'rig.yaml'), arm_joints=ARM_JOINTS, variants=('none', 'avg_arrow'))
