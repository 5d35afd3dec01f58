"""Shared fixtures: the simulated rig built from the checkout's rig file and URDF."""

from __future__ import annotations

import os

os.environ.setdefault('MUJOCO_GL', 'egl')  # before anything imports mujoco

import pytest

from vt_sim.model import SimRig
from vt_sim.paths import default_rig_file


@pytest.fixture(scope='session')
def rig_file():
    return default_rig_file()


@pytest.fixture
def sim(rig_file) -> SimRig:
    """A fresh rig at its home pose (cheap: about 20 ms to build)."""
    return SimRig.from_rig_file(rig_file)
