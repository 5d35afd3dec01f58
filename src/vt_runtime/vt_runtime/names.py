"""ROS 2 name expansion and remapping, exactly as rcl does it, for the in-process executor.

A node asks for ``image`` and gets ``/cam/image`` under namespace ``/cam``; a graph file remaps
``image:=/camera/external/color/image_raw``. Off ROS the executor must resolve names the way
rcl would on the robot, or a replayed graph would wire differently from the deployed one.
The rules follow rcl's sources (``rcl/src/rcl/expand_topic_name.c``, ``validate_topic_name.c``,
``remap.c``, ``arguments.c``) and the design article "Remapping Names" (design.ros2.org
``articles/static_remapping.html``):

* expansion: ``~`` is the node's private namespace (``<ns>/<node>``), ``{node}``, ``{ns}`` and
  ``{namespace}`` are substituted, relative names are prefixed by the namespace, absolute names
  stay as they are;
* remapping: the match side of each rule is expanded with the node's name and namespace and
  compared with the expanded name; the first matching rule wins and its replacement is
  expanded the same way; ``node:from:=to`` applies only to the node of that name;
  ``__ns:=/ns`` and ``__node:=name`` (or ``__name:=``) rename the node itself.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from typing import Literal, NamedTuple

from vt_msgs_py.errors import VtError

#: rmw's ``RMW_TOPIC_MAX_NAME_LENGTH`` (255, minus 8 reserved for DDS prefixes).
MAX_TOPIC_LENGTH = 255 - 8
#: rmw's ``RMW_NODE_NAME_MAX_NAME_LENGTH``.
MAX_NODE_NAME_LENGTH = 255

NAMESPACE_RULE = '__ns'
NODE_RULE = '__node'
_NODE_RULE_ALIASES = ('__node', '__name')
_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*\Z')
_SCHEMES = {'rostopic://': 'topic', 'rosservice://': 'service'}

Kind = Literal['topic', 'service']


class InvalidNameError(VtError):
    """A topic, service, node name, namespace or remap rule breaks ROS' naming rules."""

    def __init__(self, what: str, name: str, problem: str, index: int | None = None) -> None:
        self.name = name
        self.problem = problem
        self.index = index
        at = f' (at index {index})' if index is not None else ''
        super().__init__(f'{what} {name!r}: {problem}{at}')


class RemapRule(NamedTuple):
    """One parsed rule; ``node`` is ``None`` for a rule that applies to every node.

    ``match`` is ``'__ns'`` or ``'__node'`` for the node-renaming rules; ``kind`` is ``None``
    unless the match side carried ``rostopic://`` or ``rosservice://``.
    """

    node: str | None
    match: str
    replacement: str
    kind: Kind | None = None


RemapSpec = Mapping[str, str] | Iterable['str | tuple[str, str] | tuple[str | None, str, str] | RemapRule']


def validate_topic_name(name: str, what: str = 'topic name') -> None:
    """Check a (possibly relative) name as ``rcl_validate_topic_name`` does.

    :raises InvalidNameError: with rcl's reason and the offending index.
    """
    if not name:
        raise InvalidNameError(what, name, 'must not be empty')
    if name[0].isdigit():
        raise InvalidNameError(what, name, 'a token must not start with a number', 0)
    if name.endswith('/'):
        raise InvalidNameError(what, name, 'must not end with a forward slash', len(name) - 1)
    brace: int | None = None
    for index, char in enumerate(name):
        if char.isascii() and char.isalnum():
            if char.isdigit() and brace is not None and index == brace + 1:
                raise InvalidNameError(what, name, 'a substitution must not start with a number', index)
        elif char == '_':
            continue
        elif char == '/':
            if brace is not None:
                raise InvalidNameError(what, name, "a substitution may hold only alphanumerics and '_'", index)
        elif char == '~':
            if index != 0:
                raise InvalidNameError(what, name, "'~' is allowed only as the first character", index)
        elif char == '{':
            if brace is not None:
                raise InvalidNameError(what, name, 'substitutions must not be nested', index)
            brace = index
        elif char == '}':
            if brace is None:
                raise InvalidNameError(what, name, "unmatched '}'", index)
            brace = None
        else:
            inside = 'a substitution' if brace is not None else 'a name'
            raise InvalidNameError(
                what, name, f"{char!r} is not allowed in {inside} (alphanumerics, '_', '/', '~', '{{}}')", index
            )
    if brace is not None:
        raise InvalidNameError(what, name, "unmatched '{'", brace)
    if len(name) > 1 and name[0] == '~' and name[1] != '/':
        raise InvalidNameError(what, name, "'~' must be followed by '/'", 1)
    for index in range(len(name) - 1):
        if name[index] == '/' and name[index + 1].isdigit():
            raise InvalidNameError(what, name, 'a token must not start with a number', index + 1)


