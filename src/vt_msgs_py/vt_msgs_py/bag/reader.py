"""Reading recordings: a rosbag2 folder, a bare ``.mcap`` file, or a stream, as one log-time-ordered sequence.

A rosbag2 folder lists its files in ``metadata.yaml`` (``relative_file_paths``); a folder
without it (the recorder crashed before writing it) is read from its ``*.mcap`` files, in split
order. Files are merged by log time and each is opened only when the merge reaches its first
message, so memory stays at about one chunk per file in use however large the bag is.
"""

from __future__ import annotations

import heapq
import logging
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, NamedTuple

import yaml
from rosbags.interfaces import Qos

from vt_msgs_py.bag.damage import ReadStats
from vt_msgs_py.bag.message import BagMessage
from vt_msgs_py.bag.metadata import METADATA_FILE, BagMetadata, metadata_from_dict, read_metadata
from vt_msgs_py.bag.qos import qos_from_yaml
from vt_msgs_py.bag.schema import TopicSchema
from vt_msgs_py.bag.source import DEFAULT_RECORD_SIZE_LIMIT, FileSummary, McapFile
from vt_msgs_py.errors import BagError

_log = logging.getLogger(__name__)

BagSource = str | os.PathLike[str] | IO[bytes]


class TopicInfo(NamedTuple):
    """A topic of a bag.

    :ivar msgtype: ROS 2 type name, e.g. ``'sensor_msgs/msg/Image'``.
    :ivar count: number of messages.
    :ivar qos: the offered QoS profiles recorded for it (possibly empty).
    :ivar schema: its schema as recorded (definition text and type hash): what a copy of its
        messages into another bag declares (``BagWriter.add_topic(..., schema=...)``); ``None``
        when its channel has none.
    """

    msgtype: str
    count: int
    qos: tuple[Qos, ...]
    schema: TopicSchema | None = None


class BagInfo(NamedTuple):
    """What a bag holds. Stamps are int nanoseconds of the bag's clock (0 when it is empty).

    :ivar start_ns: log time of the first message.
    :ivar end_ns: log time of the last message.
    :ivar duration_ns: ``end_ns - start_ns``.
    :ivar message_count: messages in all files.
    :ivar topics: per topic: type, count and QoS.
    :ivar custom_data: rosbag2's ``custom_data`` (from metadata.yaml, else from the MCAP's
        embedded ``rosbag2`` metadata record).
    :ivar files: the storage files read, in order.
    """

    start_ns: int
    end_ns: int
    duration_ns: int
    message_count: int
    topics: dict[str, TopicInfo]
    custom_data: dict[str, str]
    files: tuple[str, ...]


def open_bag(
    path: BagSource,
    topics: Iterable[str] | str | None = None,
    *,
    record_size_limit: int = DEFAULT_RECORD_SIZE_LIMIT,
    stats: ReadStats | None = None,
) -> Iterator[BagMessage]:
    """Iterate over a recording's messages in log-time order, streaming chunk by chunk.

    The files are located (and a bad path reported) when this is called; messages are read as
    the iterator is consumed. A file cut short by a crash yields everything up to its last
    complete chunk and one :class:`~vt_msgs_py.bag.source.BagTruncatedWarning`. A chunk that
    fails its CRC or decompression while the file's chunk index is intact is skipped with a
    :class:`~vt_msgs_py.bag.damage.BagCorruptChunkWarning` (file, byte offset, time span); a
    damaged summary makes the data section be scanned instead (a
    :class:`~vt_msgs_py.bag.damage.BagSummaryWarning`).

    :param path: a rosbag2 folder, a ``.mcap`` file, or an open binary stream (a pipe is read in
        one pass).
    :param topics: only these topic names (a single name is accepted too); ``None`` for all.
    :param record_size_limit: largest record or uncompressed chunk accepted, bytes; larger means
        a corrupt length field and raises :class:`BagError`.
    :param stats: filled while iterating with what was skipped (corrupt chunks, damaged summaries).
    :raises BagError: the path is not a bag, or (while iterating) a file is corrupt where no
        index leads past the damage: the message names the file and byte offset.
    """
    wanted = _topic_set(topics)
    files, meta = _locate(path, record_size_limit, stats)
    return _merge(files, _start_hints(files, meta), wanted)


