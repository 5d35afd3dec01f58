"""Name expansion and remapping against the cases rcl's own tests pin down.

Expected values are those of ``rcl/test/rcl/test_expand_topic_name.cpp`` (``various_valid_topics``)
and ``rcl/test/rcl/test_remap.cpp`` (ros2/rcl), so the in-process executor wires a graph the
way rcl would on the robot.
"""

from __future__ import annotations

import pytest

from vt_runtime.names import (
    InvalidNameError,
    RemapRule,
    expand_name,
    fully_qualified_node_name,
    normalize_namespace,
    parse_remap,
    remap_node,
    remap_rules,
    resolve_name,
)


@pytest.mark.parametrize(
    ('name', 'node', 'ns', 'expected'),
    [
        ('/chatter', 'my_node', '/my_ns', '/chatter'),
        ('chatter', 'my_node', '/my_ns', '/my_ns/chatter'),
        ('{node}/chatter', 'my_node', '/my_ns', '/my_ns/my_node/chatter'),
        ('/{node}', 'my_node', '/my_ns', '/my_node'),
        ('{node}', 'my_node', '/my_ns', '/my_ns/my_node'),
        ('{ns}', 'my_node', '/my_ns', '/my_ns'),
        ('{namespace}', 'my_node', '/my_ns', '/my_ns'),
        ('{namespace}/{node}/chatter', 'my_node', '/my_ns', '/my_ns/my_node/chatter'),
        ('ping', 'my_node', '/', '/ping'),
        ('ping', 'my_node', '/my_ns', '/my_ns/ping'),
        ('/ping', 'my_node', '/', '/ping'),
        ('/ping', 'my_node', '/my_ns', '/ping'),
        ('~', 'my_node', '/', '/my_node'),
        ('~', 'my_node', '/my_ns', '/my_ns/my_node'),
        ('~/ping', 'my_node', '/', '/my_node/ping'),
        ('~/ping', 'my_node', '/my_ns', '/my_ns/my_node/ping'),
        # rcl_node_init turns '' into '/' and prefixes a relative namespace with '/'
        ('ping', 'my_node', '', '/ping'),
        ('ping', 'my_node', 'my_ns', '/my_ns/ping'),
    ],
)
def test_expansion_matches_rcl(name: str, node: str, ns: str, expected: str) -> None:
    assert expand_name(name, ns, node) == expected
    assert resolve_name(name, ns, node, None) == expected


@pytest.mark.parametrize(
    ('name', 'problem'),
    [
        ('', 'must not be empty'),
        ('white space', "' ' is not allowed"),
        ('7foo/bar', 'must not start with a number'),
        ('foo/7bar', 'must not start with a number'),
        ('foo/', 'must not end with a forward slash'),
        ('foo~', "'~' is allowed only as the first character"),
        ('~foo', "'~' must be followed by '/'"),
        ('foo/{bar', "unmatched '{'"),
        ('foo/bar}', "unmatched '}'"),
        ('{{node}}', 'must not be nested'),
        ('foo/{4bar}', 'a substitution must not start with a number'),
        ('{doesnotexist}', 'unknown substitution {doesnotexist}'),
        ('foo//bar', 'repeated forward slashes'),  # caught after expansion, as rmw does
        ('/foo/{namespace}', 'repeated forward slashes'),  # rcl's own example: '/foo//my_ns'
        ('a' * 250, 'longer than 247 characters'),
    ],
)
def test_invalid_names_are_refused_with_the_reason(name: str, problem: str) -> None:
    with pytest.raises(InvalidNameError) as excinfo:
        resolve_name(name, '/my_ns', 'my_node', None)
    assert problem in str(excinfo.value)
    assert repr(name) in str(excinfo.value)


@pytest.mark.parametrize(('node', 'ns'), [('/invalid_node', '/ns'), ('3node', '/ns'), ('node', 'white space'),
                                          ('node', '/ns/')])
def test_invalid_node_name_or_namespace_is_refused(node: str, ns: str) -> None:
    with pytest.raises(InvalidNameError):
        resolve_name('chatter', ns, node, None)


def test_absolute_rule_replaces_only_its_exact_name() -> None:
    rules = ['/bar/foo:=/foo/bar']
    assert resolve_name('/bar/foo', '/', 'NodeName', rules) == '/foo/bar'
    assert resolve_name('/foo/bar', '/', 'NodeName', rules) == '/foo/bar'
    assert resolve_name('foo', '/bar', 'NodeName', rules) == '/foo/bar'  # expands to /bar/foo first


def test_relative_rule_is_expanded_in_the_nodes_namespace() -> None:
    assert resolve_name('foo', '/ns', 'NodeName', ['foo:=bar']) == '/ns/bar'
    assert resolve_name('/ns/foo', '/ns', 'NodeName', ['foo:=bar']) == '/ns/bar'
    # the same relative rule does not touch /foo for a node in /ns
    assert resolve_name('/foo', '/ns', 'NodeName', ['foo:=bar']) == '/foo'


def test_private_names_in_rules() -> None:
    assert resolve_name('~/debug', '/cam', 'overlay', ['~/debug:=/vt/debug']) == '/vt/debug'
    assert resolve_name('image', '/cam', 'overlay', ['image:=~/in']) == '/cam/overlay/in'


def test_node_specific_rules_apply_only_to_that_node() -> None:
    rules = ['Node1:/foo:=/foo/bar', 'Node2:/foo:=/this_one', 'Node3:/foo:=/bar/foo']
    assert resolve_name('/foo', '/', 'Node1', rules) == '/foo/bar'
    assert resolve_name('/foo', '/', 'Node2', rules) == '/this_one'
    assert resolve_name('/foo', '/', 'Node3', rules) == '/bar/foo'
    assert resolve_name('/foo', '/', 'Other', rules) == '/foo'


