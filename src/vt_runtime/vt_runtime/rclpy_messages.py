"""ROS interface types from strings, and typestore dataclasses converted to rclpy messages.

Kept apart from :mod:`vt_runtime.ros_adapter` because it needs only the generated interface
packages (``sensor_msgs.msg`` ...), not rclpy. Conversion follows what rosidl_generator_py's
message classes accept (``rosidl_generator_py/resource/_msg.py.em``): numeric sequences are
``array.array`` with rosidl's type code (built with one copy; ``Image.data`` is a memcpy), fixed
numeric arrays are ``numpy`` arrays of the field's dtype, ``byte`` is 1-byte ``bytes``, nested
messages recurse. A plan per rclpy class is built once from ``get_fields_and_field_types()``.
"""

from __future__ import annotations

import array
import importlib
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from vt_msgs_py.errors import ConfigError, ConversionError, VtError

#: rosidl_generator_py ``SPECIAL_NESTED_BASIC_TYPES``: sequences -> array.array(code), arrays -> numpy(dtype).
_SPECIAL = {
    'float': ('f', np.float32), 'double': ('d', np.float64), 'int8': ('b', np.int8), 'uint8': ('B', np.uint8),
    'int16': ('h', np.int16), 'uint16': ('H', np.uint16), 'int32': ('i', np.int32), 'uint32': ('I', np.uint32),
    'int64': ('q', np.int64), 'uint64': ('Q', np.uint64),
}
_INTS = {'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'char'}


def import_type(type_name: str) -> Any:
    """``'sensor_msgs/msg/Image'`` -> ``sensor_msgs.msg.Image`` (also ``pkg/srv/Name``, ``pkg/Name``).

    :raises ConfigError: if the interface package is not installed.
    """
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ConfigError(type_name, '', "expected an interface type like 'sensor_msgs/msg/Image'")
    package, kind, name = parts
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(type_name, '', f'cannot import {package}.{kind}.{name} ({exc}); is '
                          f'ros-jazzy-{package.replace("_", "-")} installed and sourced?') from None


def _split(type_str: str) -> tuple[str, str, int | None]:
    if type_str.startswith('sequence<'):
        return 'sequence', type_str[len('sequence<'):-1].split(',')[0].strip(), None
    if type_str.endswith(']') and '[' in type_str:
        base, size = type_str[:-1].split('[', 1)
        return 'array', base, int(size) if size else None
    return 'scalar', type_str, None


def _numeric_sequence(code: str, dtype: Any) -> Callable[[Any], array.array]:
    def convert(value: Any) -> array.array:
        if isinstance(value, array.array) and value.typecode == code:
            return value
        out = array.array(code)
        if isinstance(value, (bytes, bytearray, memoryview)) and code == 'B':
            out.frombytes(value)
        else:
            out.frombytes(memoryview(np.ascontiguousarray(value, dtype=dtype)).cast('B'))
        return out
    return convert


def _numeric_array(dtype: Any) -> Callable[[Any], np.ndarray]:
    return lambda value: np.array(value, dtype=dtype).reshape(-1)


def _octet(value: Any) -> bytes:
    return bytes([int(value)]) if not isinstance(value, (bytes, bytearray)) else bytes(value)


def _scalar(base: str) -> Callable[[Any], Any]:
    if base == 'boolean':
        return bool
    if base in ('float', 'double'):
        return float
    if base in _INTS:
        return int
    if base == 'octet':
        return _octet
    if base in ('string', 'wstring') or base.startswith(('string<', 'wstring<')):
        return str
    package, name = base.split('/')
    return _nested(f'{package}/msg/{name}')


def _nested(type_name: str) -> Callable[[Any], Any]:
    cls_holder: list[Any] = []

    def convert(value: Any) -> Any:
        if not cls_holder:
            cls_holder.append(import_type(type_name))
        return to_rclpy(value, cls_holder[0])
    return convert


def _field_converter(type_str: str) -> Callable[[Any], Any]:
    kind, base, _size = _split(type_str)
    if kind == 'sequence' and base in _SPECIAL:
        return _numeric_sequence(*_SPECIAL[base])
    if kind == 'array' and base in _SPECIAL:
        return _numeric_array(_SPECIAL[base][1])
    if kind == 'scalar':
        return _scalar(base)
    item = _scalar(base)
    return lambda value: [item(v) for v in value]


_PLANS: dict[type, list[tuple[str, Callable[[Any], Any]]]] = {}
_PLANS_LOCK = threading.Lock()


def _plan(cls: type) -> list[tuple[str, Callable[[Any], Any]]]:
    plan = _PLANS.get(cls)
    if plan is None:
        plan = [(name, _field_converter(type_str)) for name, type_str in cls.get_fields_and_field_types().items()]
        with _PLANS_LOCK:
            _PLANS[cls] = plan
    return plan


def to_rclpy(msg: Any, cls: type) -> Any:
    """Convert a typestore dataclass (or anything with the same attributes) to the rclpy class ``cls``.

    :raises ConversionError: naming the message type and the field that does not fit.
    """
    if isinstance(msg, cls):
        return msg
    out = cls()
    for name, convert in _plan(cls):
        try:
            setattr(out, name, convert(getattr(msg, name)))
        except VtError:
            raise
        except (AttributeError, AssertionError, TypeError, ValueError, OverflowError) as exc:
            raise ConversionError(f'{cls.__module__}.{cls.__name__}.{name}: cannot convert from '
                                  f'{type(msg).__name__}: {exc}') from exc
    return out
