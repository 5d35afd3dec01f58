"""Demonstration recording as a ROS node: raw streams of the live graph, one rosbag2 folder per episode.

On the robot the cameras and the arm are driven by ROS nodes this process does not own
(realsense2_camera, xarm_ros2), so the in-process recorder of ``vt-dataset record`` cannot tap
them. This node records what a ROS graph carries, the way ``ros2 bag record`` does: it discovers
topics (``get_topic_names_and_types`` every ``discovery_period_s``), subscribes to every raw
stream with ``raw=True`` and writes the serialized CDR unchanged, so nothing is decoded on the
image path. Raw streams are the types of :data:`vt_dataset.recorder.RAW_TYPES` (images,
compressed images, camera_info, joint states, taxel arrays) minus overlay outputs and minus
*normalized* taxel topics (told apart by the first message's ``normalized`` flag: normalized
readings are derived, the paper records raw flux once), minus image_transport's encodings
(``<image>/compressed``, ...) of a raw Image topic recorded anyway: subscribing would make the
camera driver encode every frame for nothing. A topic whose type the bag cannot describe (its
message package is not installed) is refused at discovery with one warning. The ``topics``
parameter replaces the filter with an explicit list.

Episodes open and close through ``std_srvs/Trigger`` services ``~/start`` and ``~/stop`` (and
``~/toggle``, e.g. bound to a foot pedal); each episode is ``<output_dir>/episode_NNNN``
(numbering continues after the folders already there) with ``task``, ``operator`` and
``started_ns`` in its metadata's ``custom_data``; ``task`` and ``operator`` may change between
episodes (``ros2 param set``). Compression and disk writes run on a writer thread
(:class:`~vt_msgs_py.bag.BackgroundBagWriter`), so the callbacks never wait for the disk; a chunk
is closed at least every ``flush_period_s``, so a crash loses about that much plus whatever the
writer had not caught up with (``writer_backlog_bytes`` on ``/diagnostics``, normally none).
Shutting the node down (Ctrl-C) finishes the open episode. Recording state, per-topic counts,
drops and the backlog go out on ``/diagnostics``.

Each subscription's QoS follows the publishers found with the topic, as ``ros2 bag record`` does
(:func:`recording_qos`): reliable when every publisher is reliable (a frame lost on a congested
link is retransmitted), else best effort, which matches every publisher; transient-local when
every publisher is; keep-last 100. The offered profiles go into each episode's ``metadata.yaml``,
so ``ros2 bag play`` republishes with them. A publisher that appears later with other QoS is not
re-matched (rosbag2 does not either).

    ros2 run vt_dataset episode_recorder --ros-args -p output_dir:=demos/cube -p task:="pick up the cube"
    ros2 service call /vt_dataset_recorder/start std_srvs/srv/Trigger
    ros2 service call /vt_dataset_recorder/stop std_srvs/srv/Trigger
"""

from __future__ import annotations

import dataclasses
import threading
from pathlib import Path
from typing import Any

from vt_dataset.recorder import DERIVED_TOPICS, RAW_TYPES, TAXELS, next_episode_index
from vt_msgs_py.bag import BagWriter
from vt_msgs_py.bag.background import BackgroundBagWriter
from vt_msgs_py.errors import VtError
from vt_msgs_py.typestore import deserialize
from vt_runtime.context import Durability, NodeContext, Parameter, QoS, Reliability, SetParametersResult
from vt_runtime.diagnostics import DiagnosticsPublisher
from vt_runtime.log_throttle import KeyedThrottle
from vt_runtime.params import declare_params, param
from vt_runtime.recorder import to_bag_qos

NODE_NAME = 'vt_dataset_recorder'
#: image_transport's encodings of an Image topic (``<image>/compressed``, ...)
TRANSPORT_SUFFIXES = frozenset({'compressed', 'compressedDepth', 'theora', 'zstd'})
#: keep-last depth of the recording subscriptions: a second of 30 Hz images plus margin
RECORDING_DEPTH = 100


def recording_qos(offered: list[QoS]) -> QoS:
    """What ``ros2 bag record`` requests: reliable only if every publisher offers it, transient-local
    only if every publisher does (so a latched topic's last messages arrive), else what matches all."""
    reliable = bool(offered) and all(q.reliability is Reliability.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability is Durability.TRANSIENT_LOCAL for q in offered)
    return QoS(Reliability.RELIABLE if reliable else Reliability.BEST_EFFORT,
               Durability.TRANSIENT_LOCAL if latched else Durability.VOLATILE, RECORDING_DEPTH)


@dataclasses.dataclass(frozen=True)
class Params:
    output_dir: str = param('demos', 'folder that receives episode_NNNN rosbag2 folders', read_only=True)
    task: str = param('', "the task demonstrated (custom_data 'task', the episode's prompt); required to start")
    operator: str = param('', "who demonstrates (custom_data 'operator')")
    topics: list[str] = param([], 'record exactly these topics; empty: every raw stream discovered', read_only=True)
    discovery_period_s: float = param(1.0, 'how often to look for new topics, seconds', range=(0.1, 60.0),
                                      read_only=True)
    flush_period_s: float = param(1.0, 'close the open chunk at least this often: the most a crash loses, seconds',
                                  range=(0.1, 60.0), read_only=True)


