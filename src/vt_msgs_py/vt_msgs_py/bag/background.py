"""A bag writer that never makes its caller wait for compression or the disk.

A recorder in a live graph runs on the thread that delivers messages (the executor, the rclpy
callback): if it compressed and wrote chunks there, a slow disk or a 2 ms zstd chunk would
delay every other callback of the robot. :class:`BackgroundBagWriter` keeps the
:class:`~vt_msgs_py.bag.BagWriter` API but only queues the work; one thread of its own writes
it, in the order it was queued, so the bag is byte for byte what the same calls on a plain
``BagWriter`` produce (zstd and the file writes release the GIL: on two cores the compression
runs beside the graph).

Misuse is refused on the caller, at once, as ``BagWriter`` refuses it (a bad timestamp, a topic
written with two types, a type the typestore cannot describe, a message that does not
serialize). The queue is bounded in bytes, as rosbag2's cache is (``max_cache_size``): when the
disk cannot keep up for longer than the queue holds, new messages are dropped and counted in
:attr:`BackgroundBagWriter.dropped` rather than stalling the robot or growing without limit.
With ``block_when_full=True`` (replay on a simulated clock, which has no deadline to miss) the
caller waits for room instead, and nothing is dropped. A failure on the writing thread (disk
full) is kept in :attr:`error`; the messages of the chunk that failed and every later one are
dropped and counted, and :meth:`finish` raises it: nothing is lost silently. What was queued
is on disk only once :meth:`finish` (or a :meth:`flush` and the queue draining) has happened, so
a crash of the process loses the queue as well as the open chunk.
"""

from __future__ import annotations

import collections
import functools
import logging
import threading
from collections.abc import Callable
from typing import Any

from vt_msgs_py.bag.schema import TopicSchema, checked_stamp, is_jazzy
from vt_msgs_py.bag.writer import BagWriter
from vt_msgs_py.errors import BagError, VtError

_LOG = logging.getLogger('vt.bag.background')
#: default queue bound, bytes of message data (rosbag2's default cache is 100 MiB)
DEFAULT_MAX_QUEUED_BYTES = 256 * 2**20


