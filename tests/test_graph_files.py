"""Every shipped graph file validates: its packages, executables and parameter files exist."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
GRAPHS = sorted((REPO / 'config' / 'graph').glob('*.yaml'))
VT_GRAPH = Path(sys.executable).with_name('vt-graph')


def test_there_are_graph_files():
    names = {g.name for g in GRAPHS}
    assert {'robot.yaml', 'sim_demo.yaml', 'replay_sample.yaml'} <= names


@pytest.mark.parametrize('graph', GRAPHS, ids=lambda p: p.name)
def test_graph_file_validates(graph: Path):
    result = subprocess.run([str(VT_GRAPH), 'check', '--no-spawn', str(graph)], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'OK' in result.stdout


def test_a_misspelt_executable_is_refused_naming_file_and_field(tmp_path: Path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('nodes:\n  - {package: vt_overlay, executable: overlay, name: overlay}\n')
    result = subprocess.run([str(VT_GRAPH), 'check', '--no-spawn', str(bad)], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert "bad.yaml: nodes[0].executable: 'overlay' is not a node of package vt_overlay" in result.stderr