def bag_info(path: BagSource, *, record_size_limit: int = DEFAULT_RECORD_SIZE_LIMIT) -> BagInfo:
    """Summarize a recording: span, counts, topics, custom data.

    Uses each file's MCAP summary when it has statistics; otherwise (a crashed recording, or a
    writer that writes none) reads every chunk to count.

    :param path: as for :func:`open_bag`.
    """
    files, meta = _locate(path, record_size_limit)
    summaries = [f.summary() for f in files]
    meta_qos = {t.name: t.offered_qos_profiles for t in meta.topics} if meta else {}
    meta_hash = {t.name: t.type_description_hash for t in meta.topics} if meta else {}
    types: dict[str, str] = {}
    schemas: dict[str, TopicSchema] = {}
    counts: dict[str, int] = {}
    qos: dict[str, tuple[Qos, ...]] = {}
    for file, summary in zip(files, summaries, strict=True):
        for cid, channel in summary.channels.items():
            types.setdefault(channel.topic, channel.msgtype)
            if channel.schema is not None and channel.topic not in schemas:
                type_hash = channel.metadata.get('topic_type_hash') or meta_hash.get(channel.topic, '')
                schemas[channel.topic] = TopicSchema(
                    channel.schema.name, channel.schema.encoding, bytes(channel.schema.data), type_hash
                )
            counts[channel.topic] = counts.get(channel.topic, 0) + summary.counts.get(cid, 0)
            if not qos.get(channel.topic):
                text = channel.metadata.get('offered_qos_profiles', '')
                where = f'{file.name}: channel {channel.topic!r}: offered_qos_profiles'
                qos[channel.topic] = qos_from_yaml(text, where) or meta_qos.get(channel.topic, ())
    starts = [s.start_ns for s in summaries if s.start_ns is not None]
    ends = [s.end_ns for s in summaries if s.end_ns is not None]
    start = min(starts) if starts else 0
    end = max(ends) if ends else 0
    return BagInfo(
        start_ns=start,
        end_ns=end,
        duration_ns=end - start,
        message_count=sum(counts.values()),
        topics={t: TopicInfo(types[t], counts[t], qos[t], schemas.get(t)) for t in sorted(types)},
        custom_data=dict(meta.custom_data) if meta else _embedded_custom_data(summaries),
        files=tuple(f.name for f in files),
    )


def bag_topics(
    path: BagSource, *, record_size_limit: int = DEFAULT_RECORD_SIZE_LIMIT
) -> dict[str, TopicInfo]:
    """Per topic: type, message count and offered QoS (see :func:`bag_info`)."""
    return bag_info(path, record_size_limit=record_size_limit).topics


def _topic_set(topics: Iterable[str] | str | None) -> frozenset[str] | None:
    if topics is None:
        return None
    if isinstance(topics, str):
        return frozenset((topics,))
    wanted = frozenset(topics)
    for topic in wanted:
        if not isinstance(topic, str):
            raise TypeError(f'topics must be names (str), got {topic!r}')
    return wanted


