"""prepare_graph / PreparedGraph.spawn: the one way vt-graph run and vt-dataset record start a graph.

Real graph files, the real topic_monitor node, the real sample bag's clock.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from vt_msgs_py.bag import bag_info
from vt_msgs_py.errors import ConfigError
from vt_runtime.graph_start import prepare_graph
from vt_runtime.player import Player
from vt_runtime.topic_monitor import TopicMonitorNode

SAMPLE = Path(__file__).parents[3] / 'data' / 'sample'
GRAPH = '''\
description: two monitors, one namespaced, remapped and configured every way a graph can
nodes:
  - name: monitor
    namespace: /cam
    package: vt_runtime
    executable: topic_monitor
    parameters:
      - {topics: [/joint_states, status], types: [sensor_msgs/msg/JointState, std_msgs/msg/String]}
      - params/monitor.yaml
      - {window_s: 2.0}
    remappings:
      - status:=/elsewhere/status
  - package: vt_runtime
    executable: topic_monitor
    name: plain
    parameters:
      - {topics: [/joint_states], types: [sensor_msgs/msg/JointState]}
'''


def _graph(tmp_path: Path, text: str = GRAPH) -> Path:
    (tmp_path / 'params').mkdir(exist_ok=True)
    (tmp_path / 'params' / 'monitor.yaml').write_text('/**:\n  ros__parameters:\n    period_s: 0.5\n    window_s: 9.0\n')
    path = tmp_path / 'g.yaml'
    path.write_text(textwrap.dedent(text))
    return path


def test_on_the_bag_clock_nodes_get_parameters_files_overrides_namespace_and_remaps(tmp_path: Path) -> None:
    prepared = prepare_graph(_graph(tmp_path), ['/cam/monitor.stale_after_s:=4.0'], bag=SAMPLE)
    executor = prepared.executor
    try:
        assert not prepared.realtime and not executor.realtime
        assert executor.now_ns() == bag_info(SAMPLE).start_ns
        assert prepared.overrides == {0: {'stale_after_s': 4.0}}
        assert executor.topic_names_and_types() == []  # nothing spawned before spawn()
        nodes = prepared.spawn()
        assert list(nodes) == ['/cam/monitor', '/plain']
        monitor = nodes['/cam/monitor']
        assert isinstance(monitor, TopicMonitorNode) and isinstance(nodes['/plain'], TopicMonitorNode)
        assert monitor.topics == ['/joint_states', '/elsewhere/status']
        # dict, then params file, then dict, in order; then the override
        assert (monitor.params.period_s, monitor.params.window_s, monitor.params.stale_after_s) == (0.5, 2.0, 4.0)
        assert nodes['/plain'].params.period_s == 1.0
        player = Player(executor, SAMPLE)
        player.start()
        executor.spin_for(1.0)
        assert monitor.summary()['/joint_states']['count'] > 0
    finally:
        executor.shutdown()


def test_the_clock_follows_the_graph_or_the_caller(tmp_path: Path) -> None:
    realtime_graph = _graph(tmp_path, 'realtime: true\n' + GRAPH)
    prepared = prepare_graph(realtime_graph, bag=SAMPLE)
    prepared.executor.shutdown()
    assert prepared.realtime and prepared.executor.realtime  # the wall clock, not the bag's
    forced = prepare_graph(realtime_graph, realtime=False, bag=SAMPLE)
    forced.executor.shutdown()
    assert not forced.realtime and forced.executor.now_ns() == bag_info(SAMPLE).start_ns
    timed = prepare_graph(_graph(tmp_path), duration_s=2.0)
    timed.executor.shutdown()
    assert not timed.realtime and timed.executor.now_ns() == 0


@pytest.mark.parametrize(('params', 'kwargs', 'source', 'message'), [
    ((), {}, '--duration', 'without --bag a graph on the simulated clock needs --duration'),
    (('camera.period_s:=0.5',), {'duration_s': 1.0}, '--param', "no node 'camera' in g.yaml"),
    (('period_s:=0.5',), {'duration_s': 1.0}, '--param', 'expected NODE.PARAMETER:=VALUE'),
])
def test_errors_come_before_anything_is_built(tmp_path: Path, params: tuple[str, ...], kwargs: dict,
                                              source: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        prepare_graph(_graph(tmp_path), params, **kwargs)
    assert info.value.source == source


def test_a_node_that_refuses_its_parameters_fails_spawn(tmp_path: Path) -> None:
    graph = _graph(tmp_path, GRAPH.replace('types: [sensor_msgs/msg/JointState]}',
                                           'types: [sensor_msgs/msg/JointState, std_msgs/msg/String]}'))
    prepared = prepare_graph(graph, duration_s=1.0)
    try:
        with pytest.raises(ConfigError, match='2 types for 1 topics'):
            prepared.spawn()
    finally:
        prepared.executor.shutdown()
