"""Params files read as rcl_yaml_param_parser + rclpy's override lookup read them (real files on disk)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vt_msgs_py.errors import ConfigError
from vt_runtime.param_files import (
    load_params_file,
    matches,
    params_for_node,
    parse_param_value,
    parse_params_text,
    read_params_file,
)

FILE = """\
/**:
  ros__parameters:
    use_sim_time: false
    alpha: 0.5
cam:
  overlay:
    ros__parameters:
      alpha: 0.8
      camera:
        fps: 15
        names: [external, wrist]
/cam/*:
  ros__parameters:
    depth: 3
overlay:
  ros__parameters:
    alpha: 0.1
    variant: avg_arrow
"""


@pytest.fixture
def params_file(tmp_path: Path) -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text(FILE)
    return path


def test_entries_keep_file_order_and_flatten_nested_names(params_file: Path) -> None:
    entries = read_params_file(params_file)
    assert [pattern for pattern, _ in entries] == ['/**', '/cam/overlay', '/cam/*', '/overlay']
    assert entries[1][1] == {'alpha': 0.8, 'camera.fps': 15, 'camera.names': ['external', 'wrist']}


def test_node_lookup_merges_matching_entries_later_winning(params_file: Path) -> None:
    assert load_params_file(params_file, '/cam/overlay') == {
        'use_sim_time': False, 'alpha': 0.8, 'camera.fps': 15, 'camera.names': ['external', 'wrist'], 'depth': 3,
    }
    assert load_params_file(params_file, '/overlay') == {'use_sim_time': False, 'alpha': 0.1, 'variant': 'avg_arrow'}
    assert load_params_file(params_file, '/elsewhere/deep/node') == {'use_sim_time': False, 'alpha': 0.5}


@pytest.mark.parametrize(
    ('pattern', 'fqn', 'expected'),
    [
        ('/**', '/a', True),
        ('/**', '/a/b/c', True),
        ('/*', '/a', True),
        ('/*', '/a/b', False),
        ('/ns/*', '/ns/node', True),
        ('/ns/*', '/ns/sub/node', False),
        ('/ns/**', '/ns/sub/node', True),
        ('/**/overlay', '/cam/overlay', True),
        ('/**/overlay', '/overlay', True),
        ('/*/overlay', '/overlay', False),
        ('overlay', '/overlay', True),
        ('overlay', '/cam/overlay', False),
        ('/cam/overlay', '/cam/overlay', True),
    ],
)
def test_wildcards_follow_rclpys_regex_rewrite(pattern: str, fqn: str, expected: bool) -> None:
    assert matches(pattern, fqn) is expected


def test_later_files_override_earlier_ones(tmp_path: Path) -> None:
    first = parse_params_text('/**:\n  ros__parameters:\n    a: 1\n    b: 1\n', 'first.yaml')
    second = parse_params_text('node:\n  ros__parameters:\n    b: 2\n', 'second.yaml')
    assert params_for_node([*first, *second], '/node') == {'a': 1, 'b': 2}


def test_value_types_are_kept() -> None:
    (entry,) = parse_params_text(
        'n:\n  ros__parameters:\n    b: true\n    i: 3\n    f: 3.0\n    s: "3"\n    l: [1.0, 2.5]\n', 'v.yaml'
    )
    values = entry[1]
    assert values == {'b': True, 'i': 3, 'f': 3.0, 's': '3', 'l': [1.0, 2.5]}
    assert type(values['i']) is int and type(values['f']) is float and type(values['s']) is str


@pytest.mark.parametrize(
    ('text', 'where', 'problem'),
    [
        ('alpha: 1\n', 'bad.yaml:1: alpha', 'expected a node name'),
        ('n:\n  ros__parameters:\n    x: []\n', 'bad.yaml:3: /n.ros__parameters.x', 'empty list'),
        ('n:\n  ros__parameters:\n    x: [1, 2.0]\n', 'bad.yaml:3: /n.ros__parameters.x', 'one type'),
        ('n:\n  ros__parameters:\n    x:\n', 'bad.yaml:3: /n.ros__parameters.x', 'has no value'),
        ('n:\n  ros__parameters:\n    x: [[1]]\n', 'bad.yaml:3: /n.ros__parameters.x[0]', 'no nesting'),
        ('ros__parameters: {}\n', 'bad.yaml:1: ros__parameters', 'must sit under a node name'),
        ('- 1\n', 'bad.yaml', 'mapping of node names'),
        ('n:\n  ros__parameters:\n    x: [\n', 'bad.yaml:4', 'not valid YAML'),
        ('bad-name:\n  ros__parameters: {}\n', 'bad.yaml:1: bad-name', 'not a valid node name'),
        ('n:\n  ros__parameters: 3\n', 'bad.yaml:2: /n.ros__parameters', 'must be a mapping'),
    ],
)
def test_errors_name_file_line_and_key(text: str, where: str, problem: str) -> None:
    with pytest.raises(ConfigError) as excinfo:
        parse_params_text(text, 'bad.yaml')
    message = str(excinfo.value)
    assert message.startswith(where), message
    assert problem in message


def test_missing_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match='missing.yaml: cannot read parameters file'):
        load_params_file(tmp_path / 'missing.yaml', '/n')
    binary = tmp_path / 'params.yaml'
    binary.write_bytes(b'\x89PNG\r\n\x1a\n\xff\xfe')  # a wrong file named as the params file
    with pytest.raises(ConfigError, match=r'params\.yaml: cannot read parameters file: not UTF-8 text'):
        load_params_file(binary, '/n')


