"""The ROS-free message types: Jazzy's standard messages plus ours, in one rosbags typestore.

Every package builds, serializes and decodes messages through :func:`typestore` so that a
message created in a test, a replay or a node is the same dataclass everywhere. The rclpy
adapter converts these dataclasses to rclpy classes at the ROS boundary (field names are
identical); converters read messages by attribute only, so rclpy objects work as input too.
"""

from __future__ import annotations

import functools
from importlib import resources
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError
from rosbags.typesys.store import Typestore

from vt_msgs_py.errors import ConversionError

TAXEL_ARRAY = 'vt_msgs/msg/TaxelArray'

# Service request/response pairs used by our nodes. rosbags' stores hold messages only; these
# are the exact Jazzy definitions (std_srvs), named the way rosidl names the halves.
_SERVICE_DEFINITIONS: dict[str, tuple[str, str]] = {
    'std_srvs/srv/Trigger': ('', 'bool success\nstring message\n'),
    'std_srvs/srv/SetBool': ('bool data\n', 'bool success\nstring message\n'),
    'std_srvs/srv/Empty': ('', ''),
}


def taxel_array_definition() -> str:
    """Return the text of ``TaxelArray.msg`` exactly as the interface package ships it."""
    return resources.files('vt_msgs_py').joinpath('msg/TaxelArray.msg').read_text()


def register_service(srvtype: str, request: str, response: str) -> None:
    """Add a service's ``_Request``/``_Response`` pair to the shared typestore.

    :param srvtype: e.g. ``'vt_msgs/srv/StartEpisode'``.
    :param request: ``.srv`` text above the ``---``.
    :param response: ``.srv`` text below the ``---``.
    :raises ConversionError: naming the service half whose text does not parse.
    """
    store = typestore()
    types = _service_types(srvtype, request, response)
    missing = {k: v for k, v in types.items() if k not in store.fielddefs}
    if missing:
        store.register(missing)


def _service_types(srvtype: str, request: str, response: str) -> dict[str, Any]:
    """Parse both halves of a service under the exact names rosidl gives them.

    rosbags files a parsed ``pkg/srv/X_Request`` under ``pkg/srv/msg/X_Request``; we re-key it,
    and give an empty half the placeholder member rosidl generates for empty structures.
    """
    types: dict[str, Any] = {}
    for suffix, text in (('_Request', request), ('_Response', response)):
        name = f'{srvtype}{suffix}'
        body = text if text.strip() else 'uint8 structure_needs_at_least_one_member\n'
        try:
            parsed = get_types_from_msg(body, name)
        except TypesysError as exc:
            raise ConversionError(f'{name}: the definition does not parse: {exc}') from None
        if len(parsed) != 1:
            raise ConversionError(f'{srvtype}{suffix}: a service half may not define nested types')
        types[name] = next(iter(parsed.values()))
    return types


@functools.cache
def typestore() -> Typestore:
    """Return the process-wide typestore (Jazzy + every ``vt_msgs`` message and service), built once."""
    store = get_typestore(Stores.ROS2_JAZZY)
    messages: dict[str, Any] = {}
    for msgtype, text in vt_message_definitions().items():
        messages.update(get_types_from_msg(text, msgtype))
    store.register(messages)
    for srvtype, (request, response) in _SERVICE_DEFINITIONS.items():
        store.register(_service_types(srvtype, request, response))
    for srvtype, (request, response) in vt_service_definitions().items():
        store.register(_service_types(srvtype, request, response))
    return store


def vt_message_definitions() -> dict[str, str]:
    """Our own messages (``vt_msgs/msg/*.msg``, shipped as package data): type name -> definition text.

    ``TaxelArray`` is the contract; the others (e.g. the policy bridge's status) are registered the
    same way, so every type the interface package generates is known without ROS.
    """
    folder = resources.files('vt_msgs_py').joinpath('msg')
    return {f'vt_msgs/msg/{entry.name[:-4]}': entry.read_text()
            for entry in sorted(folder.iterdir(), key=lambda e: e.name) if entry.name.endswith('.msg')}


def vt_service_definitions() -> dict[str, tuple[str, str]]:
    """Our own services (``vt_msgs/srv/*.srv``, shipped as package data), as (request, response) text."""
    definitions: dict[str, tuple[str, str]] = {}
    folder = resources.files('vt_msgs_py').joinpath('srv')
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if not entry.name.endswith('.srv'):
            continue
        request, _, response = entry.read_text().partition('\n---\n')
        definitions[f'vt_msgs/srv/{entry.name[:-4]}'] = (request, response)
    return definitions


def msg_class(msgtype: str) -> type:
    """Return the dataclass for ``msgtype`` (``'sensor_msgs/msg/Image'``), failing clearly."""
    store = typestore()
    try:
        return store.types[msgtype]
    except KeyError:
        raise ConversionError(f'unknown message type {msgtype!r}: not a Jazzy or vt_msgs type') from None


def serialize(msg: Any, msgtype: str | None = None) -> bytes:
    """CDR bytes of ``msg`` (a typestore dataclass), as rosbag2 stores them."""
    store = typestore()
    return bytes(store.serialize_cdr(msg, msgtype or msg.__msgtype__))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Decode CDR bytes into a typestore dataclass."""
    return typestore().deserialize_cdr(data, msgtype)


_NUMPY_DTYPES = {
    'bool': 'bool', 'byte': 'uint8', 'char': 'uint8', 'int8': 'int8', 'uint8': 'uint8',
    'int16': 'int16', 'uint16': 'uint16', 'int32': 'int32', 'uint32': 'uint32',
    'int64': 'int64', 'uint64': 'uint64', 'float32': 'float32', 'float64': 'float64',
}


def _default_value(node: Any) -> Any:
    import numpy as np

    kind, args = node
    kind = int(kind)
    if kind == 1:  # BASE
        name = args[0]
        if name == 'string':
            return ''
        if name == 'bool':
            return False
        return 0.0 if name.startswith('float') else 0
    if kind == 2:  # NAME: a nested message
        return new_message(args)
    subtype, length = args
    if int(subtype[0]) == 1 and subtype[1][0] != 'string':
        return np.zeros(length if kind == 3 else 0, dtype=_NUMPY_DTYPES[subtype[1][0]])
    return [_default_value(subtype) for _ in range(length)] if kind == 3 else []


def new_message(msgtype: str, **fields: Any) -> Any:
    """A message of ``msgtype`` with ROS defaults (zeros, empty strings and sequences) and ``fields`` set.

    rosbags' dataclasses take every field as a required argument; services and nodes need
    default-constructed messages the way rclpy gives them (``Trigger.Response()``).
    """
    cls = msg_class(msgtype)
    _, fielddefs = typestore().fielddefs[msgtype]
    values = {name: fields.pop(name) if name in fields else _default_value(node) for name, node in fielddefs}
    if fields:
        raise ConversionError(f'{msgtype} has no field(s) {", ".join(sorted(fields))}')
    return cls(**values)
