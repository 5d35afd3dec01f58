"""Overlays for the exporter, drawn exactly as ``vt-overlay replay`` draws them, one frame at a time.

The paper renders every input variant post hoc from the raw recording, so a dataset frame must be
the frame ``vt-overlay replay`` would have written for the same recording, rig, ``--scale`` and
``--baseline-samples``. :class:`vt_overlay.replay.Replayer` does its per-message work in private
methods bound to its bag writers (``_taxel_source``, ``_ingest``, ``_ready``, ``_render_variant``),
so this module is the thin adapter the issue allows: it repeats those four steps with
vt_overlay's own public parts and nothing else —

* the taxel source rule of ``Replayer._taxel_source``: the rig's (normalized) ``taxel_topic`` when
  the recording has it and no explicit scale is given, else ``<topic>/raw`` normalized by
  :class:`vt_overlay.normalize.Normalizer` with the scale (``--scale``, else the rig's
  ``scale_file``) and ``baseline_samples`` (the first K raw samples form the baseline and are
  never drawn);
* ingestion: joint states into the engine's tracker, taxel samples as
  :class:`vt_overlay.replay.LazyTaxels` into a 512-sample :class:`~vt_overlay.sync.TaxelBuffer`,
  camera_info whenever its bytes change;
* the release rule of ``Replayer._ready``: a camera frame is drawn, in arrival order, once a taxel
  sample later than its stamp plus ``max_taxel_age`` and a sample of every actuated joint at or
  after its stamp have arrived, or :data:`~vt_overlay.replay.LOOKAHEAD_NS` of log time has passed;
* drawing with :meth:`vt_overlay.overlay_engine.OverlayEngine.render` on the decoded frame, and
  the Tac-View image from :class:`~vt_overlay.renderers.tac_view.TacView` with
  ``engine.readings_at`` of the rig's first camera's frames (as replay and the node publish it).

What vt_overlay would need to expose so that this module shrinks to a call: a public per-message
step on ``Replayer`` (``ingest(msg) -> pending frame | None``, ``ready(frame, now_ns) -> bool``,
``render(frame, variant) -> (pixels, encoding, FrameStatus)``) that its bag-writing ``run`` also
uses. ``test_overlay_replay.py`` compares every frame drawn here with ``replay_job``'s output.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import struct
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vt_msgs_py.bag import BagMessage, open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics, taxels_to_numpy
from vt_msgs_py.errors import ConfigError, VtError
from vt_overlay.image_io import Frame, decode_frame, encode_frame, image_message
from vt_overlay.kinematics import RobotModel
from vt_overlay.normalize import Normalizer, load_scale
from vt_overlay.overlay_engine import FrameStatus, OverlayEngine
from vt_overlay.renderers.tac_view import TacView
from vt_overlay.replay import LOOKAHEAD_NS, LazyTaxels
from vt_overlay.rig import CameraConfig, Rig
from vt_overlay.sync import TaxelBuffer

_LOG = logging.getLogger('vt.dataset.overlay')
#: the TaxelBuffer size ``Replayer`` uses.
TAXEL_BUFFER = 512
#: ``ReplayJob.jpeg_quality`` and the overlay node's ``jpeg_quality`` default.
JPEG_QUALITY = 95


@dataclasses.dataclass(frozen=True)
class TaxelSource:
    """Which taxel topic a recording is drawn from and how it is normalized.

    :param topic: the topic read, ``None`` when the recording has no taxels (markers only).
    :param scale: (P, N, 3) microtesla per unit in rig pad order when ``topic`` is raw, else ``None``.
    :param pads: pad names of ``scale``.
    :param baseline_samples: raw samples averaged into the baseline first.
    """

    topic: str | None
    scale: np.ndarray | None = None
    pads: tuple[str, ...] = ()
    baseline_samples: int = 0

    def normalizer(self) -> Normalizer | None:
        """A fresh :class:`Normalizer` (its baseline is per pass over a recording), ``None`` if normalized."""
        if self.scale is None:
            return None
        return Normalizer(self.scale, list(self.pads), self.baseline_samples)


def taxel_source(rig: Rig, topics: Sequence[str], source: str, scale: str | Path | None = None,
                 baseline_samples: int = 0, taxel_topic: str | None = None) -> TaxelSource:
    """``Replayer._taxel_source`` for a recording holding ``topics``.

    :param scale: an explicit scale file (``--scale``): forces the raw topic even when the
        normalized one was recorded, as ``vt-overlay replay --scale`` does.
    :param taxel_topic: overrides the rig's ``sensor.taxel_topic``.
    :raises ConfigError: only raw taxels and no scale file anywhere.
    """
    topic = taxel_topic or rig.sensor.taxel_topic
    if topic in topics and not scale:
        return TaxelSource(topic)
    raw = topic if topic.endswith('/raw') else f'{topic}/raw'
    if raw not in topics:
        if topic in topics:
            return TaxelSource(topic)
        _LOG.warning('%s: no %s or %s: frames get position markers only', source, topic, raw)
        return TaxelSource(None)
    scale_file = scale or rig.sensor.scale_file
    if scale_file is None:
        raise ConfigError(source, raw, f'the recording has only raw taxels: give --scale FILE '
                                       f'or sensor.scale_file in {rig.source.name}')
    names = [p.name for p in rig.sensor.pads]
    return TaxelSource(raw, load_scale(scale_file, names, rig.sensor.taxels_per_pad), tuple(names),
                       int(baseline_samples))


@dataclasses.dataclass
class DrawnFrame:
    """One camera frame, drawn for every variant asked for, at its native resolution.

    :param ordinal: k for the k-th message on ``topic``; :param stamp_ns: its header stamp.
    :param msg: the decoded input message; :param frame: its pixels as vt_overlay decodes them
        (``None`` when only ``none`` was asked for: nothing to draw on).
    :param images: variant -> pixels in ``frame.encoding`` (the input itself where nothing was drawn).
    :param tac_view: the rgb8 Tac-View image at this frame's stamp (first camera, when asked for).
    """

    topic: str
    camera: CameraConfig
    ordinal: int
    stamp_ns: int
    log_time_ns: int
    msg: Any
    frame: Frame | None
    images: dict[str, np.ndarray]
    statuses: dict[str, FrameStatus]
    tac_view: np.ndarray | None = None
    jpeg_quality: int = JPEG_QUALITY

    def message(self, variant: str) -> Any:
        """The overlay message replay writes (and the overlay node publishes) for ``variant``.

        The input message where nothing was drawn; a drawn raw Image keeps the input's encoding and
        header; a drawn CompressedImage is re-encoded in the input's codec (JPEG quality 95).
        """
        status = self.statuses.get(variant)
        if variant == 'none' or status is None or not status.drawn:
            return self.msg
        pixels = self.images[variant]
        assert self.frame is not None  # drawn, so decoded
        if self.frame.compressed:
            return encode_frame(dataclasses.replace(self.frame, pixels=pixels), self.jpeg_quality)
        return image_message(pixels, self.frame.encoding, self.frame.stamp_ns, self.frame.frame_id)

    def tac_view_message(self) -> Any:
        """The ``/vt/tac_view`` Image of this frame (rgb8, this frame's stamp)."""
        if self.tac_view is None:
            raise VtError(f'frame {self.ordinal} of {self.topic} has no Tac-View image')
        return image_message(self.tac_view, 'rgb8', self.stamp_ns, '')


class _Pending:
    __slots__ = ('camera', 'msg', 'ordinal', 'stamp_ns')

    def __init__(self, msg: BagMessage, camera: CameraConfig, ordinal: int, stamp_ns: int) -> None:
        self.msg, self.camera, self.ordinal, self.stamp_ns = msg, camera, ordinal, stamp_ns


def _header_stamp(data: bytes) -> int:
    """The header stamp of a CDR message (zero stays zero, as replay reads it)."""
    sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


class ReplayFrames:
    """Streams one recording through a fresh overlay engine, yielding drawn camera frames in order.

    :param rig: the loaded rig file; :param robot: its kinematic model.
    :param source: the taxel source of this recording (:func:`taxel_source`).
    :param tac_view: also render the Tac-View image for the rig's first camera.
    """

    def __init__(self, rig: Rig, robot: RobotModel, source: TaxelSource, tac_view: bool = False) -> None:
        self.rig = rig
        self.engine = OverlayEngine(rig, robot)
        self.engine.taxels = TaxelBuffer(TAXEL_BUFFER, rig.sensor.taxel_topic)
        self.cameras = {cam.image_topic: cam for cam in rig.cameras}
        self.infos = {cam.info_topic: cam for cam in rig.cameras if cam.info_topic}
        self.taxel_topic = source.topic
        self.normalizer = source.normalizer()
        pads = rig.sensor.pads
        self.tac_view = (TacView(rig.sensor.positions, [p.name for p in pads], [p.color for p in pads])
                         if tac_view else None)
        self.failures: collections.Counter[str] = collections.Counter()
        self._latest_taxel = -1
        self._last_info: dict[str, bytes] = {}
        self._ordinals: dict[str, int] = collections.defaultdict(int)

    def _ingest(self, msg: BagMessage) -> _Pending | None:
        """``Replayer._ingest``: feed the engine; camera frames come back for drawing."""
        topic = msg.topic
        try:
            camera = self.cameras.get(topic)
            if camera is not None:
                ordinal = self._ordinals[topic]
                self._ordinals[topic] += 1
                return _Pending(msg, camera, ordinal, _header_stamp(msg.data))
            if topic == self.rig.robot.joint_state_topic:
                self.engine.joints.update_msg(msg.decode())
            elif topic == self.taxel_topic:
                if self.normalizer is not None and self.normalizer.baseline is None:
                    self.normalizer(taxels_to_numpy(msg.decode()))  # baseline samples: in order, never drawn
                else:
                    frame = LazyTaxels(msg, self.normalizer)
                    self.engine.add_taxels(frame)  # type: ignore[arg-type]
                    self._latest_taxel = max(self._latest_taxel, frame.stamp_ns)
            elif topic in self.infos and self._last_info.get(topic) != msg.data:
                self.engine.set_intrinsics(self.infos[topic].name, camera_info_to_intrinsics(msg.decode()))
                self._last_info[topic] = msg.data
        except (VtError, struct.error, IndexError) as exc:
            self.failures[f'{topic}: {exc}'] += 1
        return None

    def _ready(self, item: _Pending, now_ns: int) -> bool:
        """``Replayer._ready``."""
        if now_ns - item.msg.log_time_ns > LOOKAHEAD_NS:
            return True
        if self.taxel_topic is not None and self._latest_taxel <= item.stamp_ns + self.engine.settings.max_taxel_age_ns:
            return False
        robot = self.engine.robot
        assert robot is not None
        latest = self.engine.joints.latest_ns
        return all((latest(j) or -1) >= item.stamp_ns for j in robot.actuated)

    def draw(self, item: _Pending, variants: Sequence[str]) -> DrawnFrame:
        """Decode the frame once and draw every variant on its own copy (``none``: the input).

        :raises VtError: the frame cannot be decoded.
        """
        cam = item.camera
        msg = item.msg.decode()
        frame = None
        images: dict[str, np.ndarray] = {}
        statuses: dict[str, FrameStatus] = {}
        for variant in variants:
            if variant == 'none':
                continue
            if frame is None:
                frame = decode_frame(msg, cam.compressed)
            pixels = np.array(frame.pixels, copy=True)
            try:
                status = self.engine.render(cam.name, pixels, frame.encoding, frame.stamp_ns, variant)
            except (VtError, cv2.error) as exc:  # replay counts it and writes the input unchanged
                status = FrameStatus(False, level='ERROR', reason=str(exc))
            images[variant] = pixels if status.drawn else frame.pixels
            statuses[variant] = status
        tac = None
        if self.tac_view is not None and cam is self.rig.cameras[0]:
            readings, _ = self.engine.readings_at(item.stamp_ns)
            tac = self.tac_view.render(readings).copy()
        return DrawnFrame(item.msg.topic, cam, item.ordinal, item.stamp_ns, item.msg.log_time_ns, msg, frame,
                          images, statuses, tac)

    def frames(self, path: str | Path, variants: Sequence[str] | Mapping[str, Sequence[str]],
               wanted: Mapping[str, set[int]] | None = None) -> Iterator[DrawnFrame]:
        """Every camera frame of ``path`` (or only the ``wanted`` ones), drawn, in replay's release order.

        :param variants: the variants to draw, or per camera topic the variants to draw on it.
        :param wanted: ``{topic: ordinals}``; other frames are released as replay releases them
            (they hold back later frames until then) but never decoded.
        :raises BagError: the recording is unreadable.
        """
        pending: collections.deque[_Pending] = collections.deque()

        def release(head: _Pending) -> DrawnFrame | None:
            topic = head.msg.topic
            if wanted is not None and head.ordinal not in wanted.get(topic, ()):
                return None
            return self.draw(head, variants.get(topic, ()) if isinstance(variants, Mapping) else variants)

        for msg in open_bag(path):
            item = self._ingest(msg)
            if item is not None:
                pending.append(item)
            while pending and self._ready(pending[0], msg.log_time_ns):
                drawn = release(pending.popleft())
                if drawn is not None:
                    yield drawn
        while pending:
            drawn = release(pending.popleft())
            if drawn is not None:
                yield drawn


def robot_model(rig: Rig, urdf: str | Path | None = None) -> RobotModel:
    """The kinematic model replay uses (``--urdf`` only when the rig reads ``robot_description``).

    :raises ConfigError: no URDF file anywhere.
    """
    path = Path(urdf) if urdf else rig.robot.urdf
    if path is None:
        raise ConfigError(rig.source.name, 'robot.urdf', 'replay needs a URDF file (robot_description is a live topic)')
    return RobotModel.from_file(path)
