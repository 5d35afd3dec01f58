"""Writing a recording: a new rosbag2 folder (``metadata.yaml`` v9 + one ``.mcap``).

The MCAP is what rosbag2's MCAP storage plugin writes on Jazzy, so ``ros2 bag``, Foxglove,
rosbags and mcap-ros2-support all read it: profile ``ros2``; message encoding ``cdr``; one schema
per type, encoding ``ros2msg``, holding the definition with every dependency (``====`` /
``MSG:`` sections, from rosbags' ``generate_msgdef(..., ros_version=2)``); channel metadata
``offered_qos_profiles`` (YAML string, Jazzy's string policies) and ``topic_type_hash``
(RIHS01); zstd chunks with message indexes, chunk indexes, a Statistics record and a summary;
and, like rosbag2, a ``rosbag2`` metadata record embedding the final ``metadata.yaml``.

Crash safety: mcap's Python writer closes a chunk only when it outgrows ``chunk_size``, so at a
low data rate a killed recorder would lose everything since the last full chunk. Here chunks
are closed (and the file flushed to the OS) by size *or* once they span ``max_chunk_duration_s``
of log time, so a process crash loses at most about that much; ``metadata.yaml`` is written by
:meth:`BagWriter.finish`, and a folder without it stays readable by
:func:`~vt_msgs_py.bag.reader.open_bag`. (Chunks are not fsynced one by one: a power cut can
lose what the OS had not written yet.)
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import Any

from mcap.writer import LIBRARY_IDENTIFIER
from rosbags.interfaces import Qos

from vt_msgs_py.bag.diskfile import SavedFile
from vt_msgs_py.bag.mcap_writer import McapWriter
from vt_msgs_py.bag.metadata import (
    BagMetadata,
    metadata_to_dict,
    write_metadata,
)
from vt_msgs_py.bag.qos import dump_yaml
from vt_msgs_py.bag.schema import TopicSchema, checked_stamp, jazzy_schema
from vt_msgs_py.bag.topic_table import TopicTable
from vt_msgs_py.errors import BagError

DEFAULT_CHUNK_SIZE = 2**20  # bytes; mcap's own default
_COMPRESSION = {'zstd': 'zstd', 'lz4': 'lz4', 'none': '', '': ''}  # our name -> MCAP's
_MESSAGE_OVERHEAD = 31  # bytes of an MCAP Message record besides its data
__all__ = ['DEFAULT_CHUNK_SIZE', 'BagWriter', 'TopicSchema', 'checked_stamp']

try:
    _VERSION = version('vt_msgs_py')
except PackageNotFoundError:  # running from a source tree that was never installed
    _VERSION = '0'


class BagWriter:
    """Create a new rosbag2 folder and write messages to it.

    Use as a context manager (``finish()`` runs on exit, also when the body raised, so what was
    written stays a complete bag) or call :meth:`finish` yourself::

        with BagWriter('out/episode_3') as bag:
            bag.write('/vt/taxels', msg, log_time_ns)

    :param folder: the bag folder; must not exist or be empty. The file is
        ``<folder>/<folder name>_0.mcap``.
    :param chunk_size: close a chunk once it holds about this many bytes (before compression).
    :param max_chunk_duration_s: close a chunk once it spans this much log time, seconds: the
        most a crash of the writing process loses.
    :param compression: chunk compression: ``'zstd'``, ``'lz4'`` or ``'none'``.
    :param custom_data: initial rosbag2 ``custom_data`` (str -> str).
    :raises BagError: the folder exists and is not empty, or is not a folder.
    :raises ValueError: an argument is out of range.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        *,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        max_chunk_duration_s: float = 1.0,
        compression: str = 'zstd',
        custom_data: dict[str, str] | None = None,
    ) -> None:
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size <= 0:
            raise ValueError(f'chunk_size must be a positive int (bytes), got {chunk_size!r}')
        if not max_chunk_duration_s > 0:
            raise ValueError(f'max_chunk_duration_s must be > 0 seconds, got {max_chunk_duration_s!r}')
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be 'zstd', 'lz4' or 'none', got {compression!r}")
        self.folder = Path(folder)
        self.path = self.folder / f'{self.folder.name}_0.mcap'
        if self.folder.exists() and (not self.folder.is_dir() or any(self.folder.iterdir())):
            raise BagError(
                f'{self.folder}: exists and is not an empty folder; a bag is always written to a new one'
            )
        self._chunk_size = chunk_size
        self._max_span_ns = int(max_chunk_duration_s * 1e9)
        self._compression = compression
        self._finished = False
        self._editing = False  # inside write_raw_in_place's block
        self._custom: dict[str, str] = {}
        for key, value in (custom_data or {}).items():
            self.set_custom_data(key, value)
        self._disk: SavedFile | None = None  # once opened
        self._mcap: McapWriter | None = None
        self._table = TopicTable(self.path)
        self._topics = self._table.topics
        self._chunk_bytes = 0
        self._chunk_min: int | None = None
        self._chunk_max = 0
        self._first: int | None = None
        self._last = 0

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.finish()

    def open(self) -> None:
        """Create the folder and start the MCAP (done by the first write if not called)."""
        if self._mcap is not None:
            return
        self._check_open()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self._disk = SavedFile(self.path)  # closed by finish()
            self._mcap = McapWriter(self._disk.file, _COMPRESSION[self._compression], self._chunk_size)
            self._mcap.start(profile='ros2', library=f'vt_msgs_py/{_VERSION} (records: {LIBRARY_IDENTIFIER})')
        except OSError as exc:
            raise BagError(f'{self.path}: cannot create: {exc.strerror}') from None
        self._disk.kept()

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        qos: Qos | Iterable[Qos] | None = None,
        *,
        schema: TopicSchema | None = None,
    ) -> None:
        """Declare a topic (optional: the first write declares it with the default QoS).

        A topic copied from another recording (:meth:`write_raw` of its bytes) is declared with
        that recording's schema, ``schema=bag_info(source).topics[topic].schema``: its bytes follow
        the source's definition, which for another distro's bag is not Jazzy's (a Humble
        ``sensor_msgs/Range`` has no ``variance``), and a type rosbags cannot describe (service
        events) is recorded from it too. Such a topic takes only raw copies, unless its schema has
        the typestore's layout (:mod:`vt_msgs_py.bag.topic_table`).

        :param topic: topic name, e.g. ``'/vt/taxels'``.
        :param msgtype: ROS 2 type, e.g. ``'vt_msgs/msg/TaxelArray'``: known to the typestore,
            unless ``schema`` is given.
        :param qos: offered profile(s) to record; ``None``: reliable, volatile, keep-last 5.
        :param schema: the source bag's schema and type hash for the topic (written unchanged);
            ``None``: the typestore's definition of ``msgtype`` and its RIHS01 hash.
        :raises BagError: the topic was declared with another type, the type is unknown (and no
            schema given), or ``schema`` is of another type.
        """
        if not isinstance(topic, str) or not topic:
            raise ValueError(f'topic must be a non-empty name, got {topic!r}')
        known = self._topics.get(topic)
        if known is not None:
            if known.msgtype != msgtype:
                raise BagError(
                    f'{self.path}: topic {topic!r} is {known.msgtype}, cannot also write {msgtype}'
                )
            return
        recorded, jazzy = self._table.schema_for(topic, msgtype, schema)
        self.open()
        assert self._mcap is not None
        self._table.register(self._mcap, topic, msgtype, qos, recorded, jazzy)

    @staticmethod
    def check_recordable(topic: str, msgtype: str) -> None:
        """Raise :class:`BagError` unless a bag can describe ``msgtype`` (see :meth:`definition`)."""
        jazzy_schema('', topic, msgtype)

    def definition(self, topic: str, msgtype: str) -> tuple[str, str]:
        """``(ros2msg text with dependencies, RIHS01 hash)`` of ``msgtype``, as the topic's schema records it.

        :raises BagError: naming the bag and topic, when the typestore cannot describe the type
            (unknown, or one rosbags cannot generate: it raises ``AssertionError`` for some
            service event types).
        """
        schema = jazzy_schema(f'{self.path}: ', topic, msgtype)
        return schema.data.decode(), schema.type_hash

    def write(self, topic: str, msg: Any, log_time_ns: int, msgtype: str | None = None,
              publish_time_ns: int | None = None) -> None:
        """Serialize a typestore dataclass to CDR and write it.

        :param topic: topic name.
        :param msg: the message (a :mod:`vt_msgs_py.typestore` dataclass).
        :param log_time_ns: receive time, int nanoseconds (the bag's clock).
        :param msgtype: its type; default ``msg.__msgtype__``.
        :param publish_time_ns: publish time, int nanoseconds; default ``log_time_ns``.
        :raises BagError: the message does not serialize as ``msgtype``.
        """
        msgtype, data = self.serialize(topic, msg, msgtype)
        self.write_raw(topic, msgtype, data, log_time_ns, publish_time_ns)

    def serialize(self, topic: str, msg: Any, msgtype: str | None = None) -> tuple[str, bytes]:
        """``(msgtype, CDR bytes)`` of a typestore dataclass, as :meth:`write` would write it.

        :raises BagError: naming the bag and topic, when ``msg`` does not serialize as ``msgtype``,
            or the topic was declared with a source bag's schema that is not the typestore's.
        """
        return self._table.serialize(topic, msg, msgtype)

    def write_raw(self, topic: str, msgtype: str, data: bytes | bytearray | memoryview, log_time_ns: int,
                  publish_time_ns: int | None = None) -> None:
        """Write already serialized CDR bytes unchanged (replay tools copy input topics this way).

        :param data: CDR with its 4-byte encapsulation header, e.g. :attr:`BagMessage.data`.
        :param log_time_ns: receive time, int nanoseconds.
        :param publish_time_ns: publish time, int nanoseconds; default ``log_time_ns``.
        """
        self._append(topic, msgtype, data, log_time_ns, publish_time_ns)
        self._close_full_chunk()

    @contextlib.contextmanager
    def write_raw_in_place(
        self,
        topic: str,
        msgtype: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> Iterator[memoryview]:
        """Write ``data`` as :meth:`write_raw` does, and yield its copy in the open chunk for editing.

        What the caller changes in the view before the block ends is what the file holds. Replay
        draws overlays this way: an overlay is its frame's bytes with some pixels changed, and
        drawing on the chunk's copy of the frame saves copying every frame once more (0.1 ms a
        640x480 frame). When the block raises, the message is reset to ``data`` (nothing
        half-edited reaches the file) and the error goes on.

        :raises BufferError: something is written to, flushed or finished on this bag inside the
            block (that could close the chunk under the view), or an array on the view outlives
            the block (the chunk could move under it).
        """
        offset, payload = self._append(topic, msgtype, data, log_time_ns, publish_time_ns)
        assert self._mcap is not None
        view = self._mcap.chunk_view(offset, len(payload))
        self._editing = True
        try:
            yield view
        except BaseException:
            view[:] = payload
            raise
        finally:
            self._editing = False
            view.release()
        if self._mcap.chunk_held_elsewhere():
            raise BufferError(f'{self.path}: {topic}: an array on the in-place view outlives its block')
        self._close_full_chunk()

    def _append(
        self,
        topic: str,
        msgtype: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None,
    ) -> tuple[int, bytes | bytearray]:
        """Add one message to the open chunk (closing it first when it spans too long): its payload and offset there."""
        self._check_open()
        log_time = checked_stamp('log_time_ns', log_time_ns)
        publish_time = log_time if publish_time_ns is None else checked_stamp('publish_time_ns', publish_time_ns)
        if not isinstance(data, (bytes, bytearray, memoryview)) or len(data) < 4:
            raise BagError(
                f'{self.path}: {topic}: data must be CDR bytes (>= 4 with the header), '
                f'got {type(data).__name__}'
            )
        self.add_topic(topic, msgtype)  # declares it, or checks the type of a declared one
        entry = self._topics[topic]
        assert self._mcap is not None
        if self._chunk_min is not None:
            span = max(self._chunk_max, log_time) - min(self._chunk_min, log_time)
            if span >= self._max_span_ns:
                self.flush()
        entry.count += 1
        # the MCAP writer copies the data into the open chunk at once (it always chunks), so a
        # bytearray the caller reuses needs no copy of its own; a memoryview may not count bytes
        payload = data if isinstance(data, (bytes, bytearray)) else bytes(data)
        offset = self._mcap.add_message(entry.channel_id, log_time, payload, publish_time, entry.count)
        self._chunk_min = log_time if self._chunk_min is None else min(self._chunk_min, log_time)
        self._chunk_max = max(self._chunk_max, log_time)
        self._first = log_time if self._first is None else min(self._first, log_time)
        self._last = max(self._last, log_time)
        self._chunk_bytes += len(payload) + _MESSAGE_OVERHEAD
        return offset, payload

    def _close_full_chunk(self) -> None:
        if self._chunk_bytes >= self._chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand everything to the OS now.

        Writes do this by themselves (by size and by log-time span); a recorder that may sit idle
        calls it from a timer so that an idle period cannot hold data unwritten.

        :raises BagError: the disk failed (now or before): naming the file and the byte where the
            failed chunk starts; the file is closed there, keeping :attr:`saved_message_count` messages.
        """
        self._check_not_editing()
        if self._failure is not None:
            raise self._failure
        if self._mcap is not None and not self._finished:
            self._close_chunk()
        self._chunk_bytes = 0
        self._chunk_min = None
        self._chunk_max = 0

    def set_custom_data(self, key: str, value: str) -> None:
        """Set a rosbag2 ``custom_data`` entry (written to metadata.yaml by :meth:`finish`)."""
        self._check_open()
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f'custom_data keys and values are strings, got {key!r}: {value!r}')
        self._custom[key] = value

    @property
    def message_count(self) -> int:
        """Messages written so far (after a disk failure, more than the file holds: see :attr:`saved_message_count`)."""
        return sum(t.count for t in self._topics.values())

    @property
    def saved_message_count(self) -> int:
        """Messages in the chunks the OS has taken: what the file holds, also after a disk failure."""
        return self._disk.saved if self._disk is not None else 0

    def _close_chunk(self) -> None:
        """Close the open chunk, or fail the bag (:meth:`SavedFile.fail`) when the disk refuses it."""
        assert self._mcap is not None and self._disk is not None
        pending = self._mcap.chunk_message_count
        try:
            self._mcap.flush()
        except OSError as exc:
            raise self._fail(f'a chunk of {pending} message(s)', exc) from None
        self._disk.kept(pending)

    @property
    def _failure(self) -> BagError | None:
        """What the disk refused, once it did (the bag is closed after its last good chunk)."""
        return self._disk.failure if self._disk is not None else None

    def _fail(self, what: str, exc: OSError) -> BagError:
        assert self._disk is not None
        self._finished = True
        return self._disk.fail(what, exc)

    def metadata(self) -> BagMetadata:
        """The metadata.yaml content for what has been written so far."""
        return self._table.metadata(self._first, self._last, dict(self._custom))

    def finish(self) -> None:
        """Close the last chunk, write the summary, close the file, write metadata.yaml.

        Idempotent; also run on leaving the ``with`` block. When the disk fails here, a
        :class:`BagError` names the file and byte; the file is closed after its last complete
        chunk, readable as a crashed recording (no metadata.yaml). After an earlier failure (already
        raised by a write or flush) this only returns.
        """
        self._check_not_editing()
        if self._finished:
            return
        self.open()
        assert self._mcap is not None and self._disk is not None
        self._close_chunk()
        self._finished = True
        meta = self.metadata()
        try:
            self._mcap.add_metadata(
                'rosbag2', {'serialized_metadata': dump_yaml(metadata_to_dict(meta)).rstrip('\n')}
            )
            self._mcap.finish()
            os.fsync(self._disk.file.fileno())
        except OSError as exc:
            raise self._fail('the summary', exc) from None
        self._disk.file.close()
        write_metadata(meta, self.folder)

    def _check_not_editing(self) -> None:
        if self._editing:
            raise BufferError(f'{self.path}: inside write_raw_in_place: nothing else can be written until its block ends')

    def _check_open(self) -> None:
        self._check_not_editing()
        if self._finished:
            raise self._failure or BagError(f'{self.path}: the bag is finished; nothing more can be written to it')
