"""Graph files: one YAML description of a deployment, run in-process or by ``ros2 launch``.

DESIGN.md asks that the robot graph and the replayed graph cannot drift apart, so one file
feeds both the in-process executor (``vt-graph run``) and ``graph.launch.py``::

    realtime: false            # optional: the graph needs the wall clock (ptys, sockets, servers)
    nodes:
      - package: vt_overlay
        executable: overlay_node          # the console script, also a 'vt_runtime.nodes' entry point
        name: overlay
        namespace: /camera                # optional
        parameters:                       # optional: dicts and params files (relative to this file)
          - {rig_file: ../rig/sample.yaml}
          - params/overlay.yaml
        remappings:                       # optional: 'from:=to' or [from, to]
          - image:=/camera/external/color/image_raw
        realtime: false                   # optional: this node alone needs the wall clock

Validation fails once, naming the file and field
(``sim_demo.yaml: nodes[2].executable: 'overlay' is not a node of package vt_overlay (known:
overlay_node)``). Node classes are found through the ``vt_runtime.nodes`` entry-point group,
whose entry name is the executable and whose distribution must be ``package``.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml
from vt_runtime.names import (
    NAMESPACE_RULE,
    NODE_RULE,
    InvalidNameError,
    fully_qualified_node_name,
    normalize_namespace,
    parse_remap_rule,
    validate_node_name,
)
from vt_runtime.param_files import flatten_param_dict, load_params_file

ENTRY_POINT_GROUP = 'vt_runtime.nodes'
_TOP_KEYS = {'nodes', 'realtime', 'description'}
_NODE_KEYS = {'package', 'executable', 'name', 'namespace', 'parameters', 'remappings', 'realtime'}


@dataclasses.dataclass(frozen=True)
class ParamsFile:
    """A ``--params-file`` entry, as an absolute path."""

    path: Path


@dataclasses.dataclass(frozen=True)
class NodeSpec:
    """One validated node of a graph file.

    :param parameters: in order; each a flat ``{name: value}`` dict or a :class:`ParamsFile`.
    :param remappings: ``(from, to)`` pairs in order (the first matching rule wins).
    """

    package: str
    executable: str
    name: str
    namespace: str
    parameters: tuple[Mapping[str, Any] | ParamsFile, ...]
    remappings: tuple[tuple[str, str], ...]
    realtime: bool
    source: str = ''
    field: str = ''

    @property
    def fully_qualified_name(self) -> str:
        return fully_qualified_node_name(self.name, self.namespace)

    def remap_rules(self) -> list[str]:
        """The remappings as ROS rules ``from:=to``, the form the executor and ``ros2 run`` take."""
        return [f'{src}:={dst}' for src, dst in self.remappings]

    def resolved_parameters(self, overrides: Mapping[str, Any] | None = None,
                            origins: dict[str, str] | None = None) -> dict[str, Any]:
        """Every parameter value this node gets: dicts and files in order, then ``overrides``.

        :param origins: if given, filled with where each value comes from (``params.yaml:7``,
            ``graph.yaml: nodes[0].parameters[1]``, ``--param``), for the node's declare-time
            errors (a value of the wrong type is found only then).
        """
        values: dict[str, Any] = {}
        found: dict[str, str] = {}
        for index, source in enumerate(self.parameters):
            if isinstance(source, ParamsFile):
                values.update(load_params_file(source.path, self.fully_qualified_name, found))
            else:
                values.update(source)
                found.update(dict.fromkeys(source, f'{self.source}: {self.field}.parameters[{index}]'))
        values.update(overrides or {})
        found.update(dict.fromkeys(overrides or {}, '--param'))
        if origins is not None:
            origins.update(found)
        return values

    def load_class(self) -> type:
        """Import the node class registered for ``executable`` (``vt_runtime.nodes`` entry point).

        :raises ConfigError: naming the field if it is not registered or does not import.
        """
        entry = find_node_entry_point(self.package, self.executable, self.source, self.field)
        where = f'{self.field}.executable' if self.field else 'executable'
        try:
            cls = entry.load()
        except Exception as exc:
            raise ConfigError(self.source, where,
                              f'{entry.value} failed to import: {type(exc).__name__}: {exc}') from exc
        if not isinstance(cls, type):
            raise ConfigError(self.source, where, f'{entry.value} is not a class')
        return cls


@dataclasses.dataclass(frozen=True)
class Graph:
    """A validated graph file."""

    path: Path
    nodes: tuple[NodeSpec, ...]
    realtime: bool
    description: str = ''

    @property
    def needs_realtime(self) -> bool:
        """True if the graph or any node asks for the wall clock."""
        return self.realtime or any(node.realtime for node in self.nodes)


def _normalize(dist_name: str) -> str:
    return re.sub(r'[-_.]+', '-', dist_name).lower()


def node_entry_points() -> dict[str, dict[str, importlib.metadata.EntryPoint]]:
    """``{package: {executable: entry point}}`` for every installed node class."""
    table: dict[str, dict[str, importlib.metadata.EntryPoint]] = {}
    for entry in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(entry, 'dist', None)
        package = dist.name if dist is not None else entry.value.split('.', 1)[0]
        table.setdefault(_normalize(package), {})[entry.name] = entry
    return table


def find_node_entry_point(package: str, executable: str, source: str = '',
                          field: str = '') -> importlib.metadata.EntryPoint:
    """The entry point of ``package``'s ``executable``, or a :class:`ConfigError` listing what exists.

    :param source: the graph file's name and ``field`` the node's (``nodes[2]``), for the error.
    """
    table = node_entry_points()
    nodes = table.get(_normalize(package))
    prefix = f'{field}.' if field else ''
    if nodes is None:
        known = ', '.join(sorted(table)) or 'none installed'
        raise ConfigError(source, f'{prefix}package',
                          f'{package!r} has no nodes registered under {ENTRY_POINT_GROUP!r} (packages with nodes: '
                          f'{known})')
    if executable not in nodes:
        known = ', '.join(sorted(nodes))
        raise ConfigError(source, f'{prefix}executable',
                          f'{executable!r} is not a node of package {package} (known: {known})')
    return nodes[executable]


def load_graph(path: str | Path, check_nodes: bool = True) -> Graph:
    """Read and validate a graph file.

    :param check_nodes: also check that every executable is a registered node class (off for
        the launch file, where ``ros2 launch`` finds executables itself).
    :raises ConfigError: naming the file and field, e.g. ``g.yaml: nodes[1].name: ...``.
    """
    path = Path(path)
    return parse_graph(load_yaml(path, 'graph file'), path, check_nodes=check_nodes)


def parse_graph(document: Any, path: Path, check_nodes: bool = True) -> Graph:
    """Validate the document of a graph file; ``path`` names it and anchors relative params files."""
    source = path.name
    if not isinstance(document, dict):
        raise ConfigError(source, '', 'a graph file must be a mapping with a "nodes:" list')
    unknown = sorted(set(map(str, document)) - _TOP_KEYS)
    if unknown:
        raise ConfigError(source, unknown[0], f'unknown key (known: {", ".join(sorted(_TOP_KEYS))})')
    realtime = _bool(document.get('realtime', False), source, 'realtime')
    description = document.get('description', '')
    if not isinstance(description, str):
        raise ConfigError(source, 'description', 'must be a string')
    raw_nodes = document.get('nodes')
    if not isinstance(raw_nodes, list) or not raw_nodes:
        raise ConfigError(source, 'nodes', 'must be a non-empty list of nodes')
    nodes: list[NodeSpec] = []
    seen: dict[str, str] = {}
    for index, raw in enumerate(raw_nodes):
        field = f'nodes[{index}]'
        node = _parse_node(raw, source, field, path.parent.resolve())
        if check_nodes:
            find_node_entry_point(node.package, node.executable, source, field)
        fqn = node.fully_qualified_name
        if fqn in seen:
            raise ConfigError(source, f'{field}.name', f'{fqn} is already the name of {seen[fqn]}')
        seen[fqn] = field
        nodes.append(node)
    return Graph(path=path.resolve(), nodes=tuple(nodes), realtime=realtime, description=description)


def _bool(value: Any, source: str, field: str) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(source, field, f'expected true or false, got {value!r}')
    return value


def _string(raw: dict, key: str, source: str, field: str, required: bool = True) -> str:
    value = raw.get(key)
    if value is None and not required:
        return ''
    if not isinstance(value, str) or not value.strip():
        problem = 'is required' if value is None else f'expected a non-empty string, got {value!r}'
        raise ConfigError(source, f'{field}.{key}', problem)
    return value.strip()


def _parse_node(raw: Any, source: str, field: str, base: Path) -> NodeSpec:
    if not isinstance(raw, dict):
        raise ConfigError(source, field, f'expected a mapping with package, executable and name, got {raw!r}')
    unknown = sorted(set(map(str, raw)) - _NODE_KEYS)
    if unknown:
        raise ConfigError(source, f'{field}.{unknown[0]}', f'unknown key (known: {", ".join(sorted(_NODE_KEYS))})')
    package = _string(raw, 'package', source, field)
    executable = _string(raw, 'executable', source, field)
    name = _string(raw, 'name', source, field)
    try:
        validate_node_name(name)
        namespace = normalize_namespace(_string(raw, 'namespace', source, field, required=False))
    except InvalidNameError as exc:
        key = 'name' if 'node name' in str(exc) else 'namespace'
        raise ConfigError(source, f'{field}.{key}', str(exc)) from None
    realtime = _bool(raw.get('realtime', False), source, f'{field}.realtime')
    parameters = _parse_parameters(raw.get('parameters', []), source, f'{field}.parameters', base)
    remappings = _parse_remappings(raw.get('remappings', []), source, f'{field}.remappings')
    return NodeSpec(package, executable, name, namespace, parameters, remappings, realtime, source, field)


def _parse_parameters(raw: Any, source: str, field: str, base: Path) -> tuple[Mapping[str, Any] | ParamsFile, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ConfigError(source, field, 'expected a list of dicts and params-file paths')
    out: list[Mapping[str, Any] | ParamsFile] = []
    for index, item in enumerate(raw):
        where = f'{field}[{index}]'
        if isinstance(item, str):
            file = (base / item).resolve()
            if not file.is_file():
                raise ConfigError(source, where, f'params file {item!r} not found (looked at {file})')
            out.append(ParamsFile(file))
        elif isinstance(item, dict):
            out.append(flatten_param_dict(item, source, where))
        else:
            raise ConfigError(source, where, f'expected a dict or a params-file path, got {item!r}')
    return tuple(out)


def _parse_remappings(raw: Any, source: str, field: str) -> tuple[tuple[str, str], ...]:
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ConfigError(source, field, "expected a list of 'from:=to' rules or [from, to] pairs")
    out: list[tuple[str, str]] = []
    for index, item in enumerate(raw):
        where = f'{field}[{index}]'
        if isinstance(item, list) and len(item) == 2 and all(isinstance(x, str) for x in item):
            rule_text = f'{item[0]}:={item[1]}'
        elif isinstance(item, str):
            rule_text = item
        else:
            raise ConfigError(source, where, f"expected 'from:=to' or [from, to], got {item!r}")
        try:
            rule = parse_remap_rule(rule_text)
        except InvalidNameError as exc:
            raise ConfigError(source, where, str(exc)) from None
        if rule.match in (NAMESPACE_RULE, NODE_RULE):
            raise ConfigError(source, where, f'{rule.match} rules are not allowed here; use the node\'s '
                                             '"name:" and "namespace:" fields')
        src = rule_text.partition(':=')[0]
        out.append((src, rule.replacement))
    return tuple(out)


def launch_node_arguments(graph: Graph) -> list[dict[str, Any]]:
    """Keyword arguments of one ``launch_ros.actions.Node`` per graph node (pure; no launch import).

    Parameters keep their order (dicts as dicts, files as absolute path strings), remappings
    become ``(from, to)`` tuples; launch_ros turns them into ``--params-file`` and ``-r``.
    """
    out = []
    for node in graph.nodes:
        out.append({
            'package': node.package,
            'executable': node.executable,
            'name': node.name,
            'namespace': node.namespace,
            'parameters': [str(p.path) if isinstance(p, ParamsFile) else dict(p) for p in node.parameters],
            'remappings': list(node.remappings),
            'output': 'screen',
        })
    return out


def parse_param_overrides(texts: list[str], graph: Graph, source: str = '--param') -> dict[int, dict[str, Any]]:
    """``['overlay.alpha:=0.5', '/cam/overlay.variant:=binbars']`` -> ``{node index: {param: value}}``.

    The part before the first ``.`` names the node (its name, or its fully qualified name);
    the value is YAML, as ``ros2 run ... -p name:=value`` reads it.

    :raises ConfigError: for a malformed override or a node the graph does not have.
    """
    from vt_runtime.param_files import parse_param_value

    by_node: dict[int, dict[str, Any]] = {}
    for text in texts:
        left, sep, value_text = text.partition(':=')
        node_name, dot, name = left.partition('.')
        if not sep or not dot or not node_name or not name:
            raise ConfigError(source, text, "expected NODE.PARAMETER:=VALUE, e.g. 'overlay.alpha:=0.5'")
        matches = [i for i, node in enumerate(graph.nodes)
                   if node_name in (node.name, node.fully_qualified_name)]
        if not matches:
            known = ', '.join(node.fully_qualified_name for node in graph.nodes)
            raise ConfigError(source, text, f'no node {node_name!r} in {graph.path.name} (nodes: {known})')
        if len(matches) > 1:
            names = ', '.join(graph.nodes[i].fully_qualified_name for i in matches)
            raise ConfigError(source, text, f'{node_name!r} is ambiguous ({names}); use the full name')
        by_node.setdefault(matches[0], {})[name] = parse_param_value(value_text, source, text)
    return by_node
