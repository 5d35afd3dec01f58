"""Record every topic of an in-process graph into a rosbag2 folder (what ``ros2 bag record -a`` does).

The recorder is an executor tap: it sees each message when it is delivered, at its stamp on
the executor's clock, so the bag's log times are the replay's clock (the source bag's clock
when replaying, the wall clock in real time). Messages that a :class:`~vt_runtime.player.Player`
injects unchanged are written from their original CDR bytes (no re-serialization), and topics
nobody subscribes to are copied raw without ever being decoded. Compression and disk writes run
on a writer thread (:class:`~vt_msgs_py.bag.background.BackgroundBagWriter`), so a slow disk
never delays the graph's callbacks; what a full queue or a failing disk drops is counted. On the
simulated clock (offline replay) nothing has a deadline, so a full queue makes the graph wait for
the disk instead: such a recording drops nothing. Topics copied from a played bag are declared
with that bag's schema, so their bytes stay decodable when the bag is not Jazzy's (Humble).
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos

from vt_msgs_py.bag import BagWriter, TopicSchema, make_qos
from vt_msgs_py.bag.background import DEFAULT_MAX_QUEUED_BYTES, BackgroundBagWriter
from vt_msgs_py.errors import VtError
from vt_runtime.context import Durability, QoS, Reliability

_LOG = logging.getLogger('vt.recorder')
_FLUSH_PERIOD_NS = 1_000_000_000


def to_bag_qos(qos: QoS) -> Qos:
    """Our QoS as the offered profile rosbag2 stores in ``metadata.yaml``."""
    return make_qos(
        reliability='reliable' if qos.reliability is Reliability.RELIABLE else 'best_effort',
        durability='transient_local' if qos.durability is Durability.TRANSIENT_LOCAL else 'volatile',
        depth=qos.depth,
    )


def offered_qos(executor: Any, topic: str) -> tuple[Qos, ...]:
    """The QoS profiles offered by the in-process publishers of ``topic`` (empty if none)."""
    publishers = getattr(getattr(executor, 'bus', None), 'publishers', {}).get(topic, ())
    profiles: list[Qos] = []
    for publisher in publishers:
        qos = getattr(publisher, 'qos', None)
        if isinstance(qos, QoS):
            bag_qos = to_bag_qos(qos)
            if bag_qos not in profiles:
                profiles.append(bag_qos)
    return tuple(profiles)


class Recorder:
    """Write what an executor delivers to a new rosbag2 folder.

    :param executor: the in-process executor (``add_tap`` is used).
    :param folder: the bag folder to create (must not exist or be empty).
    :param topics: record only these topics (``None``: all).
    :param exclude: never record these topics.
    :param max_queued_bytes: message bytes the writer thread may lag behind; past it, messages
        are dropped (counted) on the wall clock, and the graph waits on the simulated clock.
    :param writer_options: passed to :class:`~vt_msgs_py.bag.BagWriter` (chunk size, compression...).
    :raises BagError: if the folder cannot be created.
    """

    def __init__(self, executor: Any, folder: str | os.PathLike[str], *, topics: Iterable[str] | None = None,
                 exclude: Iterable[str] = (), max_queued_bytes: int = DEFAULT_MAX_QUEUED_BYTES,
                 **writer_options: Any) -> None:
        self.folder = Path(folder)
        writer = BagWriter(self.folder, **writer_options)
        writer.open()  # the folder exists (or the error is raised) before the first message
        self._writer = BackgroundBagWriter(writer, max_queued_bytes,
                                           block_when_full=not getattr(executor, 'realtime', False))
        self._executor = executor
        self._only = frozenset(topics) if topics is not None else None
        self._exclude = frozenset(exclude)
        self._declared: set[str] = set()
        self._refused: set[str] = set()
        self._deferred: dict[str, tuple[tuple[Qos, ...] | None, VtError]] = {}
        #: messages of refused topics (not recorded)
        self.skipped = 0
        self._raw: dict[int, tuple[Any, bytes, int | None]] = {}
        self._lock = threading.Lock()
        self._finished = False
        self.errors = 0
        executor.add_tap(self._on_message)
        if getattr(executor, 'realtime', False):
            # on the wall clock a quiet graph must not hold data unwritten: flush every second
            executor.schedule_when(lambda: executor.now_ns() + _FLUSH_PERIOD_NS, self._periodic_flush)

    def _periodic_flush(self) -> None:
        with self._lock:
            if self._finished:
                return
            self._writer.flush()
        self._executor.schedule_when(lambda: self._executor.now_ns() + _FLUSH_PERIOD_NS, self._periodic_flush)

    def wants(self, topic: str) -> bool:
        return topic not in self._exclude and (self._only is None or topic in self._only)

    def declare(self, topic: str, msgtype: str, qos: Iterable[Qos] | None = None, *,
                schema: TopicSchema | None = None) -> bool:
        """Register a topic before its first message (e.g. with the source bag's offered QoS and schema).

        ``schema`` (a played bag's :attr:`TopicInfo.schema <vt_msgs_py.bag.TopicInfo.schema>`) is
        recorded for the topic in place of Jazzy's definition: its messages are copied from that
        bag's bytes, which follow that bag's definition.

        A type the typestore does not know yet may become known with the topic's first message
        (a played bag's own definitions are registered as its channels are read), so a failure
        here only defers the topic to its first message, which then uses these profiles.

        :return: whether the topic is declared now.
        """
        with self._lock:
            if topic in self._declared:
                return True
            if topic in self._refused or self._finished:
                return False
            deferred = self._deferred.get(topic)
            profiles = (tuple(qos or ()) or (deferred[0] if deferred else None)
                        or offered_qos(self._executor, topic) or None)
            try:
                self._writer.add_topic(topic, msgtype, profiles, schema=schema)
            except VtError as exc:
                self._deferred[topic] = (profiles, exc)
                return False
            self._deferred.pop(topic, None)
            self._declared.add(topic)
            return True

    def _declared_for_message(self, topic: str, msgtype: str) -> bool:
        """Declare at the first message; a topic the bag still cannot take (a type rosbags cannot
        describe) is refused for good: logged once, counted in :attr:`errors`, its messages in
        :attr:`skipped`."""
        if self.declare(topic, msgtype):
            return True
        with self._lock:
            if topic not in self._refused and not self._finished:
                self._refused.add(topic)
                self.errors += 1
                _LOG.error('%s is not recorded: %s', topic, self._deferred.pop(topic)[1])
            self.skipped += topic in self._refused
        return False

    def note_raw(self, msg: Any, data: bytes, publish_time_ns: int | None = None) -> None:
        """``msg`` was decoded from ``data``: when it is delivered, write ``data`` itself.

        :param publish_time_ns: the source's publish time, executor ns (``None``: the delivery stamp).
        """
        with self._lock:
            self._raw[id(msg)] = (msg, data, publish_time_ns)

    def write_raw(self, topic: str, msgtype: str, data: bytes, stamp_ns: int,
                  publish_time_ns: int | None = None) -> None:
        """Write already serialized CDR (a topic nobody in the graph decodes).

        :param stamp_ns: log time, executor ns.
        :param publish_time_ns: the source's publish time, executor ns (``None``: ``stamp_ns``).
        """
        if not self.wants(topic) or not self._declared_for_message(topic, msgtype):
            return
        with self._lock:
            if not self._finished:
                self._writer.write_raw(topic, msgtype, data, stamp_ns, publish_time_ns)

    def _on_message(self, topic: str, msg_type: str, msg: Any, stamp_ns: int) -> None:
        with self._lock:
            raw = self._raw.pop(id(msg), None)
        if not self.wants(topic) or not self._declared_for_message(topic, msg_type):
            return
        try:
            with self._lock:
                if self._finished:
                    return
                if raw is not None and raw[0] is msg:
                    self._writer.write_raw(topic, msg_type, raw[1], stamp_ns, raw[2])
                else:
                    self._writer.write(topic, msg, stamp_ns, msgtype=msg_type)
        except VtError as exc:
            self.errors += 1
            _LOG.error('cannot record a %s on %s: %s', msg_type, topic, exc)

    @property
    def message_count(self) -> int:
        return self._writer.message_count

    @property
    def dropped(self) -> int:
        """Messages lost to a full writer queue or a failing disk (logged as they happen)."""
        return self._writer.dropped

    def set_custom_data(self, key: str, value: str) -> None:
        self._writer.set_custom_data(key, value)

    def finish(self) -> None:
        """Close the bag (writes ``metadata.yaml``); later messages are ignored. Idempotent."""
        with self._lock:
            if self._finished:
                return
            self._finished = True
            self._raw.clear()
        try:
            self._writer.finish()
        except (VtError, OSError) as exc:  # the bag keeps what reached the disk; say what was lost
            self.errors += 1
            _LOG.error('%s: recording ended with an error (%d message(s) dropped): %s', self.folder,
                       self._writer.dropped, exc)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.finish()
