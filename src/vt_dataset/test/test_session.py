"""A recording session driven by a test probe calling the std_srvs/Trigger services, in-process.

The session is the one ``vt-dataset record`` runs (graph loaded and spawned by vt_runtime, the
sample recording played into it on its own clock); the probe is one more context on the same
executor, calling ``/vt_dataset_recorder/start`` and ``/stop`` at scripted times, as a foot pedal
node or a GUI would on the robot.
"""

from __future__ import annotations

import functools
import threading
import time
from pathlib import Path

import pytest

from vt_dataset.session import Session, SessionConfig
from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import new_message
from vt_runtime import graph_start
from vt_runtime.executor import Executor

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / 'data' / 'sample'
GRAPH = ROOT / 'config' / 'graph' / 'replay_sample.yaml'


def test_probe_starts_and_stops_episodes_through_the_services(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.chdir(ROOT)                       # the graph's rig path is relative to the checkout
    session = Session(SessionConfig(GRAPH, tmp_path / 'demos', 'pick up the cube', 'carol', bag=SAMPLE))
    replies: list[tuple[float, str, object]] = []
    t0 = bag_info(SAMPLE).start_ns

    def probe(s: Session) -> None:
        ctx = s.executor.create_context('probe')
        clients = {name: ctx.create_client('std_srvs/srv/Trigger', f'/vt_dataset_recorder/{name}')
                   for name in ('start', 'stop')}
        script = [(0.5, 'start'), (0.7, 'start'), (1.2, 'stop'), (1.5, 'start'), (2.5, 'stop'), (2.6, 'stop')]

        def call(at: float, name: str) -> None:
            replies.append((at, name, clients[name].call_async(new_message('std_srvs/srv/Trigger_Request'))))
        for at, name in script:
            s.executor.schedule(t0 + int(at * 1e9), lambda at=at, name=name: call(at, name))

    result = session.run(on_start=probe)
    # a request is served after the messages already due at its time: an episode holds (start, stop]
    assert not result.realtime and not result.callback_errors
    answers = [(name, f.result().success, f.result().message) for _, name, f in replies]
    assert [(n, ok) for n, ok, _ in answers] == [('start', True), ('start', False), ('stop', True), ('start', True),
                                                 ('stop', True), ('stop', False)]
    assert answers[1][2].startswith('already recording') and answers[5][2] == 'not recording'
    assert [p.name for p in result.episodes] == ['episode_0000', 'episode_0001']
    for folder, (lo, hi) in zip(result.episodes, [(0.5, 1.2), (1.5, 2.5)], strict=True):
        info = bag_info(folder)
        assert info.custom_data['operator'] == 'carol' and info.custom_data['started_ns'] == str(t0 + int(lo * 1e9))
        # every copy keeps the source's log and publish times (the sample publishes before it logs)
        got = [(m.topic, m.log_time_ns, m.publish_time_ns) for m in open_bag(folder)]
        want = [(m.topic, m.log_time_ns, m.publish_time_ns) for m in open_bag(SAMPLE)
                if m.topic != '/vt/taxels' and t0 + int(lo * 1e9) < m.log_time_ns <= t0 + int(hi * 1e9)]
        assert sorted(got) == sorted(want) and any(p != t for _, t, p in got)


def test_a_node_ending_the_run_closes_the_open_episode(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.chdir(ROOT)
    session = Session(SessionConfig(GRAPH, tmp_path / 'demos', 'pick up the cube', bag=SAMPLE, start=True))
    t0 = bag_info(SAMPLE).start_ns

    def probe(s: Session) -> None:
        ctx = s.executor.create_context('episode_end')
        s.executor.schedule(t0 + 1_000_000_000, lambda: ctx.request_shutdown('object lifted'))

    result = session.run(on_start=probe)
    assert result.ended_by == '/episode_end: object lifted' and not result.interrupted
    assert [p.name for p in result.episodes] == ['episode_0000']
    stamps = [m.log_time_ns for m in open_bag(result.episodes[0])]
    assert stamps[0] == t0 and t0 + 900_000_000 < stamps[-1] <= t0 + 1_000_000_000


def test_bad_sessions_fail_before_anything_runs(tmp_path: Path):
    with pytest.raises(ConfigError, match='needs --duration'):
        Session(SessionConfig(GRAPH, tmp_path, 'x'))       # simulated clock, no bag, no duration
    with pytest.raises(ConfigError, match="no node 'nobody'"):
        Session(SessionConfig(GRAPH, tmp_path, 'x', bag=SAMPLE, params=('nobody.alpha:=0.5',)))


@pytest.mark.parametrize('step_ns', [3600 * 10**9, -3600 * 10**9], ids=['forward', 'back'])
def test_a_wall_clock_session_keeps_its_duration_across_a_step_of_the_system_clock(
        step_ns: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """``vt-dataset record --duration 0.5`` while chrony or ``date -s`` steps the clock by an hour:
    neither ended at once by a step forward nor stretched by an hour by a step back.

    Stepping the real clock needs root, so the executor reads the system time plus an offset that
    a timer of the graph steps; the session runs on a thread with a bound of real time, so a run
    the step stretched fails the test instead of hanging it.
    """
    monkeypatch.chdir(ROOT)
    offset = [0]
    monkeypatch.setattr(graph_start, 'Executor',
                        functools.partial(Executor, system_clock=lambda: time.time_ns() + offset[0]))
    session = Session(SessionConfig(GRAPH, tmp_path / 'demos', 'x', realtime=True, start=True, duration_s=0.5))

    def probe(s: Session) -> None:
        def step() -> None:  # once, 0.1 s into the run
            offset[0] = step_ns
            timer.cancel()
        timer = s.executor.create_context('operator').create_timer(0.1, step)

    results: list[object] = []
    begin = time.monotonic()
    worker = threading.Thread(target=lambda: results.append(session.run(on_start=probe)), daemon=True)
    worker.start()
    worker.join(10.0)
    if worker.is_alive():
        session.request_stop('test bound')
        worker.join(5.0)
    took = time.monotonic() - begin
    assert 0.45 <= took < 5.0, f'a 0.5 s session took {took:.2f} s'  # the bugs: 0.1 s, or an hour
    assert results and abs(session.executor.clock_step_ns - step_ns) < 1_000_000  # the step was followed
