"""The episode node ends a run: alone on the bag clock it gives up waiting and, with end_run, stops run_graph."""

from __future__ import annotations

from pathlib import Path

from vt_runtime.cli.graph_run import RunConfig, run_graph
from vt_runtime.executor import Executor
from vt_sim.demo_episode import DemoEpisodeNode


def test_without_a_loop_it_gives_up_and_with_end_run_ends_the_run() -> None:
    with Executor(realtime=False) as ex:
        node = ex.spawn(DemoEpisodeNode, 'episode', parameters={'ready_timeout_s': 1.0, 'end_run': True})
        ex.spin_for(10.0)
        assert ex.shutdown_requested and 'never became live' in ex.shutdown_reason
        assert node.finished.is_set() and not node.result.started and not node.result.lifted
        assert 1.0 <= ex.now_ns() / 1e9 < 1.5  # stop_episode was never called: nothing to wait for


def test_without_end_run_the_run_goes_on_to_its_duration() -> None:
    with Executor(realtime=False) as ex:
        node = ex.spawn(DemoEpisodeNode, 'episode', parameters={'ready_timeout_s': 1.0})
        ex.spin_for(5.0)
        assert node.finished.is_set() and 'never became live' in node.result.reason


def test_run_graph_ends_where_the_episode_ends_it(tmp_path: Path) -> None:
    """vt-graph run's own loop: the node's request_shutdown ends it early, the recording is finished."""
    graph = tmp_path / 'episode_only.yaml'
    graph.write_text('nodes:\n  - package: vt_sim\n    executable: demo_episode\n    name: episode\n'
                     '    parameters:\n      - {ready_timeout_s: 1.0, end_run: true}\n')
    result = run_graph(RunConfig(graph=graph, record=tmp_path / 'rec', duration_s=30.0, progress=False))
    assert not result.interrupted and result.exit_code == 0
    assert result.ended_by is not None and result.ended_by.startswith('/episode: ')
    assert (result.end_ns - result.start_ns) / 1e9 < 2.0  # not the 30 s duration
    assert (tmp_path / 'rec' / 'metadata.yaml').is_file()
    episode = result.nodes['/episode']
    assert isinstance(episode, DemoEpisodeNode) and 'never became live' in episode.result.reason