def _locate(path: BagSource, limit: int, stats: ReadStats | None = None) -> tuple[list[McapFile], BagMetadata | None]:
    """The storage files of a bag, in order, and its metadata.yaml when there is one."""
    if not isinstance(path, (str, os.PathLike)):
        if not hasattr(path, 'read'):
            raise TypeError(f'a bag is a folder, a .mcap path or a binary stream, not {path!r}')
        return [McapFile(path, record_size_limit=limit, stats=stats)], None
    root = Path(path)
    if root.is_file():
        return [McapFile(root, record_size_limit=limit, stats=stats)], None
    if not root.is_dir():
        raise BagError(f'{root}: no such bag (neither a rosbag2 folder nor an .mcap file)')
    meta_path = root / METADATA_FILE
    if not meta_path.exists():
        found = sorted(root.glob('*.mcap'), key=_split_order)
        if not found:
            raise BagError(f'{root}: not a bag: no {METADATA_FILE} and no .mcap file')
        return [McapFile(p, record_size_limit=limit, stats=stats) for p in found], None
    meta = read_metadata(meta_path)
    if meta.storage_identifier != 'mcap':
        raise BagError(
            f'{meta_path}: storage_identifier: {meta.storage_identifier!r}; only mcap bags are supported '
            f'(convert with `ros2 bag convert`)'
        )
    if meta.compression_mode:
        raise BagError(
            f'{meta_path}: compression_mode: {meta.compression_mode!r} ({meta.compression_format}) is not '
            f'supported; record with MCAP chunk compression instead'
        )
    files = []
    for rel in meta.relative_file_paths:
        file = root / rel
        if not file.is_file():
            raise BagError(f'{meta_path}: relative_file_paths lists {rel!r}, which is not in {root}')
        files.append(McapFile(file, record_size_limit=limit, stats=stats))
    return files, meta


def _split_order(path: Path) -> tuple[str, int, str]:
    """``bag_2.mcap`` before ``bag_10.mcap``: split files sort by their numeric suffix."""
    match = re.fullmatch(r'(.*?)(\d+)', path.stem)
    if match:
        return match[1], int(match[2]), path.name
    return path.stem, -1, path.name


def _start_hints(files: list[McapFile], meta: BagMetadata | None) -> list[int | None]:
    """Each file's first log time from metadata.yaml, to open files only when they are needed."""
    if meta is None:
        return [None] * len(files)
    starts = {Path(f.path).name: f.starting_time_ns for f in meta.files if f.message_count}
    return [starts.get(Path(f.name).name) for f in files]


def _merge(
    files: list[McapFile], hints: list[int | None], topics: frozenset[str] | None
) -> Iterator[BagMessage]:
    """Merge the files' ordered streams by log time (ties: earlier file first)."""
    if len(files) == 1:
        yield from files[0].messages(topics)
        return
    heap: list[tuple[int, int, BagMessage, Iterator[BagMessage]]] = []
    waiting = sorted((h, i) for i, h in enumerate(hints) if h is not None)
    waiting.reverse()

    def activate(i: int) -> None:
        stream = files[i].messages(topics)
        first = next(stream, None)
        if first is not None:
            heapq.heappush(heap, (first.log_time_ns, i, first, stream))

    for i, hint in enumerate(hints):
        if hint is None:
            activate(i)
    while heap or waiting:
        while waiting and (not heap or waiting[-1][0] <= heap[0][0]):
            activate(waiting.pop()[1])
        if not heap:
            continue
        _, i, msg, stream = heapq.heappop(heap)
        yield msg
        following = next(stream, None)
        if following is not None:
            heapq.heappush(heap, (following.log_time_ns, i, following, stream))


def _embedded_custom_data(summaries: list[FileSummary]) -> dict[str, str]:
    """``custom_data`` from the last ``rosbag2`` metadata record of a bare MCAP (rosbag2 embeds
    its metadata as ``serialized_metadata``); empty when there is none or it is not readable."""
    for summary in reversed(summaries):
        for record in reversed(summary.metadata):
            text = record.get('serialized_metadata')
            if not text:
                continue
            try:
                doc = yaml.safe_load(text)
                info = metadata_from_dict({'rosbag2_bagfile_information': doc}, 'serialized_metadata')
            except (yaml.YAMLError, BagError) as exc:
                # The embedded copy is a convenience (metadata.yaml is authoritative): skip it.
                _log.debug('ignoring unreadable embedded rosbag2 metadata: %s', exc)
                continue
            return dict(info.custom_data)
    return {}