def validate_full_name(name: str, what: str = 'topic name') -> None:
    """Check an expanded name as ``rmw_validate_full_topic_name`` does."""
    if not name:
        raise InvalidNameError(what, name, 'must not be empty')
    if name[0] != '/':
        raise InvalidNameError(what, name, "must be absolute (start with '/')", 0)
    if name.endswith('/'):
        raise InvalidNameError(what, name, 'must not end with a forward slash', len(name) - 1)
    for index, char in enumerate(name):
        if not (char == '/' or char == '_' or (char.isascii() and char.isalnum())):
            raise InvalidNameError(what, name, f"{char!r} is not allowed (alphanumerics, '_', '/')", index)
    _check_tokens(name, what)
    if len(name) > MAX_TOPIC_LENGTH:
        raise InvalidNameError(what, name, f'longer than {MAX_TOPIC_LENGTH} characters')


def _check_tokens(name: str, what: str) -> None:
    for index in range(1, len(name)):
        if name[index] == '/' and name[index - 1] == '/':
            raise InvalidNameError(what, name, 'must not contain repeated forward slashes', index)
        if name[index].isdigit() and name[index - 1] == '/':
            raise InvalidNameError(what, name, 'a token must not start with a number', index)


def validate_node_name(name: str) -> None:
    """Check a node name as ``rmw_validate_node_name`` does (one token, no slashes)."""
    if not name:
        raise InvalidNameError('node name', name, 'must not be empty')
    if name[0].isdigit():
        raise InvalidNameError('node name', name, 'must not start with a number', 0)
    for index, char in enumerate(name):
        if not (char == '_' or (char.isascii() and char.isalnum())):
            raise InvalidNameError('node name', name, f"{char!r} is not allowed (alphanumerics and '_')", index)
    if len(name) > MAX_NODE_NAME_LENGTH:
        raise InvalidNameError('node name', name, f'longer than {MAX_NODE_NAME_LENGTH} characters')


def normalize_namespace(namespace: str) -> str:
    """The namespace rcl_node_init would use: ``''`` -> ``'/'``, ``'cam'`` -> ``'/cam'``; validated."""
    if not namespace:
        return '/'
    if namespace[0] != '/':
        namespace = '/' + namespace
    validate_namespace(namespace)
    return namespace


def validate_namespace(namespace: str) -> None:
    """Check a node namespace as ``rmw_validate_namespace`` does (absolute, ``'/'`` allowed)."""
    if namespace == '/':
        return
    validate_full_name(namespace, 'namespace')


def expand_name(name: str, namespace: str, node_name: str) -> str:
    """The fully qualified name of ``name`` for a node, as ``rcl_expand_topic_name`` computes it.

    :param name: as the node wrote it: ``image``, ``/joint_states``, ``~/debug``, ``{node}/out``.
    :param namespace: the node's namespace (``''`` and relative forms are normalized).
    :param node_name: the node's (remapped) name.
    :raises InvalidNameError: for an invalid name, node name, namespace or substitution.
    """
    validate_topic_name(name)
    validate_node_name(node_name)
    namespace = normalize_namespace(namespace)
    output = name
    if output[0] == '~':
        output = (namespace if namespace != '/' else '') + '/' + node_name + output[1:]
    if '{' in output:
        output = _substitute(name, output, namespace, node_name)
    if output[0] != '/':
        output = (namespace if namespace != '/' else '') + '/' + output
    validate_full_name(output, f'topic name {name!r} expanded to')
    return output


