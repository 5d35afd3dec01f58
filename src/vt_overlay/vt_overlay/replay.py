"""Post-hoc overlays: recordings in, the same recordings plus overlay topics out, for every variant.

One input is read once, streaming in log-time order, and written to one rosbag2 folder per
requested variant: every input message is copied through unchanged (``write_raw``), and after
each camera frame its overlay (the rig camera's ``overlay_topic``, same type and encoding) is
inserted at the frame's log time, plus ``/vt/tac_view`` when the rig asks for it. A recording
that already holds overlay topics (the live node's, recorded with everything else) does not get
them copied: every variant's output carries only its own rendering, one per frame, and each such
topic is warned of and counted (``ReplayStats.replaced``). What is drawn,
and when, is :class:`vt_overlay.frame_stream.FrameStream`'s (the taxel source of
:mod:`vt_overlay.replay_source`, the release rule, the rendering; the dataset exporter draws
through the same stream): this module adds the bags, the counts and the contact-sheet samples.
A frame is rendered once the stream has moved past it far enough to hold its nearest taxel
sample and the joint samples after it (or 0.5 s of log time), so memory stays bounded by that
window. Raw-only recordings are normalized on the way (:mod:`vt_overlay.normalize`). Several
inputs run in parallel processes (:func:`vt_overlay.replay_runner.run_replay`).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np

from vt_msgs_py.bag import BagMessage, BagWriter, ReadStats, TopicInfo, bag_info, open_bag
from vt_msgs_py.errors import BagError, ConfigError
from vt_msgs_py.typestore import serialize
from vt_overlay.frame_stream import (
    JPEG_QUALITY,
    TAC_VIEW_TOPIC,
    FrameStream,
    PendingFrame,
    RenderedFrame,
    tac_view_message,
)
from vt_overlay.overlay_engine import FrameStatus
from vt_overlay.preview import Preview, PreviewPicker, crop_box, make_preview, to_rgb
from vt_overlay.replay_source import check_topics, recorded_cameras, robot_model, taxel_source
from vt_overlay.rig import Rig, load_rig

_log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class ReplayJob:
    """One input and where each variant of it goes."""

    input: Path
    outputs: dict[str, Path]  # variant -> output folder
    rig: Path
    scale: Path | None = None
    baseline_samples: int = 0
    preview_frames: int = 0  # sample frames of the first rig camera in the input kept for the contact sheet
    jpeg_quality: int = JPEG_QUALITY
    compression: str = 'zstd'
    #: chunk size of the outputs, bytes; 0: 1.5 x the largest camera frame (at least 1 MiB), so that
    #: a frame and its overlay share a chunk and the compressor stores the overlay as the few bytes
    #: that differ from the frame just before it.
    chunk_size: int = 0


@dataclasses.dataclass
class ReplayStats:
    input: str
    messages: int = 0
    frames: int = 0
    drawn: int = 0
    markers_only: int = 0
    unchanged: int = 0
    failures: int = 0
    reasons: collections.Counter[str] = dataclasses.field(default_factory=collections.Counter)
    #: variant -> sample frames of ``preview_camera`` (full view and zoom, :mod:`vt_overlay.preview`)
    previews: dict[str, list[Preview]] = dataclasses.field(default_factory=dict)
    #: the camera sampled for the contact sheet: the rig's first camera with frames in the input ('' if none)
    preview_camera: str = ''
    #: log time of the input's first message (the contact sheet writes times since then)
    start_ns: int = 0
    #: most messages held at once waiting for a frame's later samples (streaming: stays small)
    max_pending: int = 0
    #: recorded overlay topics left out of the copy (replaced by this replay's rendering) -> messages
    replaced: dict[str, int] = dataclasses.field(default_factory=dict)
    #: corrupt chunks of the input skipped (warned of with their byte range): the output lacks their messages
    skipped_chunks: int = 0


def input_name(path: Path) -> str:
    """``<input name>`` of the output layout: the bag folder's name, or a bare .mcap's stem."""
    return path.stem if path.suffix == '.mcap' else path.name


def output_folders(inputs: list[Path], variants: list[str], output: Path) -> dict[Path, dict[str, Path]]:
    """One input and one variant: OUT itself; otherwise ``OUT/<variant>/<input name>/``."""
    if len(inputs) == 1 and len(variants) == 1:
        return {inputs[0]: {variants[0]: output}}
    names = [input_name(p) for p in inputs]
    if len(set(names)) != len(names):
        raise ConfigError('replay inputs', 'IN', f'two inputs share a name ({names}); outputs would collide')
    return {p: {v: output / v / input_name(p) for v in variants} for p in inputs}


class Replayer:
    """Replays one input into one output folder per variant (see the module docstring)."""

    def __init__(self, job: ReplayJob, progress: Callable[[int], None] | None = None) -> None:
        self.job = job
        self.progress = progress
        self.info = bag_info(job.input)
        self.rig = recorded_cameras(load_rig(job.rig), self.info.topics, str(job.input))
        robot = robot_model(self.rig)
        check_topics(self.rig, self.info.topics, str(job.input))
        self.stats = ReplayStats(str(job.input))
        self.stats.replaced = recorded_overlays(self.rig, self.info.topics, str(job.input))
        #: the topics read and copied (``None``: all of them); decided once, the reader filters
        self._copied = [t for t in self.info.topics if t not in self.stats.replaced] if self.stats.replaced else None
        source = taxel_source(self.rig, self.info.topics, str(job.input), job.scale, job.baseline_samples)
        self.stream = FrameStream(self.rig, robot, source, self.rig.overlay.tac_view, job.jpeg_quality)
        self.engine = self.stream.engine
        topics = self.info.topics
        self._preview_cam = next((c for c in self.rig.cameras if c.image_topic in topics and topics[c.image_topic].count),
                                 None)
        count = topics[self._preview_cam.image_topic].count if self._preview_cam is not None else 0
        self.picker = PreviewPicker(job.preview_frames, count) if job.preview_frames and count else None
        self.stats.preview_camera = self._preview_cam.name if self._preview_cam is not None else ''
        self.stats.start_ns = self.info.start_ns
        self._sampled_frames = 0

    # --- streaming ------------------------------------------------------------------------------
    def run(self) -> ReplayStats:
        chunk = self.job.chunk_size or self._chunk_size()
        writers = {v: BagWriter(folder, compression=self.job.compression, chunk_size=chunk)
                   for v, folder in self.job.outputs.items()}
        try:
            for writer in writers.values():
                self._declare(writer)
            read = ReadStats()
            for msg, frame in self.stream.release(self._counted(open_bag(self.job.input, self._copied, stats=read))):
                for writer in writers.values():
                    writer.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)
                if frame is not None:
                    self._render(frame, writers)
        finally:
            for writer in writers.values():
                writer.finish()
        self.stats.max_pending = self.stream.max_pending
        self.stats.skipped_chunks = read.skipped_chunks
        self.stats.failures += self.stream.failures.total()
        self.stats.reasons.update(self.stream.failures)
        if self.picker is not None:
            self.stats.previews = self.picker.previews()
        if self.progress is not None:  # the rest, and the recorded overlays never read
            self.progress(self.stats.messages % 64 + sum(self.stats.replaced.values()))
        return self.stats

    def _counted(self, messages: Iterable[BagMessage]) -> Iterator[BagMessage]:
        """``messages``, counted, with progress every 64."""
        for msg in messages:
            yield msg
            self.stats.messages += 1
            if self.progress is not None and self.stats.messages % 64 == 0:
                self.progress(64)

    def _chunk_size(self) -> int:
        """1.5 x the first frame of each camera (at least 1 MiB): a frame and its overlay fill one chunk."""
        largest = 0
        for cam in self.rig.cameras:
            if cam.image_topic in self.info.topics:
                first = next(iter(open_bag(self.job.input, cam.image_topic)), None)
                largest = max(largest, len(first.data) if first is not None else 0)
        return max(1 << 20, int(1.5 * largest))

    def _declare(self, writer: BagWriter) -> None:
        for topic, info in self.info.topics.items():
            if topic not in self.stats.replaced:  # copied bytes follow the source's definition: keep its schema
                writer.add_topic(topic, info.msgtype, info.qos or None, schema=info.schema)
        for cam in self.rig.cameras:
            if cam.image_topic in self.info.topics:  # drawn in place on the frame's bytes: the frame's schema
                writer.add_topic(cam.overlay_topic, cam.msg_type, schema=self.info.topics[cam.image_topic].schema)
        if self.rig.overlay.tac_view:
            writer.add_topic(TAC_VIEW_TOPIC, 'sensor_msgs/msg/Image')

    # --- frames ---------------------------------------------------------------------------------
    def _render(self, frame: PendingFrame, writers: dict[str, BagWriter]) -> None:
        cam, msg = frame.camera, frame.msg
        sampled = cam is self._preview_cam and self.picker is not None
        slot, box = self._preview_slot(frame) if sampled else (None, None)
        for variant, writer in writers.items():
            self.stats.frames += 1
            if frame.cdr is not None:  # a raw Image: drawn on the writer's copy of the frame, in its chunk
                with writer.write_raw_in_place(cam.overlay_topic, msg.msgtype, msg.data, msg.log_time_ns,
                                               msg.publish_time_ns) as payload:
                    self._account(self.stream.render(frame, variant, payload, filled=True), variant, slot, box)
            else:
                rendered = self.stream.render(frame, variant, encode=True)
                self._account(rendered, variant, slot, box)
                assert rendered.data is not None  # encode=True
                writer.write_raw(cam.overlay_topic, msg.msgtype, rendered.data, msg.log_time_ns, msg.publish_time_ns)
        if sampled:
            self._sampled_frames += 1
        if cam is self.rig.cameras[0]:
            tac = self.stream.tac_view(frame)
            if tac is not None:
                data = serialize(tac_view_message(tac, frame.stamp_ns))
                for writer in writers.values():
                    writer.write_raw(TAC_VIEW_TOPIC, 'sensor_msgs/msg/Image', data, msg.log_time_ns, msg.publish_time_ns)

    def _account(self, rendered: RenderedFrame, variant: str, slot: int | None,
                 box: tuple[int, int, int, int] | None) -> None:
        """Count a rendered frame, and keep its contact-sheet sample when it is one (a copy: its
        pixels may live in a bag chunk)."""
        self.stats.failures += int(rendered.failed)
        self._count(rendered.status)
        if slot is not None and self.picker is not None and rendered.pixels is not None:
            self.picker.keep(slot, variant, make_preview(self._rgb(rendered), rendered.frame.stamp_ns, box))

    def _count(self, status: FrameStatus) -> None:
        if status.drawn:
            if status.markers_only:
                self.stats.markers_only += 1
            else:
                self.stats.drawn += 1
        else:
            self.stats.unchanged += 1
        if status.reason:
            self.stats.reasons[status.reason.split(':')[0]] += 1

    def _preview_slot(self, frame: PendingFrame) -> tuple[int | None, tuple[int, int, int, int] | None]:
        """Whether this frame of the sampled camera becomes a contact-sheet sample, and its zoom box."""
        assert self.picker is not None
        readings, _ = self.engine.readings_at(frame.stamp_ns)
        contact = 0.0 if readings is None else float(np.linalg.norm(readings.mean(axis=1), axis=-1).max())
        slot = self.picker.offer(self._sampled_frames, contact if contact > self.rig.overlay.threshold else 0.0)
        if slot is None:
            return None, None
        width, height = frame.size()
        view, _ = self.engine.frame_view(frame.camera.name, width, height, frame.stamp_ns)
        return slot, (crop_box(view.uv, view.ok, width, height) if view is not None else None)

    @staticmethod
    def _rgb(rendered: RenderedFrame) -> np.ndarray:
        """RGB of a drawn frame (or of the unchanged input)."""
        assert rendered.pixels is not None
        return to_rgb(rendered.pixels, rendered.encoding)


def recorded_overlays(rig: Rig, topics: Mapping[str, TopicInfo], source: str) -> dict[str, int]:
    """The recording's topics that are this replay's outputs (a camera's ``overlay_topic``, ``/vt/tac_view``).

    They were drawn live, in whatever variant the node ran (``vt-graph run --record`` and the sim
    demo record every topic); copied beside the replayed rendering, each frame would appear twice
    on one topic, in two variants, silently corrupting a variant's training data. They are left
    out, each warned of.

    :return: topic -> recorded message count.
    """
    outputs = {cam.overlay_topic: cam for cam in rig.cameras}
    replaced = {}
    for topic, info in topics.items():
        if topic in outputs or topic == TAC_VIEW_TOPIC:
            cam = outputs.get(topic)
            # the Tac-View is drawn at the first camera's frames
            drawn = (cam or rig.cameras[0]).image_topic in topics and (cam is not None or rig.overlay.tac_view)
            _log.warning('%s: %s: recorded overlay %s (%d messages not copied)', source, topic,
                         'replaced by the replayed variant' if drawn else
                         'dropped: this replay does not draw it (nothing to redraw it from)', info.count)
            replaced[topic] = info.count
    return replaced


def replay_job(job: ReplayJob, progress: Callable[[int], None] | None = None) -> ReplayStats:
    """Run one job (in this process)."""
    for folder in job.outputs.values():
        if folder.exists() and any(folder.iterdir()):
            raise BagError(f'{folder}: exists and is not empty; replay writes new folders only')
    return Replayer(job, progress).run()
