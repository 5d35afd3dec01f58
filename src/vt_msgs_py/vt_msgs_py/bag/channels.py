"""Schemas and channels of one MCAP file, and merging its chunks into log-time order.

Chunks are visited by start time (from the summary's chunk indexes, or in file order when there
is none) and a message is released once no unread chunk can start before it, so only the chunks
overlapping in time are held in memory at once.
"""

from __future__ import annotations

import heapq
import warnings
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

from mcap.records import Channel, Message, Schema

from vt_msgs_py.bag.message import BagMessage, TypeSource, make_message, resolve_schema
from vt_msgs_py.bag.records import BagWarning
from vt_msgs_py.errors import BagError


class ChannelInfo(NamedTuple):
    """A channel as the file declares it."""

    topic: str
    msgtype: str
    message_encoding: str
    metadata: dict[str, str]
    #: its schema record (``None`` for a channel without one)
    schema: Schema | None = None


# A block is a chunk (or a top-level message): its first log time, its file offset, and a loader
# returning its (index, message) pairs. Loading is deferred so indexed files read chunks lazily.
Block = tuple[int, int, Callable[[], list[tuple[int, Message]]]]


class Definitions:
    """Schemas and channels seen so far, and how each channel's messages become BagMessages."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self._types: dict[int, TypeSource] = {}
        self._channel_cache: dict[int, tuple[str, str, str]] = {}

    def add(self, record: Schema | Channel) -> None:
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        else:
            self.channels[record.id] = record

    def info(self, channel_id: int, offset: int) -> ChannelInfo:
        channel = self.channels.get(channel_id)
        if channel is None:
            raise BagError(
                f'{self.name}: byte {offset}: a message on channel {channel_id}, which no record defines'
            )
        schema = self.schemas.get(channel.schema_id)
        if channel.schema_id and schema is None:
            raise BagError(
                f'{self.name}: channel {channel.topic!r} refers to schema {channel.schema_id}, '
                'which no record defines'
            )
        msgtype = schema.name if schema else ''
        return ChannelInfo(channel.topic, msgtype, channel.message_encoding, dict(channel.metadata), schema)

    def convert(self, record: Message, offset: int, topics: frozenset[str] | None) -> BagMessage | None:
        """The BagMessage for ``record``, or ``None`` when its topic is not wanted."""
        known = self._channel_cache.get(record.channel_id)
        if known is None:
            info = self.info(record.channel_id, offset)
            known = (info.topic, info.msgtype, info.message_encoding)
            self._channel_cache[record.channel_id] = known
        topic, msgtype, encoding = known
        if topics is not None and topic not in topics:
            return None
        types = self._types.get(record.channel_id)
        if types is None:
            schema = self.schemas.get(self.channels[record.channel_id].schema_id)
            if schema is None:
                types = TypeSource(None, 'its channel has no schema')
            else:
                types = resolve_schema(schema.name, schema.encoding, schema.data, encoding)
            self._types[record.channel_id] = types
        data = record.data if isinstance(record.data, bytes) else bytes(record.data)
        return make_message(types, topic, msgtype, record.log_time, record.publish_time, data)


def ordered(
    blocks: Iterator[Block], defs: Definitions, topics: frozenset[str] | None, name: str
) -> Iterator[BagMessage]:
    """Merge blocks into log-time order, holding only blocks that overlap in time.

    Blocks arrive by start time; a buffered message is final once it is earlier than the next
    block's start. A block starting before something already yielded (overlapping chunks in a
    file without index) is merged as well as it still can be, with one warning. When a block
    turns out corrupt, the messages read intact before it are yielded before the error is raised.
    """
    heap: list[tuple[int, int, int, Any]] = []
    last = -1
    warned = False
    failure: BagError | None = None
    while failure is None:
        try:
            start, offset, load = next(blocks)
        except StopIteration:
            break
        except BagError as err:
            failure = err
            break
        while heap and heap[0][0] < start:
            last, _, _, msg = heapq.heappop(heap)
            yield msg
        try:
            converted = [
                (idx, record.log_time, defs.convert(record, offset, topics)) for idx, record in load()
            ]
        except BagError as err:
            failure = err
            break
        for idx, log_time, msg in converted:
            if msg is None:
                continue
            if log_time < last and not warned:
                warned = True
                warnings.warn(
                    f'{name}: byte {offset}: chunks overlap in log time and the file has no chunk index; '
                    f'messages from here on are only approximately in log-time order',
                    BagWarning,
                    stacklevel=2,
                )
            heapq.heappush(heap, (log_time, offset, idx, msg))
    while heap:
        yield heapq.heappop(heap)[3]
    if failure is not None:
        raise failure
