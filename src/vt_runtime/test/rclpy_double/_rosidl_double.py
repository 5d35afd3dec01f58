"""Message classes that behave like rosidl_generator_py's, for the rclpy test double.

The adapter converts our typestore dataclasses into rclpy message objects, so the double's
messages must refuse what the generated ones refuse. Behaviour mirrors
``ros2/rosidl_python`` ``rosidl_generator_py/resource/_msg.py.em`` (read at commit
000cf6b5, the ``__init__`` and property setter sections):

* ``_fields_and_field_types`` / ``get_fields_and_field_types()`` with rosidl's type strings
  (``'uint32'``, ``'string'``, ``'octet'``, ``'sequence<uint8>'``, ``'double[9]'``,
  ``'std_msgs/Header'``, ``'sequence<diagnostic_msgs/KeyValue>'``);
* sequences of the SPECIAL_NESTED_BASIC_TYPES (``generate_py_impl.py``: float, double, int8..
  uint64) are stored as ``array.array`` with the matching type code, and an ``array.array``
  of the right code is taken as is (the fast path); fixed-size arrays of those are
  ``numpy.ndarray`` with the matching dtype and size;
* ``octet`` is ``bytes`` of length 1; integers are range-checked; floats must be ``float``;
  nested messages must be instances of their class; other sequences must be sequences
  (not strings) whose items have the Python type.
"""

from __future__ import annotations

import array
import importlib
from collections.abc import Sequence, Set
from typing import Any

import numpy

SPECIAL = {
    'float': ('f', numpy.float32), 'double': ('d', numpy.float64), 'int8': ('b', numpy.int8),
    'uint8': ('B', numpy.uint8), 'int16': ('h', numpy.int16), 'uint16': ('H', numpy.uint16),
    'int32': ('i', numpy.int32), 'uint32': ('I', numpy.uint32), 'int64': ('q', numpy.int64),
    'uint64': ('Q', numpy.uint64),
}
_PY_TYPES = {'boolean': bool, 'string': str, 'octet': bytes, 'float': float, 'double': float}


def _split(type_str: str) -> tuple[str, str, int | None]:
    """('scalar'|'sequence'|'array', base type, size)."""
    if type_str.startswith('sequence<'):
        return 'sequence', type_str[len('sequence<'):-1].split(',')[0].strip(), None
    if type_str.endswith(']'):
        base, size = type_str[:-1].split('[')
        return 'array', base, int(size)
    return 'scalar', type_str, None


def _msg_class(base: str) -> type:
    package, name = base.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _py_type(base: str) -> type:
    if base in _PY_TYPES:
        return _PY_TYPES[base]
    if base.startswith(('int', 'uint')):
        return int
    return _msg_class(base)


def _check_scalar(name: str, base: str, value: Any) -> None:
    if base == 'octet':
        assert isinstance(value, bytes) and len(value) == 1, \
            f"The '{name}' field must be of type 'bytes' or 'ByteString' with length 1"
        return
    if '/' in base:
        cls = _msg_class(base)
        assert isinstance(value, cls), f"The '{name}' field must be a sub message of type '{cls.__name__}'"
        return
    expected = _py_type(base)
    assert isinstance(value, expected), f"The '{name}' field must be of type '{expected.__name__}'"
    if base.startswith('uint'):
        bound = 2 ** int(base[4:])
        assert 0 <= value < bound, f"The '{name}' field must be an unsigned integer in [0, {bound - 1}]"
    elif base.startswith('int'):
        bound = 2 ** (int(base[3:]) - 1)
        assert -bound <= value < bound, f"The '{name}' field must be an integer in [{-bound}, {bound - 1}]"


def _default(kind: str, base: str, size: int | None) -> Any:
    if kind == 'sequence':
        return array.array(SPECIAL[base][0]) if base in SPECIAL else []
    if kind == 'array':
        if base in SPECIAL:
            return numpy.zeros(size, dtype=SPECIAL[base][1])
        return [_default('scalar', base, None) for _ in range(size)]
    if base == 'octet':
        return bytes([0])
    if '/' in base:
        return _msg_class(base)()
    return _py_type(base)()


