"""vt-graph end to end: real graph files, the real sample bag, real recordings, exit codes."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from vt_msgs_py.bag import bag_info
from vt_runtime.cli.graph_cli import build_parser, main

SAMPLE = Path(__file__).parents[3] / 'data' / 'sample'
MONITOR = '''\
nodes:
  - package: vt_runtime
    executable: topic_monitor
    name: monitor
    parameters:
      - {topics: [/joint_states], types: [sensor_msgs/msg/JointState], period_s: 0.5}
'''


def _graph(tmp_path: Path, text: str = MONITOR, name: str = 'g.yaml') -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_run_replays_and_records(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'rec'
    code = main(['run', str(_graph(tmp_path)), '--bag', str(SAMPLE), '--record', str(out), '--no-progress'])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert 'ran 1 node(s)' in printed and '/joint_states: 300 messages' in printed
    assert f'recorded {bag_info(out).message_count} messages to {out}' in printed
    recorded = bag_info(out)
    assert recorded.topics['/joint_states'].count == 300 and recorded.topics['/diagnostics'].count >= 6
    assert recorded.start_ns == bag_info(SAMPLE).start_ns  # on the bag's clock


def test_service_events_of_a_played_bag_are_recorded(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Service events rosbags cannot describe are recorded from the played bag's own schema."""
    from vt_msgs_py.testing import shared_data

    bag = shared_data('mcap/rosbag2_bag_with_topics_and_service_events')
    out = tmp_path / 'rec'
    code = main(['run', str(_graph(tmp_path)), '--bag', str(bag), '--record', str(out), '--no-progress'])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert 'FAILED' not in printed
    assert set(bag_info(out).topics) >= set(bag_info(bag).topics)


