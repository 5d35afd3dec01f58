"""A message read from a bag, and its decoding with the types the bag itself carries.

Every MCAP channel written by rosbag2 (or us) has a ``ros2msg`` schema holding the message
definition with all its dependencies. Decoding uses the shared typestore
(:func:`vt_msgs_py.typestore.typestore`: Jazzy + ``vt_msgs``); a type the typestore does not know
(a custom type in a foreign bag) is registered there from the schema text, once per schema. When
a bag defines a known type *differently* (another distro's version of it), its messages are
decoded with a private typestore built from that schema instead, so they decode as recorded and
the shared store stays Jazzy's.
"""

from __future__ import annotations

import functools
import re
from typing import Any, NamedTuple

from rosbags.interfaces import Nodetype
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError
from rosbags.typesys.store import Typestore

from vt_msgs_py.errors import BagError
from vt_msgs_py.typestore import typestore

_SEPARATOR = re.compile(r'^={80}\n', re.MULTILINE)
_SERVICE_EVENT = re.compile(r'^(?P<pkg>[^/]+)/srv/(?P<srv>[^/]+)_Event$')


class BagMessage(NamedTuple):
    """One message of a bag, still serialized.

    :ivar topic: topic name, e.g. ``'/vt/taxels'``.
    :ivar msgtype: ROS 2 type name, e.g. ``'vt_msgs/msg/TaxelArray'`` (the channel's schema name).
    :ivar log_time_ns: when the recorder received it, int nanoseconds (the bag's clock).
    :ivar publish_time_ns: when it was published, int nanoseconds (equal to log time when unknown).
    :ivar data: the CDR bytes exactly as stored (with the 4-byte encapsulation header).
    """

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes

    def decode(self) -> Any:
        """The message as a rosbags dataclass (see :func:`decode_message`)."""
        return decode_message(self)


class TypeSource(NamedTuple):
    """How the messages of one channel decode: with ``store`` (``None``: the shared typestore),
    or not at all, for the reason in ``problem``."""

    store: Typestore | None
    problem: str | None


SHARED_TYPES = TypeSource(None, None)


class ForeignBagMessage(BagMessage):
    """A :class:`BagMessage` whose channel does not decode with the shared typestore.

    Yielded only for channels whose schema conflicts with a Jazzy definition, has no usable
    definition, or is not CDR; it carries that channel's :class:`TypeSource`. Decode it in the
    process that read it (the attribute is not part of the tuple, so ``_replace`` drops it).
    """

    _types: TypeSource


def make_message(types: TypeSource, *fields: Any) -> BagMessage:
    """Build the tuple the reader yields for a channel resolved to ``types``."""
    if types is SHARED_TYPES:
        return BagMessage(*fields)
    msg = ForeignBagMessage(*fields)
    msg._types = types
    return msg


def decode_message(msg: BagMessage) -> Any:
    """Deserialize ``msg.data`` into the rosbags dataclass of ``msg.msgtype``.

    :raises BagError: the type has no definition (neither in the typestore nor in the bag), the
        channel is not CDR, or the bytes do not match the definition; the message names the topic,
        type and log time.
    """
    types = getattr(msg, '_types', SHARED_TYPES)
    where = f'{msg.topic} ({msg.msgtype}) at log time {msg.log_time_ns} ns'
    if types.problem:
        raise BagError(f'{where}: cannot decode: {types.problem}')
    store = types.store or typestore()
    if msg.msgtype not in store.fielddefs:
        raise BagError(f'{where}: cannot decode: the type is neither in the typestore nor in the bag')
    try:
        return store.deserialize_cdr(msg.data, msg.msgtype)
    except SerdeError as exc:
        raise BagError(f'{where}: malformed CDR: {exc}') from None


def resolve_schema(name: str, encoding: str, data: bytes, message_encoding: str) -> TypeSource:
    """Decide how a channel's messages decode, registering new types from its schema.

    Cached per distinct schema, so a bag with many channels of one type parses it once.

    :param name: the schema name (the ROS type, ``pkg/msg/Name``).
    :param encoding: schema encoding (``'ros2msg'``, ``'ros2idl'``, or ``''`` for none).
    :param data: schema text (UTF-8).
    :param message_encoding: the channel's message encoding; only ``'cdr'`` decodes.
    """
    if message_encoding != 'cdr':
        return TypeSource(None, f'message encoding {message_encoding!r} is not CDR')
    return _resolve(name, encoding, bytes(data))


