"""Demonstration recording: raw streams of a running graph, one rosbag2 folder per episode.

The paper logs raw streams once (RGB, camera calibration, proprioception, raw magnetic flux,
gripper) and renders every input variant afterwards; so the recorder keeps exactly those and
nothing derived: Image / CompressedImage / CameraInfo / JointState / raw TaxelArray
(``normalized`` false) messages, on every topic except overlay outputs (``*image_overlay*``,
``/vt/tac_view``). An explicit topic list replaces the filter.

Each episode is written by vt_runtime's own :class:`~vt_runtime.recorder.Recorder` (the one
``vt-graph run --record`` uses: an executor tap, bag QoS carried over, CDR bytes of replayed
messages written unchanged, a flush every second on the wall clock), one per episode, restricted
to the raw streams. :class:`EpisodeRecorder` is also the sink a :class:`~vt_runtime.player.Player`
hands the messages nobody in the graph subscribes to, so a replayed raw topic is recorded too.

Episodes start and stop through ``std_srvs/Trigger`` services ``~/start`` and ``~/stop`` of the
recorder's own context (``/vt_dataset_recorder/start`` by default), or through :meth:`toggle`
(the CLI binds it to Enter on a TTY). Each episode is ``<out>/episode_NNNN`` (numbering continues
after existing episodes) with ``task``, ``operator`` and ``started_ns`` in its metadata's
``custom_data``.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rosbags.interfaces import Qos

from vt_msgs_py.bag import TopicSchema
from vt_msgs_py.errors import VtError
from vt_msgs_py.typestore import deserialize
from vt_runtime.recorder import Recorder

_LOG = logging.getLogger('vt.dataset.recorder')
TAXELS = 'vt_msgs/msg/TaxelArray'
RAW_TYPES = frozenset({
    'sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage', 'sensor_msgs/msg/CameraInfo',
    'sensor_msgs/msg/JointState', TAXELS,
})
DERIVED_TOPICS = re.compile(r'(image_overlay|/vt/tac_view)')
_EPISODE = re.compile(r'^episode_(\d{4,})$')


def next_episode_index(folder: Path) -> int:
    """One past the highest ``episode_NNNN`` already in ``folder`` (0 for a new folder)."""
    if not folder.is_dir():
        return 0
    found = [int(m.group(1)) for p in folder.iterdir() if (m := _EPISODE.match(p.name))]
    return max(found) + 1 if found else 0


class _EpisodeBag(Recorder):
    """vt_runtime's recorder, keeping only what the episode recorder wants, with the bag's QoS."""

    def __init__(self, owner: EpisodeRecorder, executor: Any, folder: Path, custom_data: dict[str, str]) -> None:
        self._owner = owner
        super().__init__(executor, folder, custom_data=custom_data)

    def wants(self, topic: str) -> bool:
        return self._owner.wants(topic)

    def declare(self, topic: str, msgtype: str, qos: Iterable[Qos] | None = None, *,
                schema: TopicSchema | None = None) -> bool:
        return super().declare(topic, msgtype, qos or self._owner.qos.get(topic),
                               schema=schema or self._owner.schemas.get(topic))


class EpisodeRecorder:
    """Records the raw streams of an executor's graph, one vt_runtime recording per episode.

    :param out_dir: where ``episode_NNNN`` folders go.
    :param task: the episode's task, stored as ``custom_data['task']`` (its prompt later).
    :param operator: who demonstrated, ``custom_data['operator']``.
    :param topics: record exactly these topics; ``None``: every raw stream (module docstring).
    :param custom_data: more ``custom_data`` for every episode (e.g. the graph file).
    """

    def __init__(self, out_dir: str | Path, task: str, operator: str = '', topics: Iterable[str] | None = None,
                 custom_data: Mapping[str, str] | None = None) -> None:
        if not task.strip():
            raise VtError('a demonstration needs a task (--task "pick up the cube")')
        self.out_dir = Path(out_dir)
        self.task, self.operator = task, operator
        self.topics = frozenset(topics) if topics is not None else None
        self.extra = dict(custom_data or {})
        self.episodes: list[Path] = []
        self.counts: list[int] = []
        #: per episode, messages lost (refused topics, full queue, failing disk) plus recording errors
        self.losses: list[int] = []
        #: topic -> type and offered QoS of topics a player announced (the source bag's)
        self.types: dict[str, str] = {}
        self.qos: dict[str, tuple[Qos, ...]] = {}
        #: topic -> the source bag's schema of a played topic (its copied bytes follow that definition)
        self.schemas: dict[str, TopicSchema] = {}
        self._normalized: dict[str, bool] = {}
        #: messages a player noted (its source bytes and publish time) and not yet delivered: a player
        #: reads ahead, so an episode opening in between still records them as copies of the source
        self._noted: dict[int, tuple[Any, bytes, int | None]] = {}
        self._executor: Any = None
        self._bag: _EpisodeBag | None = None
        self._lock = threading.RLock()

    @property
    def recording(self) -> bool:
        return self._bag is not None

    # --- the filter ------------------------------------------------------------------------------
    def _type(self, topic: str) -> str | None:
        bus = getattr(self._executor, 'bus', None)
        known = getattr(bus, 'types', {}).get(topic) if bus is not None else None
        return known or self.types.get(topic)

    def wants(self, topic: str) -> bool:
        """Is ``topic`` part of the raw record? (Its TaxelArray kind is learned from its first message.)"""
        if self.topics is not None:
            return topic in self.topics
        msg_type = self._type(topic)
        if msg_type not in RAW_TYPES or DERIVED_TOPICS.search(topic):
            return False
        return not (msg_type == TAXELS and self._normalized.get(topic, False))

    def _classify(self, topic: str, msg_type: str, msg: Any, stamp_ns: int) -> None:
        """Executor tap (runs before every episode's): remember whether a TaxelArray topic is normalized."""
        self._noted.pop(id(msg), None)  # delivered: the open episode (if any) has had it
        if msg_type == TAXELS:
            self._normalized[topic] = bool(getattr(msg, 'normalized', False))

    # --- the player's recorder interface (vt_runtime.player.Player) ----------------------------
    def declare(self, topic: str, msgtype: str, qos: Iterable[Qos] | None = None, *,
                schema: TopicSchema | None = None) -> None:
        """A player announces a topic of its bag (type, offered QoS and schema carry into every episode)."""
        self.types[topic] = msgtype
        if qos:
            self.qos[topic] = tuple(qos)
        if schema is not None:
            self.schemas[topic] = schema

    def note_raw(self, msg: Any, data: bytes, publish_time_ns: int | None = None) -> None:
        with self._lock:
            self._noted[id(msg)] = (msg, data, publish_time_ns)
            if self._bag is not None:
                self._bag.note_raw(msg, data, publish_time_ns)

    def write_raw(self, topic: str, msgtype: str, data: bytes, stamp_ns: int,
                  publish_time_ns: int | None = None) -> None:
        """A replayed message nobody in the graph decodes: into the open episode, if it is a raw stream."""
        if msgtype == TAXELS and topic not in self._normalized:
            try:
                self._normalized[topic] = bool(deserialize(data, msgtype).normalized)
            except VtError as exc:
                _LOG.warning('%s: undecodable TaxelArray, not recorded: %s', topic, exc)
                return
        with self._lock:
            if self._bag is not None:
                self._bag.write_raw(topic, msgtype, data, stamp_ns, publish_time_ns)

    # --- episodes --------------------------------------------------------------------------------
    def start(self, now_ns: int) -> tuple[bool, str]:
        """Open a new episode; refused while one is open (or before :meth:`attach`)."""
        with self._lock:
            if self._bag is not None:
                return False, f'already recording {self._bag.folder}'
            if self._executor is None:
                return False, 'not attached to a graph'
            folder = self.out_dir / f'episode_{next_episode_index(self.out_dir):04d}'
            custom = {**self.extra, 'task': self.task, 'operator': self.operator, 'started_ns': str(int(now_ns))}
            self._bag = _EpisodeBag(self, self._executor, folder, custom)
            for msg, data, published in self._noted.values():  # read ahead by a player, not delivered yet
                self._bag.note_raw(msg, data, published)
            _LOG.info('recording %s (task %r)', folder, self.task)
            return True, str(folder)

    def stop(self) -> tuple[bool, str]:
        """Close the open episode; refused when none is open."""
        with self._lock:
            if self._bag is None:
                return False, 'not recording'
            bag, self._bag = self._bag, None
            bag.finish()
            self.episodes.append(bag.folder)
            self.counts.append(bag.message_count)
            lost = bag.dropped + bag.skipped
            self.losses.append(lost + bag.errors)
            if lost or bag.errors:
                _LOG.error('episode %s: %d messages; %d lost, %d recording error(s)', bag.folder,
                           bag.message_count, lost, bag.errors)
                return True, f'{bag.folder}: {bag.message_count} messages; {lost} LOST, {bag.errors} error(s)'
            _LOG.info('episode %s: %d messages', bag.folder, bag.message_count)
            return True, f'{bag.folder}: {bag.message_count} messages'

    def toggle(self, now_ns: int) -> tuple[bool, str]:
        return self.stop() if self.recording else self.start(now_ns)

    def attach(self, executor: Any, name: str = 'vt_dataset_recorder') -> Any:
        """Tap ``executor`` and serve ``~/start`` and ``~/stop`` (std_srvs/Trigger) on a context ``name``."""
        self._executor = executor
        executor.add_tap(self._classify)
        ctx = executor.create_context(name)

        def serve(action: str) -> Any:
            def callback(request: Any, response: Any) -> Any:
                ok, message = self.start(ctx.now_ns()) if action == 'start' else self.stop()
                response.success, response.message = ok, message
                return response
            return callback

        ctx.create_service('std_srvs/srv/Trigger', '~/start', serve('start'))
        ctx.create_service('std_srvs/srv/Trigger', '~/stop', serve('stop'))
        return ctx