def test_first_matching_rule_wins_and_order_of_a_mapping_is_kept() -> None:
    assert resolve_name('a', '/', 'n', ['a:=/first', 'a:=/second']) == '/first'
    assert resolve_name('a', '/', 'n', {'/a': '/x', 'a': '/y'}) == '/x'
    assert resolve_name('a', '/', 'n', {'n:a': '/mine', 'a': '/all'}) == '/mine'
    assert resolve_name('a', '/', 'other', {'n:a': '/mine', 'a': '/all'}) == '/all'


def test_pairs_triples_and_rules_are_accepted() -> None:
    assert resolve_name('a', '/', 'n', [('a', 'b')]) == '/b'
    assert resolve_name('a', '/', 'n', [('n', 'a', 'c'), (None, 'a', 'b')]) == '/c'
    assert resolve_name('a', '/', 'n', [RemapRule(None, 'a', 'd')]) == '/d'


def test_node_rules_are_ignored_for_topics() -> None:
    rules = ['__ns:=/namespace', '__node:=remap_name', '/foobar:=/foo/bar']
    assert resolve_name('/foobar', '/', 'NodeName', rules) == '/foo/bar'


def test_url_schemes_restrict_a_rule_to_topics_or_services() -> None:
    assert resolve_name('foo', '/ns', 'n', ['rosservice://foo:=bar'], kind='service') == '/ns/bar'
    assert resolve_name('foo', '/ns', 'n', ['rosservice://foo:=bar'], kind='topic') == '/ns/foo'
    assert resolve_name('foo', '/ns', 'n', ['rostopic://foo:=bar'], kind='topic') == '/ns/bar'
    assert resolve_name('foo', '/ns', 'n', ['rostopic://foo:=bar'], kind='service') == '/ns/foo'
    assert resolve_name('foo', '/ns', 'n', ['foo:=bar'], kind='service') == '/ns/bar'


def test_invalid_replacement_is_refused_when_the_rule_is_parsed() -> None:
    with pytest.raises(InvalidNameError, match="remap rule 'a:=b c'"):
        resolve_name('a', '/', 'n', ['a:=b c'])


@pytest.mark.parametrize(
    ('rule', 'expected'),
    [
        ('chatter:=/talk', (None, 'chatter', '/talk')),
        ('talker:chatter:=/talk', ('talker', 'chatter', '/talk')),
        ('__ns:=/foo/bar', (None, '__ns', '/foo/bar')),
        ('Node1:__ns:=/foo/bar', ('Node1', '__ns', '/foo/bar')),
        ('__node:=new_name', (None, '__node', 'new_name')),
        ('__name:=new_name', (None, '__node', 'new_name')),
        ('~/debug:=/x', (None, '~/debug', '/x')),
        ('rostopic://foo:=bar', (None, 'rostopic://foo', 'bar')),
        ('n:rosservice://foo:=bar', ('n', 'rosservice://foo', 'bar')),
    ],
)
def test_parse_remap(rule: str, expected: tuple[str | None, str, str]) -> None:
    assert parse_remap(rule) == expected


@pytest.mark.parametrize(
    ('rule', 'problem'),
    [
        ('chatter', "missing ':='"),
        ('chatter:=', "empty name after ':='"),
        (':=/x', "empty name before ':='"),
        (':chatter:=/x', "empty node name before ':'"),
        ('a:b:c:=/x', "unexpected ':'"),
        ('bad-node:a:=b', 'is not a valid node name'),
        ('a:=b:=c', "more than one ':='"),
        ('__ns:=relative', 'must be absolute'),
        ('__ns:=/a/', 'must not end with a forward slash'),
        ('__node:=a/b', "'/' is not allowed"),
        ('__node:=9lives', 'must not start with a number'),
        ('__foo:=x', 'unknown special rule'),
        ('/foo/*:=/bar', 'wildcards'),
        ('foo bar:=x', "' ' is not allowed"),
    ],
)
def test_parse_remap_errors_name_the_rule(rule: str, problem: str) -> None:
    with pytest.raises(InvalidNameError) as excinfo:
        parse_remap(rule)
    assert problem in str(excinfo.value)
    assert f'remap rule {rule!r}' in str(excinfo.value)


def test_remap_node_first_rule_of_each_kind_wins_and_specific_rules_match_original_name() -> None:
    rules = ['/foobar:=/foo', '__ns:=/namespace', '__node:=remap_name', '__node:=second']
    assert remap_node('NodeName', '', rules) == ('remap_name', '/namespace')
    rules = ['Node1:__ns:=/foo/bar', 'Node2:__ns:=/this_one', 'Node1:__node:=renamed']
    assert remap_node('Node1', '/', rules) == ('renamed', '/foo/bar')
    assert remap_node('Node2', '/', rules) == ('Node2', '/this_one')
    assert remap_node('Node3', 'ns', rules) == ('Node3', '/ns')


def test_remap_rules_refuses_a_bare_string_and_unknown_items() -> None:
    with pytest.raises(InvalidNameError, match='not a string'):
        remap_rules('a:=b')  # type: ignore[arg-type]
    with pytest.raises(InvalidNameError, match='expected'):
        remap_rules([42])  # type: ignore[list-item]


def test_helpers() -> None:
    assert normalize_namespace('') == '/'
    assert normalize_namespace('cam') == '/cam'
    assert fully_qualified_node_name('overlay', '') == '/overlay'
    assert fully_qualified_node_name('overlay', '/cam') == '/cam/overlay'
