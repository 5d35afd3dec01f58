"""One recording through a fresh overlay engine, message by message: the post-hoc overlay's single definition.

Everything that decides what a post-hoc overlay frame looks like lives here, so that every
consumer draws the same frames: ``vt-overlay replay`` (:class:`vt_overlay.replay.Replayer`
writes them to bags) and the dataset exporter (``vt_dataset.overlay_replay`` feeds them to the
policy's preprocessing). Per message, :meth:`FrameStream.ingest`

* feeds joint states to the engine's tracker (read from their CDR bytes, :mod:`vt_overlay.fast_cdr`);
* feeds samples of the :class:`~vt_overlay.replay_source.TaxelSource` topic as
  :class:`LazyTaxels` (decoded only if a frame is drawn with them) into a
  :data:`TAXEL_BUFFER`-sample :class:`~vt_overlay.sync.TaxelBuffer`; on a raw source the first
  ``baseline_samples`` form the :class:`~vt_overlay.normalize.Normalizer`'s baseline, in order,
  and are never drawn;
* sets a camera's intrinsics from its camera_info whenever the message's bytes change (the
  driver repeats the same calibration with every frame);
* returns camera frames as :class:`PendingFrame`: a raw Image's pixel layout is read from its
  CDR bytes, any other frame is deserialized (its pixels are decoded only if it is drawn); a
  frame that does not deserialize is counted in ``failures`` and never drawn.

:meth:`FrameStream.ready` is the release rule: a frame is drawn, in arrival order, once a taxel
sample later than its stamp plus ``max_taxel_age`` and a sample of every actuated joint at or
after its stamp have arrived, or :data:`LOOKAHEAD_NS` of log time has passed, so memory stays
bounded by that window; :meth:`FrameStream.release` applies it to a message stream.
:meth:`FrameStream.render` draws one variant of a frame (a raw Image by patching the pixel
payload of a copy of its CDR bytes, anything else decoded once per frame and drawn on a copy per
variant); a frame that cannot be drawn goes out unchanged with an ``ERROR`` status.
:meth:`FrameStream.tac_view` is the Tac-View image, rendered at the rig's first camera's frames.
"""

from __future__ import annotations

import collections
import dataclasses
from collections.abc import Iterable, Iterator
from typing import Any

import cv2
import numpy as np

from vt_msgs_py.bag import BagMessage
from vt_msgs_py.convert import TaxelFrame, camera_info_to_intrinsics
from vt_msgs_py.errors import VtError
from vt_msgs_py.typestore import serialize
from vt_overlay.fast_cdr import header_stamp_ns, recorded_joints, recorded_taxels
from vt_overlay.image_io import Frame, RawImageCdr, decode_frame, encode_frame, image_message
from vt_overlay.kinematics import RobotModel
from vt_overlay.normalize import Normalizer
from vt_overlay.overlay_engine import FrameStatus, OverlayEngine
from vt_overlay.renderers.tac_view import TacView
from vt_overlay.replay_source import TaxelSource
from vt_overlay.rig import CameraConfig, Rig
from vt_overlay.sync import TaxelBuffer

#: a frame waits at most this much log time for the samples after it.
LOOKAHEAD_NS = 500_000_000
#: taxel samples the engine keeps (5 s at 100 Hz: far more than the lookahead).
TAXEL_BUFFER = 512
#: JPEG quality of re-encoded compressed frames (the overlay node's default too).
JPEG_QUALITY = 95
TAC_VIEW_TOPIC = '/vt/tac_view'
#: a CDR message with a Header first: 4 bytes encapsulation, then stamp sec (int32) and nanosec (uint32)
_CDR_STAMP, _CDR_AFTER_STAMP = 4, 12


class LazyTaxels:
    """A TaxelArray from the recording, decoded only if a frame is drawn with it.

    Taxels arrive at 50-100 Hz and cameras at 15-30 Hz, so most samples are never the nearest one
    to a frame; their stamp is read straight from the CDR header (bytes 4-12) and the rest waits.

    :raises ConversionError: fewer than 12 bytes; on first use of a field, when the message is malformed.
    """

    __slots__ = ('_frame', '_msg', '_normalizer', 'stamp_ns')

    def __init__(self, msg: BagMessage, normalizer: Normalizer | None) -> None:
        self.stamp_ns = header_stamp_ns(msg.data, 'TaxelArray')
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


