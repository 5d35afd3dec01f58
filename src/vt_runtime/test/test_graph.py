"""Graph files: validation with file+field errors, entry-point lookup, and the launch translation."""

from __future__ import annotations

import ast
import re
import textwrap
from pathlib import Path

import pytest

from vt_msgs_py.errors import ConfigError
from vt_runtime.graph import (
    ParamsFile,
    launch_node_arguments,
    load_graph,
    node_entry_points,
    parse_param_overrides,
)
from vt_runtime.topic_monitor import TopicMonitorNode

LAUNCH_FILE = Path(__file__).parents[1] / 'launch' / 'graph.launch.py'


def _write(tmp_path: Path, text: str, name: str = 'g.yaml') -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_a_full_graph_validates_into_frozen_specs(tmp_path: Path) -> None:
    (tmp_path / 'params').mkdir()
    (tmp_path / 'params' / 'monitor.yaml').write_text(
        '/vt/topic_monitor:\n  ros__parameters:\n    period_s: 2.0\n    stale_after_s: 3.0\n')
    path = _write(tmp_path, '''\
        description: test graph
        realtime: false
        nodes:
          - package: vt_runtime
            executable: topic_monitor
            name: topic_monitor
            namespace: vt
            parameters:
              - {topics: [in], types: [std_msgs/msg/String], period_s: 0.5, window: {s: 1}}
              - params/monitor.yaml
            remappings:
              - in:=/chatter
              - [/other, ~/private]
            realtime: true
        ''')
    graph = load_graph(path)
    (node,) = graph.nodes
    assert (node.package, node.executable, node.name, node.namespace) == ('vt_runtime', 'topic_monitor',
                                                                         'topic_monitor', '/vt')
    assert node.fully_qualified_name == '/vt/topic_monitor'
    assert node.parameters[0] == {'topics': ['in'], 'types': ['std_msgs/msg/String'], 'period_s': 0.5,
                                  'window.s': 1}
    assert node.parameters[1] == ParamsFile((tmp_path / 'params' / 'monitor.yaml').resolve())
    assert node.remappings == (('in', '/chatter'), ('/other', '~/private'))
    assert node.remap_rules() == ['in:=/chatter', '/other:=~/private']
    assert graph.needs_realtime and not graph.realtime and graph.description == 'test graph'
    # the params file is applied after the dict, and CLI overrides after both
    assert node.resolved_parameters({'stale_after_s': 9.0}) == {
        'topics': ['in'], 'types': ['std_msgs/msg/String'], 'period_s': 2.0, 'window.s': 1, 'stale_after_s': 9.0}
    assert node.load_class() is TopicMonitorNode
    with pytest.raises(AttributeError):
        node.name = 'other'  # type: ignore[misc]


@pytest.mark.parametrize(
    ('body', 'message'),
    [
        ('nodes: []', 'g.yaml: nodes: must be a non-empty list of nodes'),
        ('[1, 2]', 'g.yaml: a graph file must be a mapping'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor}]', 'g.yaml: nodes[0].name: is required'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, nmae: x}]',
         'g.yaml: nodes[0].nmae: unknown key'),
        ('nodez: []', 'g.yaml: nodez: unknown key'),
        ('realtime: yes please\nnodes: [{package: vt_runtime, executable: topic_monitor, name: m}]',
         "g.yaml: realtime: expected true or false, got 'yes please'"),
        ('nodes: [{package: vt_runtime, executable: topic_monitr, name: m}]',
         "g.yaml: nodes[0].executable: 'topic_monitr' is not a node of package vt_runtime (known: topic_monitor)"),
        ('nodes: [{package: vt_nothing, executable: x, name: m}]',
         "g.yaml: nodes[0].package: 'vt_nothing' has no nodes registered"),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: 9m}]',
         'g.yaml: nodes[0].name: node name'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, namespace: "a b"}]',
         'g.yaml: nodes[0].namespace:'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, parameters: [missing.yaml]}]',
         "g.yaml: nodes[0].parameters[0]: params file 'missing.yaml' not found"),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, parameters: [{x: []}]}]',
         'g.yaml: nodes[0].parameters[0].x: an empty list has no parameter type'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, parameters: [3]}]',
         'g.yaml: nodes[0].parameters[0]: expected a dict or a params-file path'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, remappings: ["a:b"]}]',
         "g.yaml: nodes[0].remappings[0]: remap rule 'a:b': missing ':='"),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, remappings: ["__ns:=/x"]}]',
         'g.yaml: nodes[0].remappings[0]: __ns rules are not allowed here'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m},'
         ' {package: vt_runtime, executable: topic_monitor, name: m, namespace: /}]',
         'g.yaml: nodes[1].name: /m is already the name of nodes[0]'),
        ('nodes: [{package: vt_runtime, executable: topic_monitor, name: m, parameters: {a: 1}}]',
         'g.yaml: nodes[0].parameters: expected a list'),
        ('nodes: [{package: "", executable: topic_monitor, name: m}]',
         "g.yaml: nodes[0].package: expected a non-empty string, got ''"),
        ('nodes:\n  - package: [', 'g.yaml: not valid YAML'),
    ],
)
def test_errors_name_file_and_field(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(ConfigError) as excinfo:
        load_graph(_write(tmp_path, body))
    # field errors name the file as the graph does ('g.yaml'), a YAML error by the path it was read from
    assert re.match(rf'(.*/)?{re.escape(message)}', str(excinfo.value)), str(excinfo.value)


def test_missing_graph_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match='cannot read the graph file'):
        load_graph(tmp_path / 'nope.yaml')