class EpisodeRecorderNode:
    """Subscribes raw to the graph's raw streams and writes the open episode (module docstring)."""

    def __init__(self, ctx: NodeContext) -> None:
        self.ctx = ctx
        self.params = declare_params(ctx, Params)
        self._log = ctx.get_logger()
        self._throttle = KeyedThrottle(ctx.now_ns)  # per topic: every topic's callback is one call site
        self.output_dir = Path(self.params.output_dir)
        self._task, self._operator = self.params.task, self.params.operator
        ctx.add_on_set_parameters_callback(self._on_set)
        self._explicit = frozenset(ctx.resolve_topic_name(t) for t in self.params.topics) or None
        self._lock = threading.Lock()  # a service and a subscription may run on different threads
        self._bag: BackgroundBagWriter | None = None
        self._types: dict[str, str] = {}
        self._refused: set[str] = set()
        #: the QoS the publishers offered when the topic was found, stored in each episode's metadata
        self._offered: dict[str, tuple[Any, ...]] = {}
        self._subscriptions: list[Any] = []
        self._normalized: dict[str, bool] = {}
        self.episode_counts: dict[str, int] = {}
        self.episodes: list[Path] = []
        self.write_errors = 0
        #: messages lost to a full writer queue or a failing disk, all episodes
        self.dropped = 0
        for name in ('~/start', '~/stop', '~/toggle'):
            ctx.create_service('std_srvs/srv/Trigger', name, self._trigger(name[2:]))
        self._diagnostics = DiagnosticsPublisher(ctx, 'episode_recorder')
        self.discover()
        ctx.create_timer(self.params.discovery_period_s, self.discover)
        ctx.create_timer(self.params.flush_period_s, self._flush)
        self._report()

    # --- discovery -----------------------------------------------------------------------------
    def wants(self, topic: str, msg_type: str) -> bool:
        """Is ``topic`` part of the raw record (before its first message says whether it is normalized)?"""
        if self._explicit is not None:
            return topic in self._explicit
        return msg_type in RAW_TYPES and not DERIVED_TOPICS.search(topic)

    def discover(self) -> None:
        """Subscribe (raw) to every wanted topic that appeared since the last look."""
        graph = dict(self.ctx.get_topic_names_and_types())
        for topic, types in graph.items():
            if topic in self._types or topic in self._refused or not types:
                continue
            if len(types) > 1:
                self._refuse(topic, f'it carries several types {types}')
                continue
            msg_type = types[0]
            if not self.wants(topic, msg_type) or self._transport_copy(topic, graph):
                continue
            offered = self.ctx.publishers_qos(topic)
            try:
                BagWriter.check_recordable(topic, msg_type)  # the bag must be able to describe it
                subscription = self.ctx.create_subscription(
                    msg_type, topic, self._writer_for(topic, msg_type), recording_qos(offered), raw=True)
            except VtError as exc:  # e.g. a message package that is not installed (not sourced)
                self._refuse(topic, str(exc))
                continue
            self._types[topic] = msg_type
            self._offered[topic] = tuple(to_bag_qos(q) for q in offered)
            with self._lock:
                if self._bag is not None:
                    self._bag.add_topic(topic, msg_type, self._offered[topic] or None)
            self._subscriptions.append(subscription)
            self._log.info(f'recording {topic} ({msg_type})')

    def _transport_copy(self, topic: str, graph: dict[str, list[str]]) -> bool:
        """``<image>/compressed`` (and image_transport's other encodings) of a raw Image topic recorded anyway.

        Subscribing would make the camera driver encode every frame for nothing (image_transport
        encodes only for subscribers) and double the disk use; an explicit ``topics`` list still can.
        """
        base, _, suffix = topic.rpartition('/')
        return (self._explicit is None and suffix in TRANSPORT_SUFFIXES
                and graph.get(base) == ['sensor_msgs/msg/Image'] and self.wants(base, 'sensor_msgs/msg/Image'))

    def _refuse(self, topic: str, reason: str) -> None:
        self._refused.add(topic)
        self._log.warning(f'{topic} is not recorded: {reason}')

    @property
    def topics(self) -> dict[str, str]:
        """Topic -> type of everything subscribed for recording."""
        return dict(self._types)

    def _writer_for(self, topic: str, msg_type: str) -> Any:
        def on_message(data: bytes) -> None:
            if msg_type == TAXELS and self._explicit is None and not self._raw_taxels(topic, data):
                return
            with self._lock:
                if self._bag is None:
                    return
                try:
                    if not self._bag.write_raw(topic, msg_type, data, self.ctx.now_ns()):
                        return  # the writer is behind (a full queue): dropped, counted by the writer
                except VtError as exc:  # one bad message must not end the episode
                    self.write_errors += 1
                    if self._throttle.due(('write', topic), 5.0):  # per topic: the closures share one call site
                        self._log.error(f'{topic}: not recorded: {exc}')
                    return
                self.episode_counts[topic] = self.episode_counts.get(topic, 0) + 1
        return on_message

    def _raw_taxels(self, topic: str, data: bytes) -> bool:
        """A TaxelArray topic is recorded only if it carries raw readings (told by its first message)."""
        known = self._normalized.get(topic)
        if known is None:
            try:
                known = bool(deserialize(data, TAXELS).normalized)
            except VtError as exc:
                if self._throttle.due(('decode', topic), 5.0):
                    self._log.warning(f'{topic}: undecodable TaxelArray, not recorded: {exc}')
                return False
            self._normalized[topic] = known
            if known:
                self._log.info(f'{topic} carries normalized readings (derived): not recorded')
        return not known

    # --- episodes ------------------------------------------------------------------------------
    @property
    def recording(self) -> Path | None:
        """The open episode's folder, if one is open."""
        bag = self._bag
        return bag.folder if bag is not None else None

    def start(self) -> tuple[bool, str]:
        with self._lock:
            if self._bag is not None:
                return False, f'already recording {self._bag.folder}'
            if not self._task.strip():
                return False, 'no task set: ros2 param set <node> task "pick up the cube"'
            folder = self.output_dir / f'episode_{next_episode_index(self.output_dir):04d}'
            custom = {'task': self._task, 'operator': self._operator, 'started_ns': str(self.ctx.now_ns()),
                      'recorded_by': f'vt_dataset {self.ctx.name}'}
            try:
                writer = BagWriter(folder, custom_data=custom)
                writer.open()
            except VtError as exc:
                return False, str(exc)
            bag = BackgroundBagWriter(writer)  # compression and disk writes off the callback thread
            for topic, msg_type in self._types.items():  # as rosbag2: every subscribed topic, its offered QoS
                bag.add_topic(topic, msg_type, self._offered.get(topic) or None)
            self._bag, self.episode_counts = bag, {}
        self._log.info(f'recording {folder} (task {self._task!r})')
        self._report()
        return True, str(folder)

    def stop(self) -> tuple[bool, str]:
        with self._lock:
            if self._bag is None:
                return False, 'not recording'
            bag, self._bag = self._bag, None
            try:
                bag.finish()
                problem = ''
            except (VtError, OSError) as exc:  # the folder keeps what reached the disk
                problem = f'; ended with an error: {exc}'
            self.episodes.append(bag.folder)
            self.dropped += bag.dropped
        summary = (f'{bag.folder}: {bag.message_count} messages on {len(self.episode_counts)} topics'
                   + (f', {bag.dropped} dropped' if bag.dropped else '') + problem)
        if problem or bag.dropped:  # two call sites: rclpy refuses a second severity at one (ValueError)
            self._log.error(summary)
        else:
            self._log.info(summary)
        self._report()
        return True, summary

    def _trigger(self, action: str) -> Any:
        def callback(request: Any, response: Any) -> Any:
            if action == 'toggle':
                ok, message = self.stop() if self._bag is not None else self.start()
            else:
                ok, message = self.start() if action == 'start' else self.stop()
            response.success, response.message = ok, message
            return response
        return callback

    def _flush(self) -> None:
        with self._lock:
            if self._bag is not None:
                self._bag.flush()
        self._report()

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == 'task':
                self._task = str(parameter.value)
            elif parameter.name == 'operator':
                self._operator = str(parameter.value)
        return SetParametersResult(True)

    def _report(self) -> None:
        folder = self.recording
        bag = self._bag
        values: dict[str, Any] = {'episodes': len(self.episodes), 'topics': len(self._types),
                                  'write_errors': self.write_errors,
                                  'dropped': self.dropped + (bag.dropped if bag is not None else 0),
                                  'writer_backlog_bytes': bag.queued_bytes if bag is not None else 0}
        values.update({f'messages {topic}': count for topic, count in sorted(self.episode_counts.items())})
        if values['dropped'] or self.write_errors:
            self._diagnostics.update('recording', 'WARN', f"{values['dropped']} message(s) dropped, "
                                     f'{self.write_errors} not recordable' + (f'; recording {folder.name}' if folder else ''),
                                     values)
        elif folder is None:
            self._diagnostics.update('recording', 'OK', f'idle; {len(self._types)} raw topics seen', values)
        elif not self.episode_counts:
            self._diagnostics.update('recording', 'WARN', f'recording {folder.name}: no message yet', values)
        else:
            self._diagnostics.update('recording', 'OK', f'recording {folder.name}', values)

    def shutdown(self) -> None:
        """Finish the open episode: Ctrl-C keeps what was demonstrated."""
        if self._bag is not None:
            self.stop()
        self._diagnostics.cancel()


def main(args: list[str] | None = None) -> int:
    from vt_runtime.ros_adapter import spin_node

    return spin_node(EpisodeRecorderNode, NODE_NAME, args)
