"""ROS 2 parameter files (``--params-file``) read the way rcl and rclpy read them.

The in-process executor must give a node the same parameter values a ``ros2 launch`` of the
same graph would, so this follows ``rcl_yaml_param_parser`` and rclpy's override lookup
(``rclpy/src/rclpy/node.cpp``, ``_populate_node_parameters_from_rcl_params``):

* top-level keys name nodes: ``overlay``, ``/cam/overlay``, or nested namespaces
  (``cam: {overlay: {ros__parameters: ...}}`` is ``/cam/overlay``); a missing leading ``/`` is
  added;
* wildcards: ``/*`` matches one name token, ``/**`` any number (``/**`` is every node), exactly
  rclpy's regex rewrite ``/*`` -> ``(/\\w+)``;
* parameters sit under ``ros__parameters``; nested mappings join with ``.``
  (``camera: {fps: 15}`` is ``camera.fps``);
* values are bool, int, float, string or a non-empty list of one of those; rcl refuses
  ``null``, empty lists, mixed lists and lists of lists, and so do we, naming file, line and key;
* entries are applied in file order, later ones overriding earlier ones (files given later
  override files given earlier).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from vt_msgs_py.errors import ConfigError

PARAMS_KEY = 'ros__parameters'

_SCALARS = (bool, int, float, str)


class _Loc:
    """Where a YAML node sits, for error messages (``file:line``)."""

    def __init__(self, source: str, node: yaml.Node) -> None:
        self.text = f'{source}:{node.start_mark.line + 1}'


def _construct_scalar(node: yaml.ScalarNode) -> Any:
    return yaml.SafeLoader(stream='').construct_object(node, deep=True)


def _compose(text: str, source: str) -> yaml.Node | None:
    try:
        return yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'{source}:{mark.line + 1}' if mark is not None else source
        problem = getattr(exc, 'problem', None) or str(exc)
        column = f' (column {mark.column + 1})' if mark is not None else ''
        raise ConfigError(where, '', f'not valid YAML: {problem}{column}') from None


def read_params_file(path: str | Path) -> list[tuple[str, dict[str, Any]]]:
    """Every ``(node name pattern, {parameter: value})`` entry of a params file, in file order.

    :raises ConfigError: naming the file, line and key for unreadable YAML or a bad value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(str(path), '', f'cannot read parameters file: {exc.strerror or exc}') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), '', f'cannot read parameters file: not UTF-8 text ({exc})') from None
    return parse_params_text(text, str(path))


def parse_params_text(text: str, source: str) -> list[tuple[str, dict[str, Any]]]:
    """Parse the text of a params file (see :func:`read_params_file`); ``source`` names it in errors."""
    root = _compose(text, source)
    if root is None:
        return []
    if not isinstance(root, yaml.MappingNode):
        raise ConfigError(source, '', 'a parameters file must be a mapping of node names')
    entries: list[tuple[str, dict[str, Any]]] = []
    _walk_nodes(root, [], source, entries)
    return entries


def _key_text(key: yaml.Node, source: str) -> str:
    if not isinstance(key, yaml.ScalarNode):
        raise ConfigError(_Loc(source, key).text, '', 'keys must be plain names')
    return str(key.value)


def _walk_nodes(node: yaml.MappingNode, path: list[str], source: str,
                entries: list[tuple[str, dict[str, Any]]]) -> None:
    for key_node, value_node in node.value:
        key = _key_text(key_node, source)
        where = _Loc(source, key_node).text
        if key == PARAMS_KEY:
            if not path:
                raise ConfigError(where, PARAMS_KEY, 'must sit under a node name (e.g. "overlay:" or "/**:")')
            node_name = '/'.join(part.strip('/') for part in path)
            node_name = '/' + node_name.lstrip('/')
            params: dict[str, Any] = {}
            if not isinstance(value_node, yaml.MappingNode):
                if isinstance(value_node, yaml.ScalarNode) and value_node.value in ('', '~', 'null'):
                    entries.append((node_name, params))
                    continue
                raise ConfigError(where, f'{node_name}.{PARAMS_KEY}', 'must be a mapping of parameters')
            _walk_params(value_node, '', source, node_name, params)
            entries.append((node_name, params))
            continue
        if not isinstance(value_node, yaml.MappingNode):
            field = '/'.join([*path, key])
            raise ConfigError(
                where, field, f'expected a node name with "{PARAMS_KEY}:" below it, found a value '
                f'(parameters go under <node>: {PARAMS_KEY}:)'
            )
        _validate_name_part(key, where)
        _walk_nodes(value_node, [*path, key], source, entries)


def _validate_name_part(key: str, where: str) -> None:
    for token in key.strip('/').split('/'):
        if token in ('*', '**'):
            continue
        if not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*', token):
            raise ConfigError(where, key, f'{token!r} is not a valid node name or namespace token')