def test_entry_points_are_matched_by_distribution(tmp_path: Path, test_nodes_dist: str) -> None:
    table = node_entry_points()
    assert set(table['vt-testnodes']) == {'echo_node', 'failing_node', 'broken_node', 'constant'}
    graph = load_graph(_write(tmp_path, 'nodes: [{package: vt_testnodes, executable: echo_node, name: e}]'))
    assert graph.nodes[0].load_class().__name__ == 'EchoNode'
    # the executable exists, but in another distribution: not a node of vt_runtime
    with pytest.raises(ConfigError, match="'echo_node' is not a node of package vt_runtime"):
        load_graph(_write(tmp_path, 'nodes: [{package: vt_runtime, executable: echo_node, name: e}]'))
    broken = load_graph(_write(tmp_path, 'nodes: [{package: vt_testnodes, executable: broken_node, name: b}]'))
    with pytest.raises(ConfigError, match=r'g\.yaml: nodes\[0\]\.executable: vt_testnodes\.broken:Node failed to '
                                          'import: ImportError: cv2 is missing'):
        broken.nodes[0].load_class()
    constant = load_graph(_write(tmp_path, 'nodes: [{package: vt_testnodes, executable: constant, name: c}]'))
    with pytest.raises(ConfigError, match='is not a class'):
        constant.nodes[0].load_class()


def test_launch_is_optional_for_node_checks(tmp_path: Path) -> None:
    graph = load_graph(_write(tmp_path, 'nodes: [{package: some_ros_pkg, executable: some_node, name: n}]'),
                       check_nodes=False)
    assert graph.nodes[0].package == 'some_ros_pkg'


def test_launch_translation(tmp_path: Path) -> None:
    (tmp_path / 'p.yaml').write_text('/**:\n  ros__parameters:\n    a: 1\n')
    graph = load_graph(_write(tmp_path, '''\
        nodes:
          - package: vt_overlay
            executable: overlay_node
            name: overlay
            namespace: /cam
            parameters: [{rig: rig.yaml, overlay: {alpha: 0.5}}, p.yaml]
            remappings: ['image:=/camera/image_raw', [info, /camera/camera_info]]
          - package: vt_sensor_driver
            executable: driver_node
            name: driver
        '''), check_nodes=False)
    assert launch_node_arguments(graph) == [
        {'package': 'vt_overlay', 'executable': 'overlay_node', 'name': 'overlay', 'namespace': '/cam',
         'parameters': [{'rig': 'rig.yaml', 'overlay.alpha': 0.5}, str((tmp_path / 'p.yaml').resolve())],
         'remappings': [('image', '/camera/image_raw'), ('info', '/camera/camera_info')], 'output': 'screen'},
        {'package': 'vt_sensor_driver', 'executable': 'driver_node', 'name': 'driver', 'namespace': '/',
         'parameters': [], 'remappings': [], 'output': 'screen'},
    ]


def test_the_launch_file_only_delegates_to_the_translation() -> None:
    source = LAUNCH_FILE.read_text()
    tree = ast.parse(source)
    compile(tree, str(LAUNCH_FILE), 'exec')
    imported = {(node.module, alias.name) for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                for alias in node.names}
    assert ('vt_runtime.graph', 'launch_node_arguments') in imported
    assert ('vt_runtime.graph', 'load_graph') in imported
    assert ('launch.actions', 'DeclareLaunchArgument') in imported
    functions = {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
    assert 'generate_launch_description' in functions
    declared = [node for node in ast.walk(tree) if isinstance(node, ast.Call)
                and getattr(node.func, 'id', '') == 'DeclareLaunchArgument']
    (graph_arg,) = declared
    keywords = {k.arg for k in graph_arg.keywords}
    assert graph_arg.args[0].value == 'graph' and 'description' in keywords


def test_param_overrides_name_nodes_by_name_or_full_name(tmp_path: Path) -> None:
    graph = load_graph(_write(tmp_path, '''\
        nodes:
          - {package: vt_runtime, executable: topic_monitor, name: mon, namespace: /a}
          - {package: vt_runtime, executable: topic_monitor, name: mon, namespace: /b}
          - {package: vt_runtime, executable: topic_monitor, name: other}
        '''))
    # (an unquoted y would be a bool, as rcl reads it)
    assert parse_param_overrides(['other.period_s:=2.5', '/a/mon.topics:=[x, z]', 'other.x.y:=true'], graph) == {
        2: {'period_s': 2.5, 'x.y': True}, 0: {'topics': ['x', 'z']}}
    with pytest.raises(ConfigError, match="'mon' is ambiguous"):
        parse_param_overrides(['mon.period_s:=1.0'], graph)
    with pytest.raises(ConfigError, match="no node 'ghost'"):
        parse_param_overrides(['ghost.a:=1'], graph)
    with pytest.raises(ConfigError, match='expected NODE.PARAMETER:=VALUE'):
        parse_param_overrides(['other.period_s=1'], graph)