class PendingFrame:
    """One camera frame of the recording, waiting to be drawn; decoded at most once, and only if asked.

    :ivar msg: the recorded message; :ivar camera: its rig camera.
    :ivar ordinal: k for the k-th message on the camera's topic (counting unusable ones).
    :ivar stamp_ns: its header stamp.
    :ivar cdr: the pixel layout of a raw little-endian Image (drawn in a copy of its bytes), else ``None``.
    """

    __slots__ = ('_decoded', '_frame', 'camera', 'cdr', 'msg', 'ordinal', 'stamp_ns')

    def __init__(self, msg: BagMessage, camera: CameraConfig, ordinal: int, stamp_ns: int,
                 cdr: RawImageCdr | None = None, decoded: Any = None) -> None:
        self.msg, self.camera, self.ordinal, self.stamp_ns, self.cdr = msg, camera, ordinal, stamp_ns, cdr
        self._decoded = decoded
        self._frame: Frame | None = None

    def decoded(self) -> Any:
        """The input message, deserialized (once).

        :raises VtError: the bytes are not a message of its type.
        """
        if self._decoded is None:
            self._decoded = self.msg.decode()
        return self._decoded

    def frame(self) -> Frame:
        """The input's pixels as vt_overlay decodes them (once; never drawn on: copy before drawing).

        :raises ConversionError: bad encoding, size or payload.
        """
        if self._frame is None:
            self._frame = decode_frame(self.decoded(), self.camera.compressed)
        return self._frame

    def input_pixels(self) -> tuple[np.ndarray, str]:
        """The undrawn pixels (read-only for a raw Image: a view of the recorded bytes) and their encoding."""
        if self.cdr is not None:
            return self.cdr.pixels(self.msg.data), self.cdr.encoding
        frame = self.frame()
        return frame.pixels, frame.encoding

    def size(self) -> tuple[int, int]:
        """Width and height, pixels."""
        if self.cdr is not None:
            return self.cdr.width, self.cdr.height
        pixels = self.frame().pixels
        return int(pixels.shape[1]), int(pixels.shape[0])


@dataclasses.dataclass
class RenderedFrame:
    """One variant of one frame, drawn (or, where nothing was drawn, the input).

    :param pixels: the drawn pixels in ``encoding``; the input's where nothing was drawn; ``None``
        when the frame could not even be decoded (``failed``).
    :param data: the overlay message's CDR bytes, when :meth:`FrameStream.render` was asked to
        encode: the input's own where nothing was drawn.
    :param failed: drawing raised (counted as a failure by replay); ``status`` says why.
    """

    frame: PendingFrame
    status: FrameStatus
    pixels: np.ndarray | None
    encoding: str
    data: bytes | bytearray | None = None
    failed: bool = False
    jpeg_quality: int = JPEG_QUALITY

    def message(self) -> Any:
        """The overlay message replay writes and the overlay node publishes for this variant.

        The input message where nothing was drawn; a drawn raw Image keeps the input's encoding
        and header; a drawn CompressedImage is re-encoded in the input's codec.
        """
        frame = self.frame
        if not self.status.drawn:
            return frame.decoded()
        assert self.pixels is not None  # drawn
        if frame.cdr is not None:
            return image_message(self.pixels, self.encoding, frame.stamp_ns, frame.cdr.frame_id)
        return encode_frame(dataclasses.replace(frame.frame(), pixels=self.pixels), self.jpeg_quality)


def tac_view_message(pixels: np.ndarray, stamp_ns: int) -> Any:
    """The ``/vt/tac_view`` Image of a Tac-View rendering (rgb8, the camera frame's stamp, no frame id)."""
    return image_message(pixels, 'rgb8', stamp_ns, '')


