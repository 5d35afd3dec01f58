"""A recording session driven by a test probe calling the std_srvs/Trigger services, in-process.

The session is the one ``vt-dataset record`` runs (graph loaded and spawned by vt_runtime, the
sample recording played into it on its own clock); the probe is one more context on the same
executor, calling ``/vt_dataset_recorder/start`` and ``/stop`` at scripted times, as a foot pedal
node or a GUI would on the robot.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_dataset.session import Session, SessionConfig
from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import new_message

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
        got = [(m.topic, m.log_time_ns) for m in open_bag(folder)]
        want = [(m.topic, m.log_time_ns) for m in open_bag(SAMPLE)
                if m.topic != '/vt/taxels' and t0 + int(lo * 1e9) < m.log_time_ns <= t0 + int(hi * 1e9)]
        assert sorted(got) == sorted(want)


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
