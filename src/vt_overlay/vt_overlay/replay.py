"""Post-hoc overlays: recordings in, the same recordings plus overlay topics out, for every variant.

One input is read once, streaming in log-time order, and written to one rosbag2 folder per
requested variant: every input message is copied through unchanged (``write_raw``), and after
each camera frame its overlay (the rig camera's ``overlay_topic``, same type and encoding) is
inserted at the frame's log time, plus ``/vt/tac_view`` when the rig asks for it. A frame is
rendered once the stream has moved past it far enough to hold its nearest taxel sample and the
joint samples after it (or 0.5 s of log time), so memory stays bounded by that window. Raw-only
recordings are normalized on the way (:mod:`vt_overlay.normalize`). Several inputs run in
parallel processes (:func:`run_replay`).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vt_msgs_py.bag import BagMessage, BagWriter, bag_info, open_bag
from vt_msgs_py.convert import TaxelFrame, camera_info_to_intrinsics
from vt_msgs_py.errors import BagError, ConfigError, VtError
from vt_msgs_py.typestore import serialize
from vt_overlay.fast_cdr import recorded_joints, recorded_taxels
from vt_overlay.image_io import RawImageCdr, decode_frame, encode_frame, image_message
from vt_overlay.kinematics import RobotModel
from vt_overlay.normalize import Normalizer, load_scale
from vt_overlay.overlay_engine import FrameStatus, OverlayEngine
from vt_overlay.preview import Preview, PreviewPicker, crop_box, make_preview, to_rgb
from vt_overlay.renderers.tac_view import TacView
from vt_overlay.rig import CameraConfig, load_rig
from vt_overlay.sync import TaxelBuffer

_log = logging.getLogger(__name__)
#: a frame waits at most this much log time for the samples after it.
LOOKAHEAD_NS = 500_000_000
TAC_VIEW_TOPIC = '/vt/tac_view'


@dataclasses.dataclass(frozen=True)
class ReplayJob:
    """One input and where each variant of it goes."""

    input: Path
    outputs: dict[str, Path]  # variant -> output folder
    rig: Path
    scale: Path | None = None
    baseline_samples: int = 0
    preview_frames: int = 0  # sample frames of the first camera kept for the contact sheet
    jpeg_quality: int = 95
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
    #: variant -> sample frames of the first camera (full view and zoom, :mod:`vt_overlay.preview`)
    previews: dict[str, list[Preview]] = dataclasses.field(default_factory=dict)
    #: log time of the input's first message (the contact sheet writes times since then)
    start_ns: int = 0
    #: most messages held at once waiting for a frame's later samples (streaming: stays small)
    max_pending: int = 0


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


class LazyTaxels:
    """A TaxelArray from the recording, decoded only if a frame is drawn with it.

    Taxels arrive at 50-100 Hz and cameras at 15-30 Hz, so most samples are never the nearest one
    to a frame; their stamp is read straight from the CDR header (bytes 4-12) and the rest waits.

    :raises ConversionError: on first use of a field, when the message is malformed.
    """

    __slots__ = ('_frame', '_msg', '_normalizer', 'stamp_ns')

    def __init__(self, msg: BagMessage, normalizer: Normalizer | None) -> None:
        sec, nsec = struct.unpack_from('<iI', msg.data, 4) if msg.data[1] == 1 else struct.unpack_from('>iI', msg.data, 4)
        self.stamp_ns = sec * 1_000_000_000 + nsec
        self._msg, self._normalizer, self._frame = msg, normalizer, None

    def _get(self) -> TaxelFrame:
        if self._frame is None:
            frame = recorded_taxels(self._msg)
            if self._normalizer is not None:
                frame = self._normalizer(frame)
            self._frame = frame
        return self._frame

    pads = property(lambda self: self._get().pads)
    readings = property(lambda self: self._get().readings)
    normalized = property(lambda self: self._get().normalized)
    taxels_per_pad = property(lambda self: self._get().taxels_per_pad)
    frame_ids = property(lambda self: self._get().frame_ids)


class _Pending:
    __slots__ = ('camera', 'cdr', 'frame_msg', 'msg', 'stamp_ns')

    def __init__(self, msg: BagMessage, camera: CameraConfig | None = None, stamp_ns: int = 0,
                 cdr: RawImageCdr | None = None, frame_msg: Any = None) -> None:
        self.msg, self.camera, self.stamp_ns, self.cdr, self.frame_msg = msg, camera, stamp_ns, cdr, frame_msg


class Replayer:
    """Replays one input into one output folder per variant (see the module docstring)."""

    def __init__(self, job: ReplayJob, progress: Callable[[int], None] | None = None) -> None:
        self.job = job
        self.progress = progress
        self.rig = load_rig(job.rig)
        if self.rig.robot.urdf is None:
            raise ConfigError(self.rig.source.name, 'robot.urdf', 'replay needs a URDF file (robot_description is a live topic)')
        self.engine = OverlayEngine(self.rig, RobotModel.from_file(self.rig.robot.urdf))
        self.engine.taxels = TaxelBuffer(512, self.rig.sensor.taxel_topic)
        self.info = bag_info(job.input)
        self.stats = ReplayStats(str(job.input))
        self.cameras = {cam.image_topic: cam for cam in self.rig.cameras}
        self.infos = {cam.info_topic: cam for cam in self.rig.cameras if cam.info_topic}
        self.taxel_topic, self.normalizer = self._taxel_source()
        pads = self.rig.sensor.pads
        self.tac_view = (TacView(self.rig.sensor.positions, [p.name for p in pads], [p.color for p in pads])
                         if self.rig.overlay.tac_view else None)
        first = self.rig.cameras[0]
        count = self.info.topics[first.image_topic].count if first.image_topic in self.info.topics else 0
        self.picker = PreviewPicker(job.preview_frames, count) if job.preview_frames and count else None
        self.stats.start_ns = self.info.start_ns
        self._first_frames = 0
        self._latest_taxel = -1
        self._last_info: dict[str, bytes] = {}
        self._buffers: dict[int, bytearray] = {}

    def _taxel_source(self) -> tuple[str | None, Normalizer | None]:
        topic = self.rig.sensor.taxel_topic
        topics = self.info.topics
        if topic in topics and not self.job.scale:
            return topic, None
        raw = topic if topic.endswith('/raw') else f'{topic}/raw'
        if raw not in topics:
            if topic in topics:
                return topic, None
            _log.warning('%s: no %s or %s: frames get position markers only', self.job.input, topic, raw)
            return None, None
        scale_file = self.job.scale or self.rig.sensor.scale_file
        if scale_file is None:
            raise ConfigError(str(self.job.input), raw, f'the recording has only raw taxels: give --scale FILE '
                              f'or sensor.scale_file in {self.rig.source.name}')
        names = [p.name for p in self.rig.sensor.pads]
        scale = load_scale(scale_file, names, self.rig.sensor.taxels_per_pad)
        return raw, Normalizer(scale, names, self.job.baseline_samples)

    # --- streaming ------------------------------------------------------------------------------
    def run(self) -> ReplayStats:
        chunk = self.job.chunk_size or self._chunk_size()
        writers = {v: BagWriter(folder, compression=self.job.compression, chunk_size=chunk)
                   for v, folder in self.job.outputs.items()}
        try:
            for writer in writers.values():
                self._declare(writer)
            pending: collections.deque[_Pending] = collections.deque()
            for msg in open_bag(self.job.input):
                pending.append(self._ingest(msg))
                self.stats.max_pending = max(self.stats.max_pending, len(pending))
                self._flush(pending, writers, msg.log_time_ns, final=False)
                self.stats.messages += 1
                if self.progress is not None and self.stats.messages % 64 == 0:
                    self.progress(64)
            self._flush(pending, writers, 0, final=True)
        finally:
            for writer in writers.values():
                writer.finish()
        if self.picker is not None:
            self.stats.previews = self.picker.previews()
        if self.progress is not None:
            self.progress(self.stats.messages % 64)
        return self.stats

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
            writer.add_topic(topic, info.msgtype, info.qos or None)
        for cam in self.rig.cameras:
            if cam.image_topic in self.info.topics:
                writer.add_topic(cam.overlay_topic, cam.msg_type)
        if self.tac_view is not None:
            writer.add_topic(TAC_VIEW_TOPIC, 'sensor_msgs/msg/Image')

    def _ingest(self, msg: BagMessage) -> _Pending:
        """Feed joints, taxels and calibrations to the engine; keep camera frames for rendering."""
        topic = msg.topic
        try:
            camera = self.cameras.get(topic)
            if camera is not None:
                if not camera.compressed:
                    cdr = RawImageCdr.parse(msg.data)
                    if cdr is not None:
                        return _Pending(msg, camera, cdr.stamp_ns, cdr)
                decoded = msg.decode()
                return _Pending(msg, camera, decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec,
                                frame_msg=decoded)
            if topic == self.rig.robot.joint_state_topic:
                joints = recorded_joints(msg)
                self.engine.joints.update(joints.names, joints.positions.tolist(), joints.stamp_ns)
            elif topic == self.taxel_topic:
                if self.normalizer is not None and self.normalizer.baseline is None:
                    self.normalizer(recorded_taxels(msg))  # baseline samples: in order, not published
                else:
                    frame = LazyTaxels(msg, self.normalizer)
                    self.engine.add_taxels(frame)  # type: ignore[arg-type]
                    self._latest_taxel = max(self._latest_taxel, frame.stamp_ns)
            elif topic in self.infos and self._last_info.get(topic) != msg.data:  # repeated with every frame
                self.engine.set_intrinsics(self.infos[topic].name, camera_info_to_intrinsics(msg.decode()))
                self._last_info[topic] = msg.data
        except VtError as exc:
            self.stats.failures += 1
            self.stats.reasons[f'{topic}: {exc}'] += 1
        return _Pending(msg)

    def _ready(self, item: _Pending, now_ns: int) -> bool:
        if now_ns - item.msg.log_time_ns > LOOKAHEAD_NS:
            return True
        if self.taxel_topic is not None and self._latest_taxel <= item.stamp_ns + self.engine.settings.max_taxel_age_ns:
            return False
        robot = self.engine.robot
        assert robot is not None
        latest = self.engine.joints.latest_ns
        return all((latest(j) or -1) >= item.stamp_ns for j in robot.actuated)

    def _flush(self, pending: collections.deque[_Pending], writers: dict[str, BagWriter], now_ns: int, final: bool) -> None:
        while pending:
            item = pending[0]
            if item.camera is not None and not final and not self._ready(item, now_ns):
                return
            pending.popleft()
            msg = item.msg
            for writer in writers.values():
                writer.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)
            if item.camera is not None:
                self._render(item, writers)

    # --- frames ---------------------------------------------------------------------------------
    def _render(self, item: _Pending, writers: dict[str, BagWriter]) -> None:
        cam, msg = item.camera, item.msg
        assert cam is not None
        first = cam is self.rig.cameras[0]
        slot, box = self._preview_slot(item) if first and self.picker is not None else (None, None)
        for variant, writer in writers.items():
            self.stats.frames += 1
            try:
                data, status, pixels = self._render_variant(item, variant)
            except (VtError, cv2.error) as exc:
                data, status, pixels = msg.data, FrameStatus(False, level='ERROR', reason=str(exc)), None
                self.stats.failures += 1
            self._count(status)
            writer.write_raw(cam.overlay_topic, msg.msgtype, data, msg.log_time_ns, msg.publish_time_ns)
            if slot is not None and self.picker is not None:
                self.picker.keep(slot, variant, make_preview(self._rgb(item, pixels), item.stamp_ns, box))
        if first:
            self._first_frames += 1
            if self.tac_view is not None:
                readings, _ = self.engine.readings_at(item.stamp_ns)
                tac = serialize(image_message(self.tac_view.render(readings).copy(), 'rgb8', item.stamp_ns, ''))
                for writer in writers.values():
                    writer.write_raw(TAC_VIEW_TOPIC, 'sensor_msgs/msg/Image', tac, msg.log_time_ns, msg.publish_time_ns)

    def _render_variant(self, item: _Pending, variant: str) -> tuple[bytes | bytearray, FrameStatus, Any]:
        """The overlay message's CDR bytes, what happened, and the drawn pixels (None: unchanged)."""
        cam, msg = item.camera, item.msg
        assert cam is not None
        if item.cdr is not None:  # raw Image: patch the pixel payload of a copy of the input bytes
            buffer = self._buffer(len(msg.data))
            buffer[:] = msg.data  # reused: the writer copies the bytes into its chunk before we draw again
            pixels = item.cdr.pixels(buffer)
            status = self.engine.render(cam.name, pixels, item.cdr.encoding, item.stamp_ns, variant)
            return (buffer, status, pixels) if status.drawn else (msg.data, status, None)
        frame = decode_frame(item.frame_msg, cam.compressed)
        status = self.engine.render(cam.name, frame.pixels, frame.encoding, frame.stamp_ns, variant)
        if not status.drawn:
            return msg.data, status, None
        return serialize(encode_frame(frame, self.job.jpeg_quality)), status, frame

    def _buffer(self, size: int) -> bytearray:
        """A reused bytearray of ``size`` bytes (a fresh 1 MB allocation per frame costs page faults)."""
        buffer = self._buffers.get(size)
        if buffer is None:
            buffer = self._buffers[size] = bytearray(size)
        return buffer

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

    def _preview_slot(self, item: _Pending) -> tuple[int | None, tuple[int, int, int, int] | None]:
        """Whether this first-camera frame becomes a contact-sheet sample, and its zoom box."""
        assert self.picker is not None and item.camera is not None
        readings, _ = self.engine.readings_at(item.stamp_ns)
        contact = 0.0 if readings is None else float(np.linalg.norm(readings.mean(axis=1), axis=-1).max())
        slot = self.picker.offer(self._first_frames, contact if contact > self.rig.overlay.threshold else 0.0)
        if slot is None:
            return None, None
        width, height = (item.cdr.width, item.cdr.height) if item.cdr is not None else self._size(item)
        view, _ = self.engine.frame_view(item.camera.name, width, height, item.stamp_ns)
        return slot, (crop_box(view.uv, view.ok, width, height) if view is not None else None)

    def _size(self, item: _Pending) -> tuple[int, int]:
        frame = decode_frame(item.frame_msg, item.camera.compressed)  # type: ignore[union-attr]
        return int(frame.pixels.shape[1]), int(frame.pixels.shape[0])

    def _rgb(self, item: _Pending, drawn: Any) -> np.ndarray:
        """RGB of a drawn frame (or of the unchanged input)."""
        if drawn is None:
            frame = decode_frame(item.frame_msg if item.frame_msg is not None else item.msg.decode(), item.camera.compressed)
            pixels, encoding = frame.pixels, frame.encoding
        elif isinstance(drawn, np.ndarray):
            pixels, encoding = drawn, item.cdr.encoding
        else:
            pixels, encoding = drawn.pixels, drawn.encoding
        return to_rgb(pixels, encoding)


def replay_job(job: ReplayJob, progress: Callable[[int], None] | None = None) -> ReplayStats:
    """Run one job (in this process)."""
    for folder in job.outputs.values():
        if folder.exists() and any(folder.iterdir()):
            raise BagError(f'{folder}: exists and is not empty; replay writes new folders only')
    return Replayer(job, progress).run()
