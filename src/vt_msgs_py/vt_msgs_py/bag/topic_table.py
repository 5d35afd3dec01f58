"""A bag's topics: one MCAP channel each, one schema record per distinct definition.

What :class:`~vt_msgs_py.bag.writer.BagWriter` knows of every declared topic (its channel, type,
offered QoS, type hash and message count: what ``metadata.yaml`` says about it), and whether the
typestore may serialize messages for it: a topic declared with a source bag's definition of
another layout (a Humble ``sensor_msgs/Range``) takes only raw copies of that bag's bytes.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos
from rosbags.serde import SerdeError
from rosbags.typesys.base import TypesysError

from vt_msgs_py.bag.mcap_writer import McapWriter
from vt_msgs_py.bag.metadata import BagMetadata, FileInformation, TopicMetadata
from vt_msgs_py.bag.qos import default_qos, qos_to_yaml
from vt_msgs_py.bag.schema import TopicSchema, is_generated, is_jazzy, jazzy_schema
from vt_msgs_py.errors import BagError
from vt_msgs_py.typestore import typestore


class Topic:
    """A declared topic: its channel and what metadata.yaml will say about it."""

    def __init__(self, channel_id: int, msgtype: str, qos: tuple[Qos, ...], type_hash: str, jazzy: bool) -> None:
        self.channel_id = channel_id
        self.msgtype = msgtype
        self.qos = qos
        self.type_hash = type_hash
        self.jazzy = jazzy  # the schema is the typestore's layout: serialized messages fit it
        self.count = 0


class TopicTable:
    """The declared topics of one bag file.

    :param path: the bag's file, named in the errors.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        #: topic name -> its entry (the writer's hot path reads this dict directly)
        self.topics: dict[str, Topic] = {}
        self._schemas: dict[TopicSchema, int] = {}  # one schema record per distinct definition

    def schema_for(self, topic: str, msgtype: str, schema: TopicSchema | None) -> tuple[TopicSchema, bool]:
        """The schema to record for a new topic, and whether it is the typestore's layout.

        :raises BagError: the type is unknown (and no schema given), or ``schema`` is of another type.
        """
        if schema is None:
            return jazzy_schema(f'{self.path}: ', topic, msgtype), True
        if schema.name != msgtype:
            raise BagError(f'{self.path}: topic {topic!r} is {msgtype}, its schema is of {schema.name!r}')
        schema = TopicSchema(schema.name, schema.encoding, bytes(schema.data), schema.type_hash)
        jazzy = is_jazzy(schema)
        if not schema.type_hash and is_generated(schema):  # our own text without its hash: as if by type
            schema = jazzy_schema('', topic, msgtype)
        return schema, jazzy

    def register(self, mcap: McapWriter, topic: str, msgtype: str, qos: Qos | Iterable[Qos] | None,
                 schema: TopicSchema, jazzy: bool) -> Topic:
        """Write the topic's schema (once per definition) and channel records into the open chunk."""
        if qos is None:
            profiles: tuple[Qos, ...] = (default_qos(),)
        elif isinstance(qos, Qos):
            profiles = (qos,)
        else:
            profiles = tuple(qos)
        key = schema._replace(type_hash='')
        schema_id = self._schemas.get(key)
        if schema_id is None:
            schema_id = self._schemas[key] = mcap.register_schema(schema.name, schema.encoding, schema.data)
        metadata = {'offered_qos_profiles': qos_to_yaml(profiles), 'topic_type_hash': schema.type_hash}
        channel_id = mcap.register_channel(topic, 'cdr', schema_id, metadata)
        entry = self.topics[topic] = Topic(channel_id, msgtype, profiles, schema.type_hash, jazzy)
        return entry

    def serialize(self, topic: str, msg: Any, msgtype: str | None = None) -> tuple[str, bytes]:
        """``(msgtype, CDR bytes)`` of a typestore dataclass for ``topic``.

        :raises BagError: naming the bag and topic, when ``msg`` does not serialize as ``msgtype``,
            or the topic was declared with a source bag's schema that is not the typestore's layout.
        """
        msgtype = msgtype or getattr(msg, '__msgtype__', None)
        if not msgtype:
            raise ValueError(f'{topic}: cannot tell the type of {type(msg).__name__}; pass msgtype')
        declared = self.topics.get(topic)
        if declared is not None and not declared.jazzy:
            raise BagError(f"{self.path}: {topic}: declared with its source bag's definition of {msgtype}, "
                           'which is not the typestore\'s: only raw copies (write_raw) can be written to it')
        try:
            data = typestore().serialize_cdr(msg, msgtype)
        except (SerdeError, TypesysError, KeyError, AttributeError, TypeError, ValueError, struct.error) as exc:
            raise BagError(f'{self.path}: {topic}: cannot serialize as {msgtype}: {exc!r}') from None
        return msgtype, data

    def metadata(self, first_ns: int | None, last_ns: int, custom_data: dict[str, str]) -> BagMetadata:
        """metadata.yaml for the messages counted so far (log times ``first_ns``..``last_ns``; None: none)."""
        first = first_ns if first_ns is not None else 0
        duration = last_ns - first if first_ns is not None else 0
        count = sum(t.count for t in self.topics.values())
        return BagMetadata(
            starting_time_ns=first,
            duration_ns=duration,
            message_count=count,
            topics=tuple(TopicMetadata(name, t.msgtype, 'cdr', t.qos, t.type_hash, t.count)
                         for name, t in self.topics.items()),
            relative_file_paths=(self.path.name,),
            files=(FileInformation(self.path.name, first, duration, count),),
            custom_data=custom_data,
        )
