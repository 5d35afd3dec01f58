"""Node parameters declared from one table: a frozen dataclass whose fields carry descriptors.

Each node module defines ``Params`` with :func:`param` fields. :func:`declare_params` declares
every field with its :class:`~vt_runtime.context.ParameterDescriptor` (before any publisher or
subscription exists, as image_pipeline does) and returns the values in force; the same table
renders the README's parameter section (:func:`parameter_table`), and a test compares the two,
so descriptor text cannot drift from the documentation.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, TypeVar

from vt_msgs_py.errors import ConfigError
from vt_runtime.context import NodeContext, ParameterDescriptor

T = TypeVar('T')

_DESCRIPTOR_KEY = 'vt_descriptor'


def param(
    default: Any,
    description: str,
    *,
    read_only: bool = False,
    range: tuple[float, float] | None = None,  # noqa: A002 - mirrors ROS' FloatingPointRange
    step: float = 0,
    choices: tuple[str, ...] | None = None,
    name: str | None = None,
) -> Any:
    """A dataclass field that is also a ROS parameter.

    :param default: the default value; its type (with the annotation) fixes the parameter type.
    :param description: the one-line text shown by ``ros2 param describe`` and the README.
    :param read_only: refuse changes after start (hardware ports, layouts).
    :param range: inclusive ``(low, high)``; an int field gets an ``IntegerRange``.
    :param step: the range's step (0: any value in range).
    :param choices: allowed values of a string parameter.
    :param name: the ROS parameter's name when it cannot be the field's: ``lambda`` is a Python
        keyword, so the field ``lambda_`` declares the parameter ``lambda`` (as the paper and the
        rig file call it).
    """
    descriptor = {
        'name': name,
        'description': description,
        'read_only': read_only,
        'range': range,
        'step': step,
        'choices': choices,
    }
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata={_DESCRIPTOR_KEY: descriptor})
    return dataclasses.field(default=default, metadata={_DESCRIPTOR_KEY: descriptor})


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_int(annotation: Any) -> bool:
    return annotation is int


def parameter_name(field: dataclasses.Field) -> str:
    """The ROS name of a ``Params`` field (its own name unless :func:`param` was given ``name``)."""
    meta = field.metadata.get(_DESCRIPTOR_KEY) or {}
    return meta.get('name') or field.name


def field_names(cls: type) -> dict[str, str]:
    """ROS parameter name -> ``Params`` field name, for on-set callbacks that update the dataclass."""
    return {parameter_name(f): f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]


def descriptor_for(cls: type, field: dataclasses.Field) -> ParameterDescriptor:
    """The :class:`ParameterDescriptor` of one ``Params`` field."""
    meta = field.metadata.get(_DESCRIPTOR_KEY)
    if meta is None:
        raise TypeError(f'{cls.__name__}.{field.name} is not declared with vt_runtime.params.param()')
    annotation = _field_types(cls)[field.name]
    integer_range = floating_point_range = None
    if meta['range'] is not None:
        low, high = meta['range']
        if _is_int(annotation):
            integer_range = (int(low), int(high), int(meta['step']))
        else:
            floating_point_range = (float(low), float(high), float(meta['step']))
    choices = meta['choices']
    return ParameterDescriptor(
        description=meta['description'],
        read_only=meta['read_only'],
        integer_range=integer_range,
        floating_point_range=floating_point_range,
        additional_constraints=f"one of: {', '.join(choices)}" if choices else '',
        choices=tuple(choices) if choices else None,
    )


def check_value(name: str, value: Any, descriptor: ParameterDescriptor, expected: Any = None) -> str | None:
    """Why ``value`` violates ``descriptor`` (or the expected Python type), or ``None`` if it fits."""
    if expected is not None:
        reason = _check_type(name, value, expected)
        if reason:
            return reason
    if descriptor.integer_range is not None:
        low, high, step = descriptor.integer_range
        if not low <= value <= high or (step and (value - low) % step):
            return f'{name}: {value!r} is outside the range [{low}, {high}]' + (f' step {step}' if step else '')
    if descriptor.floating_point_range is not None:
        low, high, _ = descriptor.floating_point_range
        if not (math.isfinite(value) and low <= value <= high):
            return f'{name}: {value!r} is outside the range [{low}, {high}]'
    if descriptor.choices is not None and value not in descriptor.choices:
        return f"{name}: {value!r} is not one of {', '.join(descriptor.choices)}"
    return None


def _check_type(name: str, value: Any, expected: Any) -> str | None:
    origin = typing.get_origin(expected)
    if origin is list:
        (item,) = typing.get_args(expected) or (Any,)
        if not isinstance(value, (list, tuple)):
            return f'{name}: expected a list, got {type(value).__name__} {value!r}'
        for index, element in enumerate(value):
            reason = _check_type(f'{name}[{index}]', element, item)
            if reason:
                return reason
        return None
    if expected is Any:
        return None
    if expected is float and isinstance(value, int) and not isinstance(value, bool):
        return f'{name}: expected float, got int {value!r} (rclpy refuses integers for doubles: write {float(value)!r})'
    if expected is bool and not isinstance(value, bool):
        return f'{name}: expected bool, got {type(value).__name__} {value!r}'
    if expected in (int, float, str) and (not isinstance(value, expected) or isinstance(value, bool)):
        return f'{name}: expected {expected.__name__}, got {type(value).__name__} {value!r}'
    return None


def declare_params(ctx: NodeContext, cls: type[T]) -> T:
    """Declare every field of ``cls`` on ``ctx`` and return the values in force.

    :raises ConfigError: naming the parameter, when an override has the wrong type or range.
    """
    hints = _field_types(cls)
    values: dict[str, Any] = {}
    for field in dataclasses.fields(cls):  # type: ignore[arg-type]
        descriptor = descriptor_for(cls, field)
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()  # type: ignore[misc]
        name = parameter_name(field)
        value = ctx.declare_parameter(name, default, descriptor)
        reason = check_value(name, value, descriptor, hints[field.name])
        if reason:
            # the in-process context knows which file and line the value came from (rclpy does not)
            source = getattr(ctx, 'parameter_source', None)
            where = source(name) if callable(source) else f'node {ctx.name!r} parameters'
            raise ConfigError(where, name, reason.split(': ', 1)[1])
        values[field.name] = list(value) if isinstance(value, tuple) else value
    return cls(**values)


def parameter_table(cls: type) -> str:
    """Markdown rows ``| name | type | default | range | description |`` for the README."""
    hints = _field_types(cls)
    rows = ['| parameter | type | default | range / values | description |', '|---|---|---|---|---|']
    for field in dataclasses.fields(cls):  # type: ignore[arg-type]
        descriptor = descriptor_for(cls, field)
        default = field.default if field.default is not dataclasses.MISSING else field.default_factory()  # type: ignore[misc]
        annotation = hints[field.name]
        type_name = getattr(annotation, '__name__', str(annotation)) if typing.get_origin(annotation) is None else str(annotation)
        if descriptor.integer_range:
            constraint = f'[{descriptor.integer_range[0]}, {descriptor.integer_range[1]}]'
        elif descriptor.floating_point_range:
            constraint = f'[{descriptor.floating_point_range[0]:g}, {descriptor.floating_point_range[1]:g}]'
        elif descriptor.choices:
            constraint = ', '.join(f'`{c}`' for c in descriptor.choices)
        else:
            constraint = ''
        if descriptor.read_only:
            constraint = (constraint + ' (read-only)').strip()
        rows.append(f'| `{parameter_name(field)}` | {type_name} | `{default!r}` | {constraint} | {descriptor.description} |')
    return '\n'.join(rows) + '\n'