def _setter(name: str, type_str: str):
    kind, base, size = _split(type_str)

    def fset(self: Any, value: Any) -> None:
        if kind == 'array' and base in SPECIAL and isinstance(value, numpy.ndarray):
            assert value.dtype == SPECIAL[base][1], \
                f"The '{name}' numpy.ndarray() must have the dtype of '{SPECIAL[base][1].__name__}'"
            assert value.size == size, f"The '{name}' numpy.ndarray() must have a size of {size}"
            setattr(self, '_' + name, value)
            return
        if kind == 'sequence' and base in SPECIAL and isinstance(value, array.array):
            assert value.typecode == SPECIAL[base][0], \
                f"The '{name}' array.array() must have the type code of '{SPECIAL[base][0]}'"
            setattr(self, '_' + name, value)
            return
        if kind == 'scalar':
            _check_scalar(name, base, value)
            setattr(self, '_' + name, value)
            return
        assert (isinstance(value, (Sequence, Set)) and not isinstance(value, str)), \
            f"The '{name}' field must be a set or sequence"
        if kind == 'array':
            assert len(value) == size, f"The '{name}' field must be a set or sequence with length {size}"
        for item in value:
            _check_scalar(name, base, item)
        if base in SPECIAL:
            stored = numpy.array(value, dtype=SPECIAL[base][1]) if kind == 'array' else \
                array.array(SPECIAL[base][0], value)
            setattr(self, '_' + name, stored)
        else:
            setattr(self, '_' + name, value)

    return fset


def message(module: str, name: str, fields: dict[str, str], constants: dict[str, Any] | None = None) -> type:
    """Build a message class named ``name`` for module ``module`` (e.g. ``'sensor_msgs.msg'``)."""

    def __init__(self: Any, **kwargs: Any) -> None:  # noqa: N807 - the generated signature
        assert all('_' + key in self.__slots__ for key in kwargs), \
            'Invalid arguments passed to constructor: ' + ', '.join(
                sorted(k for k in kwargs if '_' + k not in self.__slots__))
        for field, type_str in fields.items():
            kind, base, size = _split(type_str)
            setattr(self, field, kwargs[field] if field in kwargs else _default(kind, base, size))

    def __eq__(self: Any, other: Any) -> bool:  # noqa: N807
        if not isinstance(other, self.__class__):
            return False
        for field in fields:
            mine, theirs = getattr(self, field), getattr(other, field)
            if isinstance(mine, numpy.ndarray):
                if not numpy.array_equal(mine, theirs):
                    return False
            elif mine != theirs:
                return False
        return True

    def __repr__(self: Any) -> str:  # noqa: N807
        args = ', '.join(f'{f}={getattr(self, f)!r}' for f in fields)
        return f"{module.rsplit('.', 1)[0]}.{name}({args})"

    namespace: dict[str, Any] = {
        '__slots__': ['_' + f for f in fields],
        '__module__': module,
        '_fields_and_field_types': dict(fields),
        'get_fields_and_field_types': classmethod(lambda cls: dict(cls._fields_and_field_types)),
        '__init__': __init__,
        '__eq__': __eq__,
        '__repr__': __repr__,
        '__hash__': None,
    }
    for field, type_str in fields.items():
        namespace[field] = property(lambda self, f=field: getattr(self, '_' + f), _setter(field, type_str))
    namespace.update(constants or {})
    return type(name, (), namespace)


def service(module: str, name: str, request: dict[str, str], response: dict[str, str]) -> type:
    """A service class with nested ``Request``/``Response`` (rosidl's ``_srv.py.em`` shape)."""
    req = message(module, f'{name}_Request', request)
    res = message(module, f'{name}_Response', response)
    return type(name, (), {'__module__': module, 'Request': req, 'Response': res})