class FrameStream:
    """A fresh overlay engine fed one recording message by message (see the module docstring).

    :param rig: the loaded rig file; :param robot: its kinematic model.
    :param source: the recording's taxel source (:func:`vt_overlay.replay_source.taxel_source`).
    :param tac_view: also render the Tac-View image for the rig's first camera.
    :param jpeg_quality: of re-encoded compressed frames.
    """

    def __init__(self, rig: Rig, robot: RobotModel, source: TaxelSource, tac_view: bool = False,
                 jpeg_quality: int = JPEG_QUALITY) -> None:
        self.rig = rig
        self.engine = OverlayEngine(rig, robot)
        self.engine.taxels = TaxelBuffer(TAXEL_BUFFER, rig.sensor.taxel_topic)
        self.source = source
        self.jpeg_quality = jpeg_quality
        self.cameras = {cam.image_topic: cam for cam in rig.cameras}
        self.infos = {cam.info_topic: cam for cam in rig.cameras if cam.info_topic}
        self.normalizer = source.normalizer()
        pads = rig.sensor.pads
        self._tac_view = (TacView(rig.sensor.positions, [p.name for p in pads], [p.color for p in pads])
                          if tac_view else None)
        #: messages the engine could not use, by ``'<topic>: <error>'``
        self.failures: collections.Counter[str] = collections.Counter()
        #: most messages :meth:`release` held at once waiting for a frame's later samples
        self.max_pending = 0
        self._latest_taxel = -1
        self._last_info: dict[str, bytes] = {}
        self._ordinals: dict[str, int] = collections.defaultdict(int)

    def ingest(self, msg: BagMessage) -> PendingFrame | None:
        """Feed one message to the engine; a camera frame comes back for drawing, anything else ``None``.

        A message the engine cannot use is counted in :attr:`failures` (a camera frame among them
        is never drawn).
        """
        topic = msg.topic
        try:
            camera = self.cameras.get(topic)
            if camera is not None:
                ordinal = self._ordinals[topic]
                self._ordinals[topic] = ordinal + 1
                cdr = None if camera.compressed else RawImageCdr.parse(msg.data)
                if cdr is not None:
                    return PendingFrame(msg, camera, ordinal, cdr.stamp_ns, cdr)
                decoded = msg.decode()  # cheap without the pixels; a message that does not decode is never drawn
                stamp = decoded.header.stamp
                return PendingFrame(msg, camera, ordinal, stamp.sec * 1_000_000_000 + stamp.nanosec, decoded=decoded)
            if topic == self.rig.robot.joint_state_topic:
                joints = recorded_joints(msg)
                self.engine.joints.update(joints.names, joints.positions.tolist(), joints.stamp_ns)
            elif topic == self.source.topic:
                if self.normalizer is not None and self.normalizer.baseline is None:
                    self.normalizer(recorded_taxels(msg))  # baseline samples: in order, never drawn
                else:
                    frame = LazyTaxels(msg, self.normalizer)
                    self.engine.add_taxels(frame)  # type: ignore[arg-type]
                    self._latest_taxel = max(self._latest_taxel, frame.stamp_ns)
            elif topic in self.infos:
                # Cameras repeat their CameraInfo with every frame, stamped anew: bytes 4-12 are the
                # stamp, the 4 before it the byte order, everything after it (frame, size, model,
                # D, K, R, P, binning, ROI) the calibration; only a changed one is decoded (120 us a
                # frame otherwise)
                calibration = bytes(msg.data[:_CDR_STAMP]) + bytes(msg.data[_CDR_AFTER_STAMP:])
                if self._last_info.get(topic) != calibration:
                    self.engine.set_intrinsics(self.infos[topic].name, camera_info_to_intrinsics(msg.decode()))
                    self._last_info[topic] = calibration
        except VtError as exc:
            self.failures[f'{topic}: {exc}'] += 1
        return None

    def ready(self, frame: PendingFrame, now_ns: int) -> bool:
        """Whether ``frame`` can be drawn now that the stream has reached log time ``now_ns``."""
        if now_ns - frame.msg.log_time_ns > LOOKAHEAD_NS:
            return True
        if self.source.topic is not None and self._latest_taxel <= frame.stamp_ns + self.engine.settings.max_taxel_age_ns:
            return False
        robot = self.engine.robot
        assert robot is not None
        latest = self.engine.joints.latest_ns
        return all((latest(j) or -1) >= frame.stamp_ns for j in robot.actuated)

    def release(self, messages: Iterable[BagMessage]) -> Iterator[tuple[BagMessage, PendingFrame | None]]:
        """Every message, in arrival order, as soon as the frames before it (and itself) are :meth:`ready`.

        Each comes with its :class:`PendingFrame` (``None``: not a usable camera frame). Draw a
        frame before asking for the next item: the engine then holds exactly the samples the
        release rule waited for (later messages are ingested only when the loop moves on).
        """
        pending: collections.deque[tuple[BagMessage, PendingFrame | None]] = collections.deque()
        for msg in messages:
            pending.append((msg, self.ingest(msg)))
            self.max_pending = max(self.max_pending, len(pending))
            while pending:
                head = pending[0][1]
                if head is not None and not self.ready(head, msg.log_time_ns):
                    break
                yield pending.popleft()
        while pending:
            yield pending.popleft()

    def render(self, frame: PendingFrame, variant: str, into: bytearray | memoryview | None = None,
               encode: bool = False, filled: bool = False) -> RenderedFrame:
        """Draw ``variant`` on a copy of ``frame``; never raises for a frame that cannot be drawn.

        :param into: a reused buffer of ``len(frame.msg.data)`` bytes for a raw Image (the result's
            pixels and data live in it until it is reused); ``None``: a fresh one.
        :param encode: also produce the overlay message's CDR bytes (``RenderedFrame.data``).
        :param filled: ``into`` holds the input's bytes already (a bag chunk's copy of the frame,
            :meth:`~vt_msgs_py.bag.BagWriter.write_raw_in_place`); it holds them again when the
            drawing fails.
        """
        msg = frame.msg
        buffer: bytearray | memoryview | None = None
        try:
            if frame.cdr is not None:  # raw Image: patch the pixel payload of a copy of the input bytes
                if into is None:
                    buffer = bytearray(msg.data)
                else:
                    buffer = into
                    if not filled:
                        buffer[:] = msg.data
                pixels, encoding = frame.cdr.pixels(buffer), frame.cdr.encoding
            else:
                decoded = frame.frame()
                pixels, encoding = np.array(decoded.pixels, copy=True), decoded.encoding
            status = self.engine.render(frame.camera.name, pixels, encoding, frame.stamp_ns, variant)
            if not status.drawn:
                pixels, encoding = frame.input_pixels()
                return RenderedFrame(frame, status, pixels, encoding, msg.data if encode else None,
                                     jpeg_quality=self.jpeg_quality)
            rendered = RenderedFrame(frame, status, pixels, encoding, jpeg_quality=self.jpeg_quality)
            if encode:  # a raw Image's overlay is the patched copy itself
                rendered.data = buffer if buffer is not None else serialize(rendered.message())
            return rendered
        except (VtError, cv2.error) as exc:  # the input goes out unchanged
            status = FrameStatus(False, level='ERROR', reason=str(exc))
            if buffer is not None:  # drawn halfway, perhaps
                buffer[:] = msg.data
        try:
            pixels, encoding = frame.input_pixels()
        except (VtError, cv2.error):
            pixels, encoding = None, ''  # not even decodable
        return RenderedFrame(frame, status, pixels, encoding, msg.data if encode else None, True, self.jpeg_quality)

    def tac_view(self, frame: PendingFrame) -> np.ndarray | None:
        """The rgb8 Tac-View image at ``frame``'s stamp (``None``: not asked for, or not the rig's first camera)."""
        if self._tac_view is None or frame.camera is not self.rig.cameras[0]:
            return None
        readings, _ = self.engine.readings_at(frame.stamp_ns)
        return self._tac_view.render(readings).copy()
