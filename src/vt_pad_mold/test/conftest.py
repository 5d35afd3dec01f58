"""Shared fixtures: the shipped pad files, and one real build of each (STL files on disk) per session.

Builds are session-scoped so every test reads the same written files; they take about a second each.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from vt_msgs_py.testing import REPO_ROOT
from vt_pad_mold.pipeline import BuildResult, build_pad

PAD_DIR = REPO_ROOT / 'config' / 'pad'
RIG = REPO_ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'


RIG_TEMPLATE = """
robot: {{robot_description: /robot_description, base_frame: link_base}}
sensor:
  layout: {layout}
  pads:
    - {{name: left, link: left_finger, color: [0, 200, 255]}}
cameras:
  - {{name: external, image_topic: /cam/image_raw, info_topic: /cam/camera_info, parent: link_base,
      xyz: [0, 0, 0], rpy: [0, 0, 0]}}
"""


@pytest.fixture
def make_rig(tmp_path: Path) -> Callable[[str], Path]:
    """Write a minimal valid rig file (``rig.yaml``) whose ``sensor.layout`` is the given YAML flow text."""

    def make(layout: str) -> Path:
        path = tmp_path / 'rig.yaml'
        path.write_text(RIG_TEMPLATE.format(layout=layout))
        return path

    return make


@pytest.fixture(scope='session')
def pad_dir() -> Path:
    return PAD_DIR


@pytest.fixture(scope='session')
def build_3x3(tmp_path_factory: pytest.TempPathFactory) -> BuildResult:
    """The paper's pad, magnet grid read from the rig file, with the preview."""
    return build_pad(PAD_DIR / 'pad_3x3.yaml', tmp_path_factory.mktemp('pad_3x3'), rig=RIG, preview=True)


@pytest.fixture(scope='session')
def build_4x4(tmp_path_factory: pytest.TempPathFactory) -> BuildResult:
    return build_pad(PAD_DIR / 'pad_4x4.yaml', tmp_path_factory.mktemp('pad_4x4'), preview=False)


@pytest.fixture(params=['3x3', '4x4'])
def built(request: pytest.FixtureRequest) -> BuildResult:
    """Each shipped pad, built."""
    return request.getfixturevalue(f'build_{request.param}')