def test_run_without_a_bag_for_a_duration_with_a_param_override(tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'rec'
    code = main(['run', str(_graph(tmp_path)), '--duration', '2', '--param', 'monitor.period_s:=0.25',
                 '--record', str(out), '--no-progress'])
    assert code == 0, capsys.readouterr()
    assert bag_info(out).topics['/diagnostics'].count == 8  # 2 s / 0.25 s


def test_a_failing_callback_is_exit_code_1(tmp_path: Path, test_nodes_dist: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    graph = _graph(tmp_path, 'nodes: [{package: vt_testnodes, executable: failing_node, name: f}]')
    assert main(['run', str(graph), '--duration', '0.35', '--no-progress']) == 1
    assert 'FAILED f timer: RuntimeError: tick failed' in capsys.readouterr().out


@pytest.mark.parametrize(
    ('args', 'message'),
    [
        (['run', '{graph}'], 'without --bag a graph on the simulated clock needs --duration'),
        (['run', '{graph}', '--bag', '{tmp}/nothing'], 'nothing'),
        (['run', '{graph}', '--duration', '-1'], '--duration: -1.0 s is not positive'),
        (['run', '{graph}', '--duration', '1', '--param', 'ghost.x:=1'], "no node 'ghost'"),
        (['run', '{graph}', '--duration', '1', '--param', 'monitor.period_s:=fast'],
         "node 'monitor' parameters: period_s"),
        (['run', '{graph}', '--duration', '1', '--record', '{tmp}'], 'exists and is not empty'),
        (['check', '{tmp}/missing.yaml'], 'cannot read the graph file'),
    ],
)
def test_bad_arguments_and_configs_are_exit_code_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                   args: list[str], message: str) -> None:
    graph = _graph(tmp_path)
    argv = [a.format(graph=graph, tmp=tmp_path) for a in args]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_argparse_errors_are_exit_code_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as excinfo:
        main(['run'])
    assert excinfo.value.code == 2
    with pytest.raises(SystemExit) as excinfo:
        main(['frobnicate', 'x'])
    assert excinfo.value.code == 2


def test_check_prints_nodes_topics_and_qos(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    graph = _graph(tmp_path, MONITOR.replace('name: monitor', 'name: monitor\n    namespace: /vt\n'
                                             '    remappings: [/joint_states:=/xarm/joint_states]'))
    assert main(['check', str(graph), '--param', 'monitor.window_s:=2.0']) == 0
    printed = capsys.readouterr().out
    assert f'{graph}: OK, 1 node(s)' in printed
    assert '/vt/monitor  (vt_runtime topic_monitor -> vt_runtime.topic_monitor:TopicMonitorNode)' in printed
    assert "window_s=2.0" in printed and 'remappings: /joint_states:=/xarm/joint_states' in printed
    assert '/xarm/joint_states  [sensor_msgs/msg/JointState]\n      subscribed by /vt/monitor (best_effort)' in printed
    assert '/diagnostics  [diagnostic_msgs/msg/DiagnosticArray]\n      published by /vt/monitor (reliable)' in printed
    assert main(['check', str(graph), '--no-spawn']) == 0
    assert 'topics: not resolved (--no-spawn)' in capsys.readouterr().out


def test_help_explains_every_flag() -> None:
    parser = build_parser()
    subparsers = next(a for a in parser._actions if a.dest == 'verb').choices
    for verb, sub in subparsers.items():
        text = sub.format_help()
        for action in sub._actions:
            if action.dest != 'help':
                assert action.help, f'vt-graph {verb} {action.option_strings or action.dest} has no help'
        assert 'graph file' in text
    assert 'Exit codes: 0 ok, 1 runtime failure, 2 bad arguments' in parser.format_help()


def test_the_console_script_is_installed() -> None:
    script = Path(sys.executable).parent / 'vt-graph'
    done = subprocess.run([str(script), 'run', '--help'], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0 and '--record OUT' in done.stdout and '--realtime, --no-realtime' in done.stdout


@pytest.mark.parametrize(('signame', 'repeats'), [('SIGTERM', 1), ('SIGHUP', 1), ('SIGTERM', 3)])
def test_a_stop_signal_finishes_the_recording_like_ctrl_c(tmp_path: Path, signame: str, repeats: int) -> None:
    """What a supervisor sends (timeout, systemd, docker stop): the bag gets its summary and
    metadata.yaml, and reads without a truncation warning. ``timeout`` signals the process and
    then its group: the signals after the first must not cut the finish short."""
    import signal
    import time
    import warnings

    out = tmp_path / 'rec'
    proc = subprocess.Popen(
        [sys.executable, '-m', 'vt_runtime.cli.graph_cli', 'run', str(_graph(tmp_path)), '--bag', str(SAMPLE),
         '--record', str(out), '--realtime', '--no-progress'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while not (out / 'rec_0.mcap').is_file() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        time.sleep(0.7)  # running, part of the way into the 3 s sample
        assert proc.poll() is None, proc.communicate()
        for _ in range(repeats):
            proc.send_signal(getattr(signal, signame))
            time.sleep(0.01)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode in (0, 1), stderr
    assert '(interrupted)' in stdout, stdout + stderr
    assert (out / 'metadata.yaml').is_file()
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # a truncated file would warn
        info = bag_info(out)
    assert 0 < info.message_count < 780 and f'recorded {info.message_count} messages' in stdout


def test_a_played_bag_with_a_corrupt_chunk_fails_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The chunk is skipped (the rest plays), but the run saw less than the bag held: exit 1, said."""
    import warnings

    from vt_msgs_py.testing import corrupt_first_chunk

    copy = tmp_path / 'damaged' / 'sample_0.mcap'
    corrupt_first_chunk(SAMPLE / 'sample_0.mcap', copy)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # the skip's own warning (test_player checks it)
        code = main(['run', str(_graph(tmp_path)), '--bag', str(copy), '--record', str(tmp_path / 'rec'),
                     '--no-progress'])
    out = capsys.readouterr().out
    assert code == 1 and '1 corrupt chunk(s) of the bag skipped' in out
    assert (tmp_path / 'rec' / 'metadata.yaml').is_file()