@functools.lru_cache(maxsize=4096)
def _resolve(name: str, encoding: str, data: bytes) -> TypeSource:
    store = typestore()
    if encoding not in ('ros2msg', 'ros2idl'):
        if name in store.fielddefs:
            return SHARED_TYPES
        return TypeSource(None, f'no ros2msg/ros2idl schema (encoding {encoding!r}) and not a Jazzy type')
    try:
        types = _parse(name, encoding, data.decode('utf-8'))
    except (TypesysError, UnicodeDecodeError, ValueError) as exc:
        if name in store.fielddefs:
            return SHARED_TYPES
        return TypeSource(None, f'cannot parse its {encoding} schema: {exc}')
    try:
        store.register(types)
        return SHARED_TYPES
    except TypesysError:
        pass  # a known type defined differently: decode this channel with its own definitions
    own = get_typestore(Stores.EMPTY)
    base = {k: v for k, v in store.fielddefs.items() if k not in types}
    try:
        own.register({**base, **types})
    except TypesysError as exc:
        return TypeSource(None, f'its schema does not form a consistent set of types: {exc}')
    return TypeSource(own, None)


def _parse(name: str, encoding: str, text: str) -> dict[str, Any]:
    """Parse a schema into rosbags' type dictionary (``{type name: (constants, fields)}``)."""
    if encoding == 'ros2idl':
        sections = _SEPARATOR.split(text)
        types: dict[str, Any] = {}
        if text.startswith('=' * 80 + '\nIDL: '):
            for section in sections[1:]:
                types.update(get_types_from_idl(section.split('\n', 1)[1]))
        else:
            types.update(get_types_from_idl(text))
        return types
    match = _SERVICE_EVENT.match(name)
    sections = _SEPARATOR.split(text)
    if match and re.search(r'^---\s*$', sections[0], re.MULTILINE):
        return _service_event_types(match['pkg'], match['srv'], sections)
    return get_types_from_msg(text, name)


def _service_event_types(pkg: str, srv: str, sections: list[str]) -> dict[str, Any]:
    """Types of a service event topic whose schema is the ``.srv`` text.

    rosbag2 records ``/<service>/_service_event`` topics (type ``pkg/srv/X_Event``) with the
    service's ``.srv`` text as schema rather than the generated ``X_Event`` message; rosidl
    generates ``X_Event`` as ``service_msgs/ServiceEventInfo info``, ``X_Request[<=1] request``,
    ``X_Response[<=1] response``, which is what we build here.
    """
    request, response = re.split(r'^---\s*$\n?', sections[0], maxsplit=1, flags=re.MULTILINE)
    types: dict[str, Any] = {}
    for section in sections[1:]:
        header, _, body = section.partition('\n')
        dep = header.removeprefix('MSG: ').strip()
        if dep.count('/') == 1:
            dep = dep.replace('/', '/msg/')
        types.update(get_types_from_msg(body, dep))
    for suffix, body in (('_Request', request), ('_Response', response)):
        body = body if body.strip() else 'uint8 structure_needs_at_least_one_member\n'
        # Parsed as pkg/msg/X so that relative field types resolve to pkg/msg/..., then re-keyed.
        parsed = get_types_from_msg(body, f'{pkg}/msg/{srv}{suffix}')
        types[f'{pkg}/srv/{srv}{suffix}'] = parsed.pop(f'{pkg}/msg/{srv}{suffix}')
        types.update(parsed)
    types[f'{pkg}/srv/{srv}_Event'] = (
        [],
        [
            ('info', (Nodetype.NAME, 'service_msgs/msg/ServiceEventInfo')),
            ('request', (Nodetype.SEQUENCE, ((Nodetype.NAME, f'{pkg}/srv/{srv}_Request'), 1))),
            ('response', (Nodetype.SEQUENCE, ((Nodetype.NAME, f'{pkg}/srv/{srv}_Response'), 1))),
        ],
    )
    return types
