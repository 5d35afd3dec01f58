"""Play a recording into the in-process executor (what ``ros2 bag play`` does for a ROS graph).

Streaming: the bag is read as the executor's clock advances — a pump event on the executor
injects the messages of the next ``lookahead_s`` of bag time and reschedules itself at the next
unread message — so memory stays constant however long the bag. Each message is injected at
its log time (shifted by ``offset_ns``: 0 on a bag-clock executor, "now - bag start" on the
wall clock). A message is decoded only if some subscription listens to its (remapped) topic;
otherwise its bytes go straight to the recorder, if there is one, or it is skipped. Copies
keep the source's publish time (shifted by the same offset), as ``vt-overlay replay`` does.
Playing is :attr:`Player.done` once the last message has been delivered (or copied), not merely
once the clock reaches its stamp: a recorder finished right after :meth:`Player.play` holds it.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from vt_msgs_py.bag import BagMessage, ReadStats, bag_info, open_bag
from vt_msgs_py.errors import VtError
from vt_runtime.recorder import Recorder

_LOG = logging.getLogger('vt.player')


def subscriber_count(executor: Any, topic: str) -> int:
    """Active in-process subscriptions on ``topic`` (the executor's own count if it offers one)."""
    hook = getattr(executor, 'subscription_count', None)
    if callable(hook):
        return int(hook(topic))
    subscriptions = getattr(getattr(executor, 'bus', None), 'subscriptions', {}).get(topic, ())
    return sum(1 for s in subscriptions if getattr(s, 'active', True))


class Player:
    """Inject a bag's messages into an executor at their log times.

    :param executor: the in-process executor.
    :param bag: a rosbag2 folder or ``.mcap`` file.
    :param topics: play only these topics (bag names, before remapping); ``None``: all.
    :param remap: ``{bag topic: graph topic}``.
    :param recorder: also copy the played messages into this recording (raw bytes, no re-encode,
        under the bag's own schema for each topic).
    :param offset_ns: added to every log time; ``None``: 0 on a bag-clock executor, and
        ``now - first log time`` on a real-time one (the bag starts playing now).
    :param lookahead_s: bag time injected ahead of the executor's clock, seconds.
    :raises BagError: if the bag cannot be opened.
    """

    def __init__(self, executor: Any, bag: str | os.PathLike[str], *, topics: Iterable[str] | None = None,
                 remap: Mapping[str, str] | None = None, recorder: Recorder | None = None,
                 offset_ns: int | None = None, lookahead_s: float = 0.2) -> None:
        self._executor = executor
        self.bag = bag
        self.info = bag_info(bag)
        wanted = None if topics is None else list(topics)
        unknown = sorted(set(wanted or ()) - set(self.info.topics))
        if unknown:
            _LOG.warning('%s has no topic(s) %s (it has: %s)', bag, ', '.join(unknown), ', '.join(self.info.topics))
        #: what reading the bag skipped: corrupt chunks (warned of; their messages are not played)
        self.read_stats = ReadStats()
        self._messages: Iterator[BagMessage] = open_bag(bag, topics=wanted, stats=self.read_stats)
        self._remap = dict(remap or {})
        self._recorder = recorder
        self._lookahead_ns = int(lookahead_s * 1e9)
        if offset_ns is None:
            offset_ns = executor.now_ns() - self.info.start_ns if getattr(executor, 'realtime', False) else 0
        self._offset_ns = int(offset_ns)
        self._steps_ns = getattr(executor, 'clock_step_ns', 0)
        self._next: BagMessage | None = None
        self._started = False
        self._exhausted = False
        self._last_log_ns: int | None = None
        self._delivered = False  # the event after the last message's delivery has run
        self.decoded = 0
        self.copied_raw = 0
        self.skipped = 0
        self.decode_errors = 0
        self.read = 0  # messages taken from the bag so far (at most one lookahead ahead of the clock)
        for name, topic in self.info.topics.items():  # its topics join the graph, as a bag player's publishers do
            if wanted is None or name in wanted:
                executor.bus.check_type(self._remap.get(name, name), topic.msgtype, f'bag {bag}')
        if recorder is not None:
            for name, topic in self.info.topics.items():
                if wanted is None or name in wanted:
                    recorder.declare(self._remap.get(name, name), topic.msgtype, topic.qos, schema=topic.schema)

    @property
    def offset_ns(self) -> int:
        """Executor time minus bag log time; on the wall clock it follows steps of the system clock."""
        return self._offset_ns + getattr(self._executor, 'clock_step_ns', 0) - self._steps_ns

    @property
    def start_ns(self) -> int:
        """Executor time of the bag's first message."""
        return self.info.start_ns + self.offset_ns

    @property
    def end_ns(self) -> int:
        """Executor time of the bag's last message."""
        return self.info.end_ns + self.offset_ns

    @property
    def done(self) -> bool:
        """Every message was handed over and the last one delivered (or copied to the recorder)."""
        return self._exhausted and (self._last_log_ns is None or self._delivered)

    @property
    def last_stamp_ns(self) -> int | None:
        """Executor time of the last message handed over (on today's offset: it follows clock steps)."""
        return None if self._last_log_ns is None else self._last_log_ns + self.offset_ns

    @property
    def injected(self) -> int:
        return self.decoded + self.copied_raw

    def start(self) -> None:
        """Schedule the first pump at the bag's first message (idempotent)."""
        if self._started:
            return
        self._started = True
        self._peek()
        if self._next is None:
            self._exhausted = True
            return
        self._executor.schedule_when(self._next_due, self._pump)

    def _next_due(self) -> int:
        """Executor time of the next message (read under the executor's lock: see ``schedule_when``)."""
        assert self._next is not None
        return self._next.log_time_ns + self.offset_ns

    def _peek(self) -> None:
        if self._next is None and not self._exhausted:
            self._next = next(self._messages, None)
            if self._next is None:
                self._exhausted = True
            else:
                self.read += 1

    def _pump(self) -> None:
        horizon = max(self._executor.now_ns(), self._next.log_time_ns + self.offset_ns if self._next else 0)
        horizon += self._lookahead_ns
        while self._next is not None and self._next.log_time_ns + self.offset_ns <= horizon:
            message, self._next = self._next, None
            self._hand_over(message)
            self._peek()
        if self._next is not None:
            self._executor.schedule_when(self._next_due, self._pump)
        elif self._last_log_ns is not None:
            # once per bag: queued after the last message's events at its stamp (FIFO within a
            # stamp), so it runs after the last delivery or raw copy, which the clock merely
            # reaching that stamp does not guarantee (other events at the stamp may run first)
            self._executor.schedule(self._last_log_ns + self.offset_ns, self._mark_delivered)

    def _mark_delivered(self) -> None:
        self._delivered = True

    def _hand_over(self, message: BagMessage) -> None:
        topic = self._remap.get(message.topic, message.topic)
        stamp = message.log_time_ns + self.offset_ns
        self._last_log_ns = message.log_time_ns
        if subscriber_count(self._executor, topic):
            try:
                msg = message.decode()
            except VtError as exc:
                self.decode_errors += 1
                _LOG.warning('%s: cannot decode a %s on %s at %d ns, skipped: %s',
                             self.bag, message.msgtype, message.topic, message.log_time_ns, exc)
                return
            if self._recorder is not None:
                self._recorder.note_raw(msg, message.data, message.publish_time_ns + self.offset_ns)
            self._executor.inject(topic, message.msgtype, msg, stamp)
            self.decoded += 1
        elif self._recorder is not None and self._recorder.wants(topic):
            recorder, data, msgtype = self._recorder, message.data, message.msgtype
            published = message.publish_time_ns + self.offset_ns
            self._executor.schedule(stamp, lambda: recorder.write_raw(topic, msgtype, data, stamp, published))
            self.copied_raw += 1
        else:
            self.skipped += 1

    def play(self, timeout_s: float | None = None) -> bool:
        """Start and spin the executor until the bag is played; False if ``timeout_s`` ran out first.

        :param timeout_s: seconds of the executor's clock; default: the bag's duration plus 1 s.
        """
        self.start()
        if timeout_s is None:
            timeout_s = max(self.end_ns - self._executor.now_ns(), 0) / 1e9 + 1.0
        return self._executor.spin_until(lambda: self.done, timeout_s)