def _substitute(original: str, text: str, namespace: str, node_name: str) -> str:
    def replace(match: re.Match[str]) -> str:
        key = match.group(1)
        if key == 'node':
            return node_name
        if key in ('ns', 'namespace'):
            return namespace
        raise InvalidNameError('topic name', original, f'unknown substitution {{{key}}} (known: node, ns, namespace)')

    return re.sub(r'\{([^}]*)\}', replace, text)


def parse_remap(rule: str) -> tuple[str | None, str, str]:
    """Split one remap rule in ROS syntax into ``(node_or_None, from, to)``.

    Accepts ``from:=to``, ``node:from:=to``, ``__ns:=/ns``, ``__node:=name`` (``__name:=`` is
    rcl's older spelling and is returned as ``'__node'``), and ``rostopic://`` /
    ``rosservice://`` on the match side (kept in ``from``; see :func:`parse_remap_rule`).

    :raises InvalidNameError: for a malformed rule, naming the rule and the part at fault.
    """
    parsed = parse_remap_rule(rule)
    scheme = next((s for s, k in _SCHEMES.items() if k == parsed.kind), '')
    return parsed.node, scheme + parsed.match, parsed.replacement


def parse_remap_rule(rule: str) -> RemapRule:
    """Parse and validate one rule into a :class:`RemapRule` (see :func:`parse_remap`)."""
    if not isinstance(rule, str):
        raise InvalidNameError('remap rule', str(rule), 'must be a string "from:=to"')
    if ':=' not in rule:
        raise InvalidNameError('remap rule', rule, "missing ':=' (expected from:=to)")
    left, _, right = rule.partition(':=')
    if ':=' in right:
        raise InvalidNameError('remap rule', rule, "more than one ':='")
    node: str | None = None
    scheme = next((s for s in _SCHEMES if left.startswith(s)), None)
    body = left[len(scheme):] if scheme else left
    if scheme is None and ':' in left:
        node, _, body = left.partition(':')
        if not node:
            raise InvalidNameError('remap rule', rule, "empty node name before ':'")
        if not _TOKEN.match(node):
            raise InvalidNameError('remap rule', rule, f'node name prefix {node!r} is not a valid node name')
        scheme = next((s for s in _SCHEMES if body.startswith(s)), None)
        body = body[len(scheme):] if scheme else body
    if ':' in body:
        raise InvalidNameError('remap rule', rule, f"unexpected ':' in the match side {body!r}")
    if not body:
        raise InvalidNameError('remap rule', rule, "empty name before ':='")
    if not right:
        raise InvalidNameError('remap rule', rule, "empty name after ':='")
    kind = _SCHEMES[scheme] if scheme else None
    if body in (NAMESPACE_RULE, *_NODE_RULE_ALIASES):
        if scheme:
            raise InvalidNameError('remap rule', rule, f'{body} does not take {scheme}')
        return _node_rule(rule, node, body, right)
    if body.startswith('__'):
        raise InvalidNameError('remap rule', rule, f'unknown special rule {body!r} (known: __ns, __node)')
    if '*' in body:
        raise InvalidNameError('remap rule', rule, "wildcards '*' and '**' are not implemented by rcl")
    _wrap(rule, lambda: validate_topic_name(body, 'match name'))
    _wrap(rule, lambda: validate_topic_name(right, 'replacement name'))
    return RemapRule(node, body, right, kind)


def _node_rule(rule: str, node: str | None, body: str, right: str) -> RemapRule:
    if body == NAMESPACE_RULE:
        if right[0] != '/':
            raise InvalidNameError('remap rule', rule, f'namespace {right!r} must be absolute')
        _wrap(rule, lambda: validate_namespace(right))
        return RemapRule(node, NAMESPACE_RULE, right)
    _wrap(rule, lambda: validate_node_name(right))
    return RemapRule(node, NODE_RULE, right)


def _wrap(rule: str, check: object) -> None:
    try:
        check()  # type: ignore[operator]
    except InvalidNameError as exc:
        raise InvalidNameError('remap rule', rule, str(exc)) from None


