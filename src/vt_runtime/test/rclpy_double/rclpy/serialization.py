"""rclpy/rclpy/serialization.py: ``serialize_message(message) -> bytes``.

Double-only implementation: the CDR a middleware would carry, made by rosbags from the double's
message object (converted field by field to the typestore dataclass of the same type), so a
``raw=True`` subscription gets the bytes a real one would: little-endian CDR with its 4-byte
encapsulation header.
"""

from __future__ import annotations

import array
from typing import Any

import numpy

from vt_msgs_py.typestore import msg_class, serialize

_NUMPY = {'f': numpy.float32, 'd': numpy.float64, 'b': numpy.int8, 'B': numpy.uint8, 'h': numpy.int16,
          'H': numpy.uint16, 'i': numpy.int32, 'I': numpy.uint32, 'q': numpy.int64, 'Q': numpy.uint64}


def type_name(cls: type) -> str:
    """``'sensor_msgs/msg/Image'`` for the double's ``sensor_msgs.msg.Image``."""
    package, kind = cls.__module__.split('.')[:2]
    return f'{package}/{kind}/{cls.__name__}'


def _plain(value: Any) -> Any:
    if hasattr(type(value), '_fields_and_field_types'):
        return to_dataclass(value)
    if isinstance(value, array.array):
        return numpy.frombuffer(value.tobytes(), dtype=_NUMPY[value.typecode]).copy()
    if isinstance(value, list):
        return [_plain(item) for item in value]
    return value


def to_dataclass(message: Any) -> Any:
    """The typestore dataclass holding the same values as a double message object."""
    cls = msg_class(type_name(type(message)))
    return cls(**{name: _plain(getattr(message, name)) for name in type(message)._fields_and_field_types})


def serialize_message(message: Any) -> bytes:
    return serialize(to_dataclass(message), type_name(type(message)))