def test_empty_file_and_empty_parameter_block() -> None:
    assert parse_params_text('', 'e.yaml') == []
    assert parse_params_text('n:\n  ros__parameters:\n', 'e.yaml') == [('/n', {})]


def test_command_line_values_parse_as_yaml() -> None:
    assert parse_param_value('0.5') == 0.5
    assert parse_param_value('3') == 3
    assert parse_param_value('true') is True
    assert parse_param_value('avg_arrow') == 'avg_arrow'
    assert parse_param_value('"3"') == '3'
    assert parse_param_value('[1, 2]') == [1, 2]
    with pytest.raises(ConfigError, match='one type'):
        parse_param_value('[1, a]', '--param', 'n.x')


# What rcl_yaml_param_parser's get_value (rcl/src/parse.c: bool words, strtol base 0, strtod,
# YAML's .inf/.nan) makes of each unquoted scalar; PyYAML's YAML 1.1 resolver differs on most.
RCL_TYPES = [
    ('5e-1', 0.5), ('1e-3', 0.001), ('1.0e3', 1000.0), ('1.', 1.0), ('.5', 0.5), ('-2.5E+2', -250.0),
    ('inf', math.inf), ('-inf', -math.inf), ('.inf', math.inf), ('-.Inf', -math.inf), ('+.INF', math.inf),
    ('0x1p3', 8.0), ('08', 8.0), ('9223372036854775808', 9223372036854775808.0),
    ('y', True), ('Y', True), ('yes', True), ('On', True), ('n', False), ('N', False), ('off', False),
    ('0x1F', 31), ('010', 8), ('-7', -7), ('+3', 3),
    ('12:30', '12:30'), ('0b11', '0b11'), ('1_000', '1_000'), ('0o17', '0o17'), ('1e', '1e'),
    ('1e999', '1e999'), ('2024-01-01', '2024-01-01'), ('abc', 'abc'),
]


@pytest.mark.parametrize(('text', 'expected'), RCL_TYPES)
def test_unquoted_scalars_are_typed_as_rcl_types_them(text: str, expected: object) -> None:
    for value in (parse_param_value(text), parse_params_text(f'n:\n  ros__parameters:\n    x: {text}\n', 'p.yaml')[0][1]['x']):
        assert type(value) is type(expected) and value == expected, (text, value)


def test_nan_and_quoted_values() -> None:
    assert math.isnan(parse_param_value('nan')) and math.isnan(parse_param_value('.NaN'))
    (entry,) = parse_params_text("n:\n  ros__parameters:\n    a: '5e-1'\n    b: \"y\"\n    c: ['1', '2']\n", 'q.yaml')
    assert entry[1] == {'a': '5e-1', 'b': 'y', 'c': ['1', '2']}


def test_an_explicit_str_tag_keeps_a_string_as_rcl_does() -> None:
    """rcl (Jazzy) reads ``!!str 5`` as the string '5'; untagged, the same text is an int."""
    (entry,) = parse_params_text('n:\n  ros__parameters:\n    a: !!str 5\n    b: !!str y\n    c: !!str 5e-1\n'
                                 '    d: 5\n    e: [!!str 1, !!str 2]\n', 't.yaml')
    assert entry[1] == {'a': '5', 'b': 'y', 'c': '5e-1', 'd': 5, 'e': ['1', '2']}
    assert parse_param_value('!!str 5') == '5' and parse_param_value('5') == 5


def test_a_params_file_with_scientific_notation_loads(tmp_path: Path) -> None:
    path = tmp_path / 'gains.yaml'
    path.write_text('/**:\n  ros__parameters:\n    period_s: 5e-1\n    gains: [1e-3, 2.5e-2]\n    use_lut: y\n')
    assert load_params_file(path, '/mon') == {'period_s': 0.5, 'gains': [0.001, 0.025], 'use_lut': True}


def test_a_value_of_the_wrong_type_names_its_params_file_line_node_and_parameter(tmp_path: Path) -> None:
    """The type is known only when the node declares the parameter, after the file was read: the
    error still says which file and line to fix (and which graph entry or --param otherwise)."""
    from vt_runtime.cli.graph_check import check_graph
    from vt_runtime.graph_start import prepare_graph

    (tmp_path / 'mon.yaml').write_text('/**:\n  ros__parameters:\n    use_sim_time: false\n    period_s: fast\n')
    graph = tmp_path / 'g.yaml'
    graph.write_text('nodes:\n  - package: vt_runtime\n    executable: topic_monitor\n    name: mon\n'
                     '    parameters:\n      - mon.yaml\n')
    expected = f"{tmp_path / 'mon.yaml'}:4: node 'mon' parameters: period_s: expected float, got str 'fast'"
    with pytest.raises(ConfigError) as err:
        check_graph(graph)
    assert str(err.value) == expected
    with pytest.raises(ConfigError) as err:
        prepare_graph(graph, duration_s=1.0).spawn()
    assert str(err.value) == expected
    with pytest.raises(ConfigError, match=r"^--param: node 'mon' parameters: period_s: 2 is an integer"):
        check_graph(graph, params=['mon.period_s:=2'])
    graph.write_text('nodes:\n  - package: vt_runtime\n    executable: topic_monitor\n    name: mon\n'
                     '    parameters:\n      - mon.yaml\n      - {period_s: 1}\n')
    with pytest.raises(ConfigError, match=r"g\.yaml: nodes\[0\]\.parameters\[1\]: node 'mon' parameters: period_s: "):
        check_graph(graph)
