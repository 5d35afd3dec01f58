"""Without the 'cad' extra the package still imports, loads and checks pad files; building says what is missing.

Runs in a fresh interpreter where importing manifold3d (or trimesh) fails, as on a machine
without the extra.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from vt_msgs_py.testing import REPO_ROOT

SCRIPT = """
import sys
sys.modules[{blocked!r}] = None  # importing it now raises ImportError
from vt_pad_mold.cli import main
from vt_pad_mold.config import load_pad
from vt_pad_mold.checks import check_fit
from vt_pad_mold.errors import CadUnavailableError
from vt_pad_mold.parts import build_parts
spec = load_pad({pad!r})
check_fit(spec)
assert main(['check', {pad!r}]) == 0
try:
    build_parts(spec)
except CadUnavailableError as exc:
    print('REFUSED:', exc)
"""


@pytest.mark.parametrize('blocked', ['manifold3d', 'trimesh'])
def test_works_without_the_cad_extra_until_geometry_is_built(blocked: str):
    pad = str(REPO_ROOT / 'config' / 'pad' / 'pad_3x3.yaml')
    done = subprocess.run([sys.executable, '-c', SCRIPT.format(blocked=blocked, pad=pad)], capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert 'pad_3x3.yaml: OK' in done.stdout
    assert "REFUSED: building pad-mold geometry needs the optional 'cad' extra of vt_pad_mold" in done.stdout
    assert f"cannot import {blocked!r}" in done.stdout