def remap_rules(remappings: RemapSpec | None) -> list[RemapRule]:
    """Normalize every accepted remapping form into an ordered list of rules.

    Accepted: a mapping ``{'from': 'to'}`` (a key ``'node:from'`` is node-specific), or an
    iterable of ``'from:=to'`` strings, ``(from, to)`` pairs, ``(node, from, to)`` triples or
    :class:`RemapRule`. Order is kept: the first matching rule wins, as in rcl.
    """
    if remappings is None:
        return []
    if isinstance(remappings, str):
        raise InvalidNameError('remappings', remappings, 'expected a list of rules or a mapping, not a string')
    items: Iterable = (f'{k}:={v}' for k, v in remappings.items()) if isinstance(remappings, Mapping) else remappings
    rules: list[RemapRule] = []
    for item in items:
        if isinstance(item, RemapRule):
            rules.append(item)
        elif isinstance(item, str):
            rules.append(parse_remap_rule(item))
        elif isinstance(item, (tuple, list)) and len(item) == 2:
            rules.append(parse_remap_rule(f'{item[0]}:={item[1]}'))
        elif isinstance(item, (tuple, list)) and len(item) == 3:
            prefix = f'{item[0]}:' if item[0] else ''
            rules.append(parse_remap_rule(f'{prefix}{item[1]}:={item[2]}'))
        else:
            raise InvalidNameError('remap rule', repr(item), 'expected "from:=to", (from, to) or (node, from, to)')
    return rules


def resolve_name(
    name: str,
    namespace: str,
    node_name: str,
    remappings: RemapSpec | None = None,
    *,
    kind: Kind = 'topic',
) -> str:
    """The fully qualified, remapped name a node's ``name`` refers to (``rcl_node_resolve_name``).

    :param name: the name the node used (relative, absolute or private).
    :param namespace: the node's namespace, after ``__ns`` remapping.
    :param node_name: the node's name, after ``__node`` remapping.
    :param remappings: rules in any form :func:`remap_rules` accepts; ``__ns``/``__node``
        rules are ignored here (see :func:`remap_node`).
    :param kind: ``'service'`` lets ``rosservice://`` rules apply instead of ``rostopic://``.
    :raises InvalidNameError: for invalid names or an invalid replacement.
    """
    namespace = normalize_namespace(namespace)
    expanded = expand_name(name, namespace, node_name)
    for rule in remap_rules(remappings):
        if rule.match in (NAMESPACE_RULE, NODE_RULE) or (rule.kind is not None and rule.kind != kind):
            continue
        if rule.node is not None and rule.node != node_name:
            continue
        try:
            match = expand_name(rule.match, namespace, node_name)
        except InvalidNameError:
            continue  # rcl: "Expansion failed with this rule, try another"
        if match == expanded:
            return expand_name(rule.replacement, namespace, node_name)
    return expanded


def remap_node(node_name: str, namespace: str, remappings: RemapSpec | None = None) -> tuple[str, str]:
    """Apply ``__node`` and ``__ns`` rules: the ``(name, namespace)`` the node really gets.

    As in ``rcl_node_init``, node-specific rules (``talker:__node:=x``) match the node's
    original name, and the first matching rule of each kind wins.
    """
    validate_node_name(node_name)
    new_name, new_namespace = node_name, normalize_namespace(namespace)
    name_done = namespace_done = False
    for rule in remap_rules(remappings):
        if rule.node is not None and rule.node != node_name:
            continue
        if rule.match == NODE_RULE and not name_done:
            new_name, name_done = rule.replacement, True
        elif rule.match == NAMESPACE_RULE and not namespace_done:
            new_namespace, namespace_done = rule.replacement, True
    return new_name, new_namespace


def fully_qualified_node_name(node_name: str, namespace: str) -> str:
    """``/ns/node`` (``/node`` in the root namespace), the form params files and ``ros2 node list`` use."""
    namespace = normalize_namespace(namespace)
    return (namespace if namespace != '/' else '') + '/' + node_name
