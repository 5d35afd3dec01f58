"""The schema a bag records for a topic: Jazzy's definition, or the one a source bag carried.

A recording made by copying another recording's CDR bytes (replay with ``--record``, overlay
replay) must describe those bytes with the *source's* definition: a Humble ``sensor_msgs/Range``
has no ``variance`` field, so its bytes under Jazzy's definition decode to garbage (or not at
all) in every reader. :class:`TopicSchema` carries a channel's schema record as read
(:attr:`vt_msgs_py.bag.TopicInfo.schema`) to :meth:`vt_msgs_py.bag.BagWriter.add_topic`.
"""

from __future__ import annotations

import numbers
from typing import Any, NamedTuple

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError

from vt_msgs_py.errors import BagError
from vt_msgs_py.typestore import typestore

_UINT64 = 2**64
_JAZZY: dict[str, TopicSchema] = {}  # generated schemas, per type
_LAYOUTS: dict[tuple[str, bytes], bool] = {}  # (type, definition text) -> same layout as the typestore's


class TopicSchema(NamedTuple):
    """A topic's MCAP schema and type hash, as a bag records them.

    :ivar name: the schema name: the ROS type, e.g. ``'sensor_msgs/msg/Range'``.
    :ivar encoding: ``'ros2msg'`` or ``'ros2idl'`` (what rosbag2 writes), or another MCAP schema encoding.
    :ivar data: the definition text with its dependencies, bytes as stored.
    :ivar type_hash: RIHS01 hash the source recorded (channel ``topic_type_hash`` or metadata.yaml
        ``type_description_hash``); ``''`` when it recorded none (Humble and older).
    """

    name: str
    encoding: str
    data: bytes
    type_hash: str = ''


def jazzy_schema(where: str, topic: str, msgtype: str) -> TopicSchema:
    """The schema of ``msgtype`` from the process typestore (Jazzy + vt_msgs), with its RIHS01 hash.

    :param where: prefix of the error message (the bag's path and ``': '``, or ``''``).
    :raises BagError: naming the topic, when the typestore cannot describe the type (unknown, or
        one rosbags cannot generate: it raises ``AssertionError`` for some service event types).
    """
    return _jazzy(msgtype) or _refuse(where, topic, msgtype)


def is_generated(schema: TopicSchema) -> bool:
    """Whether ``schema`` is, byte for byte, what the typestore generates (one of our own bags)."""
    own = _jazzy(schema.name)
    return own is not None and schema.encoding == own.encoding and bytes(schema.data) == own.data


def is_jazzy(schema: TopicSchema) -> bool:
    """Whether ``schema`` describes the same layout as the typestore's definition of its type (bytes
    the typestore serializes fit it).

    Compared by layout, not text: rosbag2 stores definitions with their comments, so a real bag's
    text never equals the generated one. The recorded RIHS01 hash decides when there is one (Jazzy
    bags); otherwise (Humble) the definition is parsed and hashed (cached per distinct text).
    """
    own = _jazzy(schema.name)
    if own is None:
        return False
    if schema.type_hash:
        return schema.type_hash == own.type_hash
    if schema.encoding != own.encoding:
        return False
    key = (schema.name, bytes(schema.data))
    found = _LAYOUTS.get(key)
    if found is None:
        try:
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(key[1].decode(), schema.name))
            found = _LAYOUTS[key] = store.hash_rihs01(schema.name) == own.type_hash
        except (TypesysError, KeyError, AssertionError, ValueError, TypeError, UnicodeDecodeError):
            found = _LAYOUTS[key] = False  # not parseable here: treat as foreign (raw copies only)
    return found


def _jazzy(msgtype: str) -> TopicSchema | None:
    """Generated once per type; a failure is not remembered (the type may be registered later,
    from a played bag's own schema)."""
    known = _JAZZY.get(msgtype)
    if known is None:
        store = typestore()
        try:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            known = _JAZZY[msgtype] = TopicSchema(msgtype, 'ros2msg', msgdef.encode(), store.hash_rihs01(msgtype))
        except (TypesysError, KeyError, AssertionError, ValueError, TypeError):
            return None
    return known


def _refuse(where: str, topic: str, msgtype: str) -> TopicSchema:
    store = typestore()
    try:
        store.generate_msgdef(msgtype, ros_version=2)
        store.hash_rihs01(msgtype)
        problem = 'unknown'  # not reached: _jazzy failed on the same calls
    except (TypesysError, KeyError, AssertionError, ValueError, TypeError) as exc:
        problem = f'{type(exc).__name__}: {exc}'
    raise BagError(
        f'{where}topic {topic!r}: type {msgtype!r} is not in the typestore, or rosbags '
        f'cannot describe it ({problem}); a copy from another bag can pass that bag\'s schema'
    )


def checked_stamp(field: str, value: Any) -> int:
    """An MCAP timestamp: an integer number of nanoseconds in [0, 2**64)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= int(value) < _UINT64:
        raise ValueError(f'{field} must be an int of nanoseconds in [0, 2**64), got {value!r}')
    return int(value)