def _walk_params(node: yaml.MappingNode, prefix: str, source: str, node_name: str,
                 params: dict[str, Any]) -> None:
    for key_node, value_node in node.value:
        key = _key_text(key_node, source)
        name = f'{prefix}.{key}' if prefix else key
        if isinstance(value_node, yaml.MappingNode):
            _walk_params(value_node, name, source, node_name, params)
            continue
        params[name] = _param_value(value_node, source, f'{node_name}.{PARAMS_KEY}.{name}')


def _param_value(node: yaml.Node, source: str, field: str) -> Any:
    where = _Loc(source, node).text
    if isinstance(node, yaml.ScalarNode):
        value = _construct_scalar(node)
        if value is None:
            raise ConfigError(where, field, 'has no value (rcl refuses null parameters)')
        if not isinstance(value, _SCALARS):
            raise ConfigError(where, field, f'{node.value!r} is not a bool, int, float or string')
        return value
    if isinstance(node, yaml.SequenceNode):
        if not node.value:
            raise ConfigError(where, field, 'an empty list has no parameter type (rcl cannot load it); '
                                            'leave it out to keep the default')
        items = []
        for index, item in enumerate(node.value):
            if not isinstance(item, yaml.ScalarNode):
                raise ConfigError(where, f'{field}[{index}]', 'lists must hold plain values (no nesting)')
            items.append(_param_value(item, source, f'{field}[{index}]'))
        kinds = {type(item) for item in items}
        if len(kinds) > 1:
            names = ', '.join(sorted(k.__name__ for k in kinds))
            raise ConfigError(where, field, f'a list must hold one type, found {names} (write 1.0, not 1)')
        return items
    raise ConfigError(where, field, 'unsupported YAML node')


def _pattern_regex(pattern: str) -> re.Pattern[str]:
    """rclpy's rewrite: ``/*`` -> ``(/\\w+)``, so ``/**`` -> ``(/\\w+)*``; the rest is literal."""
    parts = pattern.split('/*')
    return re.compile(r'(/\w+)'.join(re.escape(part) for part in parts).replace(r'(/\w+)\*', r'(/\w+)*'))


def matches(pattern: str, node_fqn: str) -> bool:
    """Whether a params-file node key (``/**``, ``/cam/*``, ``overlay``) applies to ``node_fqn``."""
    if not pattern.startswith('/'):
        pattern = '/' + pattern
    return _pattern_regex(pattern).fullmatch(node_fqn) is not None


def params_for_node(entries: Iterable[tuple[str, dict[str, Any]]], node_fqn: str) -> dict[str, Any]:
    """Merge the entries that apply to ``node_fqn`` (``/ns/name``), later entries winning."""
    merged: dict[str, Any] = {}
    for pattern, params in entries:
        if matches(pattern, node_fqn):
            merged.update(params)
    return merged


def load_params_file(path: str | Path, node_fqn: str) -> dict[str, Any]:
    """``{parameter: value}`` that ``--params-file path`` gives the node ``node_fqn`` (``/ns/name``).

    :raises ConfigError: naming the file, line and key.
    """
    return params_for_node(read_params_file(path), node_fqn)


def parse_param_value(text: str, source: str = 'command line', field: str = '') -> Any:
    """A value written as on ``ros2 run ... -p name:=value``: YAML (``1``, ``0.5``, ``true``, ``[1, 2]``)."""
    node = _compose(text, source)
    if node is None:
        raise ConfigError(source, field, 'has no value')
    value = _param_value(node, source, field)
    return value


def check_param_value(value: Any, source: str, field: str) -> Any:
    """Apply the params-file value rules to a Python value (inline graph parameters, CLI values)."""
    if value is None:
        raise ConfigError(source, field, 'has no value (rcl refuses null parameters)')
    if isinstance(value, _SCALARS):
        return value
    if isinstance(value, (list, tuple)):
        if not value:
            raise ConfigError(source, field, 'an empty list has no parameter type (rcl cannot load it); '
                                             'leave it out to keep the default')
        for index, item in enumerate(value):
            if not isinstance(item, _SCALARS):
                raise ConfigError(source, f'{field}[{index}]', 'lists must hold plain values (no nesting)')
        kinds = {type(item) for item in value}
        if len(kinds) > 1:
            names = ', '.join(sorted(k.__name__ for k in kinds))
            raise ConfigError(source, field, f'a list must hold one type, found {names} (write 1.0, not 1)')
        return list(value)
    raise ConfigError(source, field, f'{value!r} is not a bool, int, float, string or list of one of those')


def flatten_param_dict(values: Mapping[str, Any], source: str, field: str, prefix: str = '') -> dict[str, Any]:
    """``{'camera': {'fps': 15}}`` -> ``{'camera.fps': 15}``, validated (launch_ros flattens the same way)."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        if not isinstance(key, str) or not key:
            raise ConfigError(source, field, f'parameter names must be non-empty strings, got {key!r}')
        name = f'{prefix}.{key}' if prefix else key
        if isinstance(value, Mapping):
            flat.update(flatten_param_dict(value, source, field, name))
        else:
            flat[name] = check_param_value(value, source, f'{field}.{name}')
    return flat
