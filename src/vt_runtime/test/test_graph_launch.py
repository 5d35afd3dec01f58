"""``ros2 launch vt_runtime graph.launch.py graph:=FILE`` executed against a test double of launch/launch_ros.

launch and launch_ros cannot be installed here (they come with ROS). ``test/launch_double`` has
the five names the launch file uses, with Jazzy's signatures, and a ``run`` that does what the
launch service does with a description (arguments into the context, entities executed in order).
The launch file itself is loaded from disk and run unchanged, on the repository's real graph
files, so what it would start is exactly what :func:`vt_runtime.graph.launch_node_arguments` says.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

from vt_msgs_py.errors import ConfigError
from vt_runtime.graph import launch_node_arguments, load_graph

LAUNCH_FILE = Path(__file__).parents[1] / 'launch' / 'graph.launch.py'
DOUBLE = Path(__file__).parent / 'launch_double'
GRAPHS = sorted((Path(__file__).parents[3] / 'config' / 'graph').glob('*.yaml'))


def _purge() -> None:
    for name in list(sys.modules):
        if name.split('.')[0] in ('launch', 'launch_ros', 'vt_graph_launch'):
            del sys.modules[name]


@pytest.fixture
def launch_file() -> Iterator[tuple[ModuleType, ModuleType]]:
    """The launch file as ``ros2 launch`` loads it (a module from a path), and the launch double."""
    sys.path.insert(0, str(DOUBLE))
    _purge()
    try:
        import launch

        spec = importlib.util.spec_from_file_location('vt_graph_launch', LAUNCH_FILE)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        yield module, launch
    finally:
        sys.path.remove(str(DOUBLE))
        _purge()


def test_the_repository_has_graph_files() -> None:
    assert {p.name for p in GRAPHS} >= {'replay_sample.yaml', 'sim_demo.yaml'}


@pytest.mark.parametrize('graph_file', GRAPHS, ids=lambda p: p.name)
def test_launch_starts_exactly_the_graphs_nodes(launch_file: tuple[ModuleType, ModuleType],
                                                graph_file: Path) -> None:
    module, launch = launch_file
    description = module.generate_launch_description()
    started = launch.run(description, {'graph': str(graph_file)})
    expected = launch_node_arguments(load_graph(graph_file, check_nodes=False))
    assert [node.arguments for node in started] == expected
    assert len(started) == len(load_graph(graph_file, check_nodes=False).nodes) > 0
    for node in started:  # every node is a console script of an installed package
        assert node.arguments['package'].startswith('vt_') and node.arguments['output'] == 'screen'


def test_remappings_and_params_files_reach_launch_ros(launch_file: tuple[ModuleType, ModuleType],
                                                       tmp_path: Path) -> None:
    module, launch = launch_file
    (tmp_path / 'monitor.yaml').write_text('/**:\n  ros__parameters:\n    period_s: 2.0\n')
    graph = tmp_path / 'g.yaml'
    graph.write_text('nodes:\n  - {package: vt_runtime, executable: topic_monitor, name: mon, namespace: /a,\n'
                     '     parameters: [{period_s: 0.5}, monitor.yaml], remappings: ["/joint_states:=/xarm/joint_states"]}\n')
    (node,) = launch.run(module.generate_launch_description(), {'graph': str(graph)})
    assert node.arguments == {
        'package': 'vt_runtime', 'executable': 'topic_monitor', 'name': 'mon', 'namespace': '/a',
        'parameters': [{'period_s': 0.5}, str((tmp_path / 'monitor.yaml').resolve())],
        'remappings': [('/joint_states', '/xarm/joint_states')], 'output': 'screen',
    }


def test_the_graph_argument_is_required_and_described(launch_file: tuple[ModuleType, ModuleType]) -> None:
    module, launch = launch_file
    description = module.generate_launch_description()
    (argument,) = [e for e in description.entities if type(e).__name__ == 'DeclareLaunchArgument']
    assert argument.name == 'graph' and argument.default_value is None and 'graph file' in argument.description
    with pytest.raises(RuntimeError, match="Required launch argument 'graph'"):
        launch.run(description, {})


def test_a_bad_graph_file_fails_with_its_name(launch_file: tuple[ModuleType, ModuleType], tmp_path: Path) -> None:
    module, launch = launch_file
    graph = tmp_path / 'broken.yaml'
    graph.write_text('nodes:\n  - {package: vt_runtime, name: mon}\n')
    with pytest.raises(ConfigError, match=r'broken\.yaml: nodes\[0\]'):
        launch.run(module.generate_launch_description(), {'graph': str(graph)})
