"""``vt-policy run``: one in-process episode against a policy server, recorded."""

from __future__ import annotations

import json

from vt_msgs_py.bag import bag_info
from vt_policy_bridge.cli import main as vt_policy


def test_run_executes_steps_against_the_server_and_records(scripted, urdf_path, tmp_path, capsys):
    code = vt_policy(['run', '--port', str(scripted.port), '--urdf', str(urdf_path), '--task', 'lift',
                      '--steps', '12', '--record-dir', str(tmp_path)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary['step'] >= 12 and summary['task'] == 'lift'
    (folder,) = tmp_path.iterdir()
    assert bag_info(folder).topics['/vt/policy/commanded_pose'].count >= 12


def test_run_reports_an_unreachable_server(urdf_path, capsys):
    code = vt_policy(['run', '--port', '1', '--urdf', str(urdf_path), '--steps', '3', '--timeout-s', '1.5'])
    assert code == 1
    assert json.loads(capsys.readouterr().out)['step'] == 0