class BackgroundBagWriter:
    """Queue writes for a :class:`BagWriter` and perform them on a thread of its own.

    :param writer: a new, unopened or open ``BagWriter`` (used only by the writing thread from now on).
    :param max_queued_bytes: message bytes the queue may hold before new messages are dropped (or,
        with ``block_when_full``, before the caller waits).
    :param block_when_full: make :meth:`write_raw` wait until the queue has room instead of
        dropping: for callers without a deadline (a replay on the simulated clock).
    """

    def __init__(self, writer: BagWriter, max_queued_bytes: int = DEFAULT_MAX_QUEUED_BYTES,
                 *, block_when_full: bool = False) -> None:
        if max_queued_bytes <= 0:
            raise ValueError(f'max_queued_bytes must be positive, got {max_queued_bytes}')
        self.writer = writer
        self.folder = writer.folder
        self.max_queued_bytes = max_queued_bytes
        self.block_when_full = block_when_full
        self._queue: collections.deque[tuple[Callable[..., Any], tuple[Any, ...], int]] = collections.deque()
        self._queued_bytes = 0
        self._types: dict[str, tuple[str, bool]] = {}  # topic -> (type, its schema is the typestore's)
        lock = threading.RLock()
        self._cond = threading.Condition(lock)  # the writing thread waits here for work
        self._room = threading.Condition(lock)  # a blocking caller waits here for queue space
        self._handed = 0  # messages the writing thread passed to the writer
        self._closing = False
        self._finished = False
        #: messages refused because the queue was full or the writing thread had failed
        self.dropped = 0
        #: messages accepted and handed to the writer: once :meth:`finish` returns without an error,
        #: what the bag holds (after a file failure, the chunk that failed is lost with it)
        self.message_count = 0
        #: the failure of the file (disk full, ...), re-raised by :meth:`finish`
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=f'bag-writer {writer.folder.name}', daemon=True)
        self._thread.start()

    # --- the BagWriter API, queued --------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, qos: Any = None, *, schema: TopicSchema | None = None) -> None:
        """Declare a topic (see :meth:`BagWriter.add_topic`); a second type for it is refused here."""
        with self._cond:
            self._declare(topic, msgtype, schema)
            self._put(functools.partial(self.writer.add_topic, schema=schema), (topic, msgtype, qos), 0)

    def set_custom_data(self, key: str, value: str) -> None:
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f'custom_data keys and values are strings, got {key!r}: {value!r}')
        self._put(self.writer.set_custom_data, (key, value), 0)

    def flush(self) -> None:
        """Close the open chunk once everything queued before this call is written."""
        self._put(self.writer.flush, (), 0)

    def write(self, topic: str, msg: Any, log_time_ns: int, msgtype: str | None = None,
              publish_time_ns: int | None = None) -> bool:
        """Serialize ``msg`` now (on the caller: it may be reused after this call) and queue it."""
        declared = self._types.get(topic)
        if declared is not None and not declared[1]:
            raise BagError(f"{self.writer.path}: {topic}: declared with its source bag's definition of "
                           f"{declared[0]}, which is not the typestore's: only raw copies can be written to it")
        msgtype, data = self.writer.serialize(topic, msg, msgtype)
        return self.write_raw(topic, msgtype, data, log_time_ns, publish_time_ns)

    def write_raw(self, topic: str, msgtype: str, data: bytes | bytearray | memoryview, log_time_ns: int,
                  publish_time_ns: int | None = None) -> bool:
        """Queue serialized CDR; False (and :attr:`dropped` + 1) when the queue is full or writing failed.

        With ``block_when_full`` a full queue makes this wait for the writing thread instead.
        """
        checked_stamp('log_time_ns', log_time_ns)
        if publish_time_ns is not None:
            checked_stamp('publish_time_ns', publish_time_ns)
        if not isinstance(data, (bytes, bytearray, memoryview)) or len(data) < 4:
            raise BagError(f'{self.writer.path}: {topic}: data must be CDR bytes (>= 4 with the header), '
                           f'got {type(data).__name__}')
        size = len(data)
        with self._cond:
            self._check_open()
            self._declare(topic, msgtype)
            if self.block_when_full:
                while self.error is None and self._queue and self._queued_bytes + size > self.max_queued_bytes:
                    self._room.wait()
                self._check_open()
            if self.error is not None or (self._queue and self._queued_bytes + size > self.max_queued_bytes):
                self.dropped += 1
                if self.dropped == 1 or self.dropped % 1000 == 0:
                    _LOG.warning('%s: %d message(s) dropped so far (%s)', self.folder, self.dropped,
                                 self.error or f'the writer is {self._queued_bytes} bytes behind')
                return False
            self._queue.append((self.writer.write_raw, (topic, msgtype, bytes(data), log_time_ns, publish_time_ns),
                                size))
            self._queued_bytes += size
            self.message_count += 1
            self._cond.notify()
        return True

    @property
    def queued_bytes(self) -> int:
        """Message bytes accepted but not written yet."""
        return self._queued_bytes

    def finish(self) -> None:
        """Write everything queued, finish the bag, stop the thread; raise the writing thread's error.

        Idempotent. After an error the file is closed and keeps its complete chunks (readable as a
        crashed recording; no ``metadata.yaml`` when the failure hit the summary).
        """
        with self._cond:
            if self._finished:
                return
            self._finished = self._closing = True
            self._cond.notify()
        self._thread.join()
        try:
            self.writer.finish()
        except (VtError, OSError) as exc:
            if self.error is None:
                self.error = exc
                self._count_unsaved()
        if self.error is not None:
            raise self.error

    def __enter__(self) -> BackgroundBagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()

    # --- the writing thread --------------------------------------------------------------------
    def _put(self, call: Callable[..., Any], args: tuple[Any, ...], size: int) -> None:
        with self._cond:
            self._check_open()
            self._queue.append((call, args, size))
            self._cond.notify()

    def _declare(self, topic: str, msgtype: str, schema: TopicSchema | None = None) -> None:
        """Refuse, on the caller, a second type for a topic or a type the bag cannot describe."""
        known = self._types.get(topic)
        if known is None:
            if schema is None:
                self.writer.definition(topic, msgtype)  # raises BagError now, not once per message later
            elif schema.name != msgtype:
                raise BagError(f'{self.writer.path}: topic {topic!r} is {msgtype}, its schema is of {schema.name!r}')
            self._types[topic] = (msgtype, schema is None or is_jazzy(schema))
        elif known[0] != msgtype:
            raise BagError(f'{self.writer.path}: topic {topic!r} is {known[0]}, cannot also write {msgtype}')

    def _check_open(self) -> None:
        if self._finished:
            raise BagError(f'{self.writer.path}: the bag is finished; nothing more can be written to it')

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._queue and not self._closing:
                    self._cond.wait()
                if not self._queue:
                    return
                call, args, size = self._queue.popleft()
            lost = False
            try:
                if self.error is None:
                    self._handed += bool(size)
                    call(*args)
                else:
                    lost = bool(size)
            except Exception as exc:  # noqa: BLE001 - disk full, or a bug: never a silently dead thread
                # the caller checked stamps, types and data, so anything raised here concerns the file
                with self._cond:
                    self.error = exc
                    self._count_unsaved()
                _LOG.error('%s: writing failed, later messages are dropped: %s: %s', self.folder,
                           type(exc).__name__, exc)
            with self._cond:
                self._queued_bytes -= size
                if lost:
                    self.dropped += 1
                    self.message_count -= 1
                self._room.notify_all()

    def _count_unsaved(self) -> None:
        """After a file failure: the messages handed over that the file does not hold (the failed
        chunk's, the one being written) move from :attr:`message_count` to :attr:`dropped`."""
        unsaved = self._handed - self.writer.saved_message_count
        self.message_count -= unsaved
        self.dropped += unsaved
        self._handed -= unsaved
