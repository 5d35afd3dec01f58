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
* an unquoted value is typed as rcl's ``get_value`` (``parse.c``) types it, not by YAML 1.1:
  the words ``true/True/TRUE/yes/Yes/YES/y/Y/on/On/ON`` (and their false counterparts, ``n``
  and ``N`` included) are bools; then C ``strtol(value, 0)`` (decimal, ``0x`` hex, ``0`` octal;
  no ``_``, no ``0b``) in int64 range is an int; then ``strtod`` (``5e-1``, ``1.``, ``inf``,
  ``nan``, hex floats, and YAML's ``.inf``/``-.inf``/``.nan``) without overflow is a float;
  anything else (``12:30``, ``1_000``, ``0b11``) is a string; a quoted value is always a string.
  ``~`` and ``null`` are refused (rcl would make them the string ``'null'``, never what was meant);
* entries are applied in file order, later ones overriding earlier ones (files given later
  override files given earlier).

Each value's origin (``file:line``) can be collected beside it (``origins=``): a value that
parses but has the wrong type for the node's parameter is found only when the node declares it,
and that error must still point at the line to fix.
"""

from __future__ import annotations

import math
import re
import sys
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


_TRUE = frozenset(['Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'])
_FALSE = frozenset(['N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'])
_NULL = frozenset(('', '~', 'null', 'Null', 'NULL'))
_C_SPACE = '[ \t\n\v\f\r]*'
#: what C's strtol(value, &end, 0) consumes whole (with its leading white space)
_STRTOL = re.compile(_C_SPACE + r'([+-]?)(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)')
#: what C's strtod consumes whole: decimal, hex, inf/infinity, nan/nan(chars), any case
_STRTOD = re.compile(
    _C_SPACE + r'[+-]?(?:(?P<dec>(?:[0-9]+\.?[0-9]*|\.[0-9]+))(?:[eE][+-]?[0-9]+)?'
    r'|0[xX](?P<hex>[0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)(?:[pP][+-]?[0-9]+)?'
    r'|(?P<inf>[iI][nN][fF](?:[iI][nN][iI][tT][yY])?)|[nN][aA][nN](?:\([0-9A-Za-z_]*\))?)')
_YAML_FLOATS = {f'{sign}.{word}': float(f'{sign or "+"}{word}') for sign in ('', '+', '-')
                for word in ('inf', 'Inf', 'INF')} | {'.nan': math.nan, '.NaN': math.nan, '.NAN': math.nan}


def rcl_scalar(text: str, quoted: bool) -> bool | int | float | str | None:
    """Type one scalar as ``rcl_yaml_param_parser``'s ``get_value`` does (``None``: a null).

    :param text: the scalar as written (without quotes).
    :param quoted: it was single- or double-quoted (always a string then).
    """
    if quoted:
        return text
    if text in _NULL:
        return None
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    match = _STRTOL.fullmatch(text)
    if match:
        digits = match[2]
        base = 16 if digits[:2] in ('0x', '0X') else 8 if len(digits) > 1 and digits[0] == '0' else 10
        value = int(digits[2:] if base == 16 else digits, base) * (-1 if match[1] == '-' else 1)
        if -(2**63) <= value < 2**63:
            return value  # out of range is ERANGE in strtol: rcl tries strtod next
    if text in _YAML_FLOATS:
        return _YAML_FLOATS[text]
    match = _STRTOD.fullmatch(text)
    if match is None:
        return text
    body = text.strip()
    value = float.fromhex(body) if match['hex'] is not None else float(body)
    mantissa = match['dec'] or match['hex']
    if math.isinf(value) and match['inf'] is None:
        return text  # overflow: strtod's ERANGE, a string to rcl
    if mantissa and abs(value) < sys.float_info.min and re.search('[1-9a-fA-F]', mantissa):
        return text  # underflow: ERANGE too
    return value


_STR_TAG = 'tag:yaml.org,2002:str'
_UNTAGGED = 'tag:vt_runtime,2026:untagged'


class _TagLoader(yaml.SafeLoader):
    """Composes without typing untagged scalars: rcl types them itself (:func:`rcl_scalar`), so the
    only tag left on a scalar is one the file wrote (``!!str``)."""

    yaml_implicit_resolvers: dict = {}  # PyYAML's class-level resolver table: none
    DEFAULT_SCALAR_TAG = _UNTAGGED


def _construct_scalar(node: yaml.ScalarNode) -> Any:
    # quoted, or an explicit ``!!str``: a string, as rcl keeps them
    return rcl_scalar(node.value, node.style in ("'", '"') or node.tag == _STR_TAG)


def _compose(text: str, source: str) -> yaml.Node | None:
    try:
        return yaml.compose(text, Loader=_TagLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'{source}:{mark.line + 1}' if mark is not None else source
        problem = getattr(exc, 'problem', None) or str(exc)
        column = f' (column {mark.column + 1})' if mark is not None else ''
        raise ConfigError(where, '', f'not valid YAML: {problem}{column}') from None


#: ``(node name pattern, {parameter: value}, {parameter: 'file:line'})``
LocatedEntry = tuple[str, dict[str, Any], dict[str, str]]


def read_params_file(path: str | Path) -> list[tuple[str, dict[str, Any]]]:
    """Every ``(node name pattern, {parameter: value})`` entry of a params file, in file order.

    :raises ConfigError: naming the file, line and key for unreadable YAML or a bad value.
    """
    return [(pattern, params) for pattern, params, _ in read_located_params_file(path)]


def read_located_params_file(path: str | Path) -> list[LocatedEntry]:
    """As :func:`read_params_file`, each entry also with ``{parameter: 'file:line'}``."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(str(path), '', f'cannot read parameters file: {exc.strerror or exc}') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), '', f'cannot read parameters file: not UTF-8 text ({exc})') from None
    return parse_located_params_text(text, str(path))


def parse_params_text(text: str, source: str) -> list[tuple[str, dict[str, Any]]]:
    """Parse the text of a params file (see :func:`read_params_file`); ``source`` names it in errors."""
    return [(pattern, params) for pattern, params, _ in parse_located_params_text(text, source)]


def parse_located_params_text(text: str, source: str) -> list[LocatedEntry]:
    """As :func:`parse_params_text`, each entry also with ``{parameter: 'source:line'}``."""
    root = _compose(text, source)
    if root is None:
        return []
    if not isinstance(root, yaml.MappingNode):
        raise ConfigError(source, '', 'a parameters file must be a mapping of node names')
    entries: list[LocatedEntry] = []
    _walk_nodes(root, [], source, entries)
    return entries


def _key_text(key: yaml.Node, source: str) -> str:
    if not isinstance(key, yaml.ScalarNode):
        raise ConfigError(_Loc(source, key).text, '', 'keys must be plain names')
    return str(key.value)


def _walk_nodes(node: yaml.MappingNode, path: list[str], source: str, entries: list[LocatedEntry]) -> None:
    for key_node, value_node in node.value:
        key = _key_text(key_node, source)
        where = _Loc(source, key_node).text
        if key == PARAMS_KEY:
            if not path:
                raise ConfigError(where, PARAMS_KEY, 'must sit under a node name (e.g. "overlay:" or "/**:")')
            node_name = '/'.join(part.strip('/') for part in path)
            node_name = '/' + node_name.lstrip('/')
            params: dict[str, Any] = {}
            origins: dict[str, str] = {}
            if not isinstance(value_node, yaml.MappingNode):
                if isinstance(value_node, yaml.ScalarNode) and value_node.value in ('', '~', 'null'):
                    entries.append((node_name, params, origins))
                    continue
                raise ConfigError(where, f'{node_name}.{PARAMS_KEY}', 'must be a mapping of parameters')
            _walk_params(value_node, '', source, node_name, params, origins)
            entries.append((node_name, params, origins))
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
                 params: dict[str, Any], origins: dict[str, str]) -> None:
    for key_node, value_node in node.value:
        key = _key_text(key_node, source)
        name = f'{prefix}.{key}' if prefix else key
        if isinstance(value_node, yaml.MappingNode):
            _walk_params(value_node, name, source, node_name, params, origins)
            continue
        params[name] = _param_value(value_node, source, f'{node_name}.{PARAMS_KEY}.{name}')
        origins[name] = _Loc(source, value_node).text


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


def params_for_node(entries: Iterable[tuple[str, dict[str, Any]] | LocatedEntry], node_fqn: str,
                    origins: dict[str, str] | None = None) -> dict[str, Any]:
    """Merge the entries that apply to ``node_fqn`` (``/ns/name``), later entries winning.

    :param origins: if given, updated with ``{parameter: 'file:line'}`` of the winning values
        (from located entries, see :func:`read_located_params_file`).
    """
    merged: dict[str, Any] = {}
    for pattern, params, *located in entries:
        if matches(pattern, node_fqn):
            merged.update(params)
            if origins is not None and located:
                origins.update(located[0])
    return merged


def load_params_file(path: str | Path, node_fqn: str, origins: dict[str, str] | None = None) -> dict[str, Any]:
    """``{parameter: value}`` that ``--params-file path`` gives the node ``node_fqn`` (``/ns/name``).

    :param origins: if given, updated with ``{parameter: 'file:line'}`` of each value returned.
    :raises ConfigError: naming the file, line and key.
    """
    return params_for_node(read_located_params_file(path), node_fqn, origins)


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
