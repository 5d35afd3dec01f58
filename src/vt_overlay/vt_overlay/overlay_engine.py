"""The per-frame pipeline, without any middleware: sync, FK, projection, drawing.

For one camera frame at stamp t: the taxel sample nearest t (within ``max_taxel_age``), joint
positions interpolated at t, FK once per (joint-state, frame) pair (cached, so several cameras
at one stamp, or several variants of one frame in replay, share it), the sensor-to-camera chain
for every pad, one projection call for every point of every pad, then the variant's renderer
draws into the caller's buffer in place. The node and the replay tool both drive this class;
neither knows about geometry.

Nothing here raises for bad data at frame rate: every reason the frame could not be fully drawn
comes back in :class:`FrameStatus`, and the caller decides what to report.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from typing import Any

import numpy as np

from vt_msgs_py.convert import TaxelFrame
from vt_msgs_py.errors import VtError
from vt_overlay.camera_model import MAX_PIXEL, MIN_DEPTH_M, CameraModel
from vt_overlay.canvas import DRAWABLE, Canvas, clamp
from vt_overlay.geometry import inverse
from vt_overlay.joint_tracker import JointTracker
from vt_overlay.kernels import project_points, warm_up
from vt_overlay.kinematics import FrameSet, JointStateError, RobotModel
from vt_overlay.renderers import FrameView, RenderSettings, render
from vt_overlay.rig import BinbarsConfig, CameraConfig, Rig
from vt_overlay.sync import TaxelBuffer


@dataclasses.dataclass(frozen=True)
class OverlaySettings:
    """Everything that may change at runtime (node parameters)."""

    variant: str = 'avg_arrow'
    #: spatial scale of taxel positions (dimensionless)
    sigma: float = 1.0
    #: metres of arrow per unit (normalized) reading
    lambda_: float = 0.02
    alpha: float = 0.8
    threshold: float = 0.05
    binbars: BinbarsConfig = dataclasses.field(default_factory=BinbarsConfig)
    max_taxel_age_ns: int = 40_000_000
    max_joint_age_ns: int = 300_000_000

    @classmethod
    def from_rig(cls, rig: Rig, **overrides: Any) -> OverlaySettings:
        ov = rig.overlay
        base = cls(ov.variant, ov.sigma, ov.lambda_, ov.alpha, ov.threshold, ov.binbars)
        return dataclasses.replace(base, **overrides)

    @property
    def render_settings(self) -> RenderSettings:
        return RenderSettings(self.alpha, self.threshold, self.binbars)


@dataclasses.dataclass(frozen=True)
class FrameStatus:
    """What happened to one frame: ``drawn`` False means the frame went out unchanged."""

    drawn: bool
    markers_only: bool = False
    level: str = 'OK'
    reason: str = ''


_DRAWN = FrameStatus(True)
#: the kernel's "no readings" (markers only): its loops skip the readings
_NO_READINGS = np.zeros((0, 0, 3))


def grid_batches(rows: int | None, cols: int | None) -> tuple[list[np.ndarray], tuple[np.ndarray, np.ndarray]] | None:
    """Taxels of a grid in four batches by (r % 2, c % 2), and every pair within one batch."""
    if rows is None or cols is None:
        return None
    index = np.arange(rows * cols)
    r, c = np.divmod(index, cols)
    key = (r % 2) * 2 + c % 2
    batches = [index[key == k] for k in range(4) if (key == k).any()]
    a, b = np.triu_indices(rows * cols, 1)
    same = key[a] == key[b]
    return batches, (a[same], b[same])


def neighbour_pairs(positions: np.ndarray, rows: int | None, cols: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Rows of :attr:`FrameView.uv` (taxel tails: row ``2 i``) of the taxel pairs whose markers can come closest on screen.

    Grid neighbours incl. diagonals, else all pairs: two (K,) int64 arrays.
    """
    n = len(positions)
    if rows is None or cols is None:
        a, b = np.triu_indices(n, 1)
    else:
        pairs = []
        for i in range(n):
            r, c = divmod(i, cols)
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                if 0 <= r + dr < rows and 0 <= c + dc < cols:
                    pairs.append((i, (r + dr) * cols + c + dc))
        arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        a, b = arr[:, 0], arr[:, 1]
    return np.ascontiguousarray(2 * a, dtype=np.int64), np.ascontiguousarray(2 * b, dtype=np.int64)


class _CameraState:
    def __init__(self, config: CameraConfig) -> None:
        self.config = config
        self.calibration: CameraModel | None = (
            CameraModel.from_intrinsics(config.intrinsics) if config.intrinsics is not None else None
        )
        self.from_info = False
        self.sized: dict[tuple[int, int], CameraModel] = {}
        self.canvas: Canvas | None = None

    def model_for(self, width: int, height: int) -> CameraModel | None:
        if self.calibration is None:
            return None
        found = self.sized.get((width, height))
        if found is None:
            found = self.sized[(width, height)] = self.calibration.for_resolution(width, height)
        return found


class OverlayEngine:
    """Renders contact overlays for every camera of one rig.

    :param rig: the loaded rig file.
    :param robot: the kinematic model, or ``None`` until ``robot_description`` arrives (:meth:`set_robot`).
    :param settings: initial settings (default: the rig's ``overlay`` block).
    """

    def __init__(self, rig: Rig, robot: RobotModel | None = None, settings: OverlaySettings | None = None) -> None:
        self.rig = rig
        self.settings = settings or OverlaySettings.from_rig(rig)
        self._static_cam: dict[str, np.ndarray] = {}
        self.joints = JointTracker(rig.robot.joint_names, topic=rig.robot.joint_state_topic)
        self.taxels = TaxelBuffer(topic=rig.sensor.taxel_topic)
        self.cameras = {cam.name: _CameraState(cam) for cam in rig.cameras}
        self.pad_names = [pad.name for pad in rig.sensor.pads]
        self._positions = rig.sensor.positions
        self._pad_tuple = tuple(self.pad_names)
        self._colors = tuple(pad.color for pad in rig.sensor.pads)
        self._axes_t = np.stack([pad.axes.T for pad in rig.sensor.pads])
        self._axes_identity = bool((self._axes_t == np.eye(3)).all())
        self._all_pads = np.ones(len(self.pad_names), dtype=bool)
        self._pairs = neighbour_pairs(rig.sensor.positions, rig.sensor.rows, rig.sensor.cols)
        self._batches = grid_batches(rig.sensor.rows, rig.sensor.cols)
        self._geometry_cache: tuple[tuple[float, float], tuple[np.ndarray, np.ndarray]] | None = None
        self._readings_cache: tuple[TaxelFrame, tuple[np.ndarray | None, np.ndarray, str]] | None = None
        self._fk_cache: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()
        self._view_cache: dict[str, tuple[tuple[Any, ...], FrameView]] = {}
        self.frames: FrameSet | None = None
        self.robot: RobotModel | None = None
        if robot is not None:
            self.set_robot(robot)
        warm_up()  # the kernels compile (or load) now, not at the first camera frame

    @property
    def settings(self) -> OverlaySettings:
        return self._settings

    @settings.setter
    def settings(self, settings: OverlaySettings) -> None:
        """Replace the runtime settings (the node's parameter callback); takes effect on the next frame."""
        self._settings = settings
        self._render_settings = settings.render_settings

    # --- inputs ---------------------------------------------------------------------------------
    def set_robot(self, robot: RobotModel) -> None:
        """Use ``robot`` from now on; checks every link the rig names (ConfigError on the first missing)."""
        frames = FrameSet(robot, self.rig.links()[1:], self.rig.robot.base_frame, self.rig.source.name)
        self.robot, self.frames = robot, frames
        self._pad_index = np.array([frames.index[pad.link] for pad in self.rig.sensor.pads], dtype=np.intp)
        pads = len(self._pad_index)
        # the pads' links come first in the frame set: a slice is cheaper than fancy indexing
        self._pad_rows: slice | np.ndarray = slice(0, pads) if self._pad_index.tolist() == list(range(pads)) else self._pad_index
        self._link_m_pad = np.stack([pad.link_M_pad for pad in self.rig.sensor.pads])
        self._parent_m_cam = {cam.name: cam.parent_M_cam for cam in self.rig.cameras}
        self._cam_index = {cam.name: frames.index[cam.parent] for cam in self.rig.cameras}
        # a camera on a link that never moves relative to the base: cam_M_base is a constant
        self._static_cam = {
            cam.name: inverse(frames.static_pose(cam.parent) @ self._parent_m_cam[cam.name])
            for cam in self.rig.cameras
            if cam.parent in frames.static_links
        }
        self._km_cache: dict[str, tuple[CameraModel, np.ndarray]] = {}
        self._fk_cache.clear()
        self._view_cache.clear()

    def set_intrinsics(self, camera: str, intrinsics: Any) -> None:
        """Calibration from a CameraInfo (anything with width, height, K, D, distortion_model)."""
        state = self.cameras[camera]
        model = CameraModel.from_intrinsics(intrinsics)
        old = state.calibration
        if not state.from_info or old is None or not (
            old.width == model.width and old.height == model.height and np.array_equal(old.K, model.K)
            and np.array_equal(old.D, model.D) and old.distortion_model == model.distortion_model
        ):
            state.calibration, state.from_info, state.sized = model, True, {}
            self._view_cache.pop(camera, None)

    def add_taxels(self, frame: TaxelFrame) -> None:
        self.taxels.add(frame)

    # --- geometry -------------------------------------------------------------------------------
    def placements(self, stamp_ns: int) -> np.ndarray:
        """``base_M_link`` for every rig link at ``stamp_ns`` (cached per joint-state version and stamp).

        :raises JointStateError: a joint never seen or too old at ``stamp_ns``.
        """
        assert self.frames is not None and self.robot is not None
        key = (self.joints.version, stamp_ns)
        found = self._fk_cache.get(key)
        if found is not None:
            return found
        positions = self.joints.positions_at(stamp_ns, self.robot.actuated, self.settings.max_joint_age_ns)
        found = self.frames.compute(positions)
        self._fk_cache[key] = found
        if len(self._fk_cache) > 8:
            self._fk_cache.popitem(last=False)
        return found

    def cam_M_base(self, camera: str, placements: np.ndarray) -> np.ndarray:  # noqa: N802
        """Pose of the base in the camera optical frame (static camera, or FK of its parent link)."""
        static = self._static_cam.get(camera)
        if static is not None:
            return static
        return inverse(placements[self._cam_index[camera]] @ self._parent_m_cam[camera])

    def _km(self, camera: str, model: CameraModel, placements: np.ndarray) -> np.ndarray:
        """``K @ cam_M_base[:3]`` (3 x 4): constant for a static camera (cached per calibration)."""
        cached = self._km_cache.get(camera)
        if cached is not None and cached[0] is model:
            return cached[1]
        km = model.K @ self.cam_M_base(camera, placements)[:3]
        if camera in self._static_cam:
            self._km_cache[camera] = (model, km)
        return km

    def frame_view(self, camera: str, width: int, height: int, stamp_ns: int) -> tuple[FrameView | None, FrameStatus]:
        """Projected pads for a frame of ``camera``; ``None`` with the reason when the frame cannot be drawn."""
        state = self.cameras[camera]
        model = state.model_for(width, height)
        if model is None:
            return None, FrameStatus(False, level='WARN', reason=f'no CameraInfo yet on {state.config.info_topic}')
        if self.frames is None:
            return None, FrameStatus(False, level='WARN', reason='no robot model yet (robot_description not received)')
        try:
            placements = self.placements(stamp_ns)
        except JointStateError as exc:
            return None, FrameStatus(False, level='WARN', reason=str(exc))
        match = self.taxels.nearest(stamp_ns, self.settings.max_taxel_age_ns)
        readings, has, reason = self._readings(match.frame)
        reason = match.reason or reason
        s = self.settings
        taxels = None if readings is None else (id(match.frame), match.frame.stamp_ns)  # the stamp: ids get reused
        key = (width, height, stamp_ns, self.joints.version, taxels, s.sigma, s.lambda_, id(model))
        cached = self._view_cache.get(camera)
        if cached is not None and cached[0] == key:
            view = cached[1]
        else:
            view = self._project(camera, model, placements, readings, has)
            self._view_cache[camera] = (key, view)
        if readings is None:
            return view, FrameStatus(True, True, 'WARN', reason)
        if reason:
            return view, FrameStatus(True, False, 'WARN', reason)
        return view, _DRAWN

    def readings_at(self, stamp_ns: int) -> tuple[np.ndarray | None, str]:
        """(P, N, 3) pad-frame readings in rig pad order nearest ``stamp_ns`` (None: stale, with the reason)."""
        match = self.taxels.nearest(stamp_ns, self.settings.max_taxel_age_ns)
        readings, _, reason = self._readings(match.frame)
        return readings, match.reason or reason

    def _readings(self, frame: TaxelFrame | None) -> tuple[np.ndarray | None, np.ndarray, str]:
        """(P, N, 3) pad-frame readings of ``frame`` in rig pad order (chip axes mapped), which pads have one, why not."""
        p = len(self.pad_names)
        none = np.zeros(p, dtype=bool)
        if frame is None:
            return None, none, ''
        cached = self._readings_cache
        if cached is not None and cached[0] is frame:
            return cached[1]
        n = self._positions.shape[0]
        if not frame.normalized:
            result: tuple[np.ndarray | None, np.ndarray, str] = (
                None, none, 'taxel frames are raw (normalized=false): subscribe to the normalized topic')
        elif frame.taxels_per_pad != n:
            result = (None, none, f'taxel frame has {frame.taxels_per_pad} taxels per pad, the rig layout has {n}')
        else:
            if frame.pads == self._pad_tuple:
                raw = frame.readings
                has = self._all_pads
            else:
                raw = np.zeros((p, n, 3))
                has = np.array([name in frame.pads for name in self.pad_names])
                for k, name in enumerate(self.pad_names):
                    if has[k]:
                        raw[k] = frame.readings[frame.pads.index(name)]
            # normalized frames are within [-1, 1] (taxels_to_numpy checks it): only map the axes
            # (C-contiguous float64, as the projection kernel is compiled for: no copy when it already is)
            readings = np.ascontiguousarray(raw if self._axes_identity else np.matmul(raw, self._axes_t), dtype=float)
            missing = [name for k, name in enumerate(self.pad_names) if not has[k]]
            reason = f'pads {missing} missing from the taxel frame (it has {list(frame.pads)})' if missing else ''
            result = (readings, has, reason)
        self._readings_cache = (frame, result)
        return result

    def _geometry(self, sigma: float, lambda_: float) -> tuple[np.ndarray, np.ndarray]:
        """Pad-frame points at zero reading (P, M, 3) and the (M, N) matrix adding lambda * readings.

        Rows: for each taxel its tail sigma p_i and its tip sigma p_i + lambda s_i (interleaved, so
        that one taxel's tail and tip are four consecutive numbers once projected), then the
        centre and the centre tip (centre + lambda mean s): ``points = template + offsets @
        readings`` (cached per sigma, lambda).
        """
        if self._geometry_cache is None or self._geometry_cache[0] != (sigma, lambda_):
            n, p = self._positions.shape[0], len(self.pad_names)
            tails = sigma * self._positions
            centre = tails.mean(axis=0)[None]
            pairs = np.repeat(tails, 2, axis=0)  # tail_0, tip_0, tail_1, tip_1, ...
            template = np.broadcast_to(np.concatenate([pairs, centre, centre]), (p, 2 * n + 2, 3)).copy()
            offsets = np.zeros((2 * n + 2, n))
            offsets[1 : 2 * n : 2] = lambda_ * np.eye(n)
            offsets[2 * n + 1] = lambda_ / n
            self._geometry_cache = ((sigma, lambda_), (template, offsets))
        return self._geometry_cache[1]

    def _project(self, camera: str, model: CameraModel, placements: np.ndarray,
                 readings: np.ndarray | None, has: np.ndarray) -> FrameView:
        """Sensor-to-camera chain for every pad, then the projection of every point (Appendix A).

        X_cam = cam_M_base . base_M_link(q) . link_M_pad . [sigma p_i + mu lambda s_i, 1].
        """
        s = self.settings
        template, offsets = self._geometry(s.sigma, s.lambda_)
        base_m_pad = np.matmul(placements[self._pad_rows], self._link_m_pad)
        if model.distortion_model == 'none':  # K folded into the chain: one product per pad, then the kernel
            km = np.matmul(self._km(camera, model, placements), base_m_pad)
            uv, ok, all_ok = project_points(template, offsets, _NO_READINGS if readings is None else readings, km,
                                            MIN_DEPTH_M, MAX_PIXEL)
        else:
            pts = template if readings is None else template + np.matmul(offsets, readings)
            uv, ok, all_ok = model.project_frames_checked(pts, np.matmul(self.cam_M_base(camera, placements), base_m_pad))
            clamp(uv)  # culled points' coordinates are finite but unbounded: keep the fixed-point int32 in range
        return FrameView(self._pad_tuple, self._colors, uv, ok, readings, has, all_ok, self._pairs, self._batches)

    def project_pad_points(self, camera: str, width: int, height: int, stamp_ns: int,
                           points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project the same (K, 3) pad-frame points (metres) of every pad: (P, K, 2) pixels and validity.

        For tools (``check-rig`` draws pad axes with it); the overlay itself uses :meth:`frame_view`.

        :raises VtError: no calibration or robot model yet, or a JointStateError at ``stamp_ns``.
        """
        model = self.cameras[camera].model_for(width, height)
        if model is None or self.frames is None:
            raise VtError(f'camera {camera!r}: no calibration or no robot model yet')
        placements = self.placements(stamp_ns)
        cam_m_pad = np.matmul(np.matmul(self.cam_M_base(camera, placements), placements[self._pad_index]), self._link_m_pad)
        pts = np.broadcast_to(np.asarray(points, dtype=float), (len(self.pad_names), len(points), 3))
        return model.project_frames(pts, cam_m_pad)

    # --- drawing --------------------------------------------------------------------------------
    def render(self, camera: str, image: np.ndarray, encoding: str, stamp_ns: int, variant: str | None = None) -> FrameStatus:
        """Draw the overlay for one frame of ``camera`` into ``image`` (the output buffer) in place.

        :param image: (H, W) or (H, W, C) writable pixels of ``encoding``; unchanged when not drawn.
        :param stamp_ns: the image's header stamp, integer ns.
        :param variant: override the settings' variant (replay renders several from one engine).
        """
        variant = variant or self._settings.variant
        if variant == 'none':
            return FrameStatus(False, reason='')
        if encoding not in DRAWABLE:
            return FrameStatus(False, level='WARN', reason=f'encoding {encoding!r} is not drawn on')
        height, width = int(image.shape[0]), int(image.shape[1])
        view, status = self.frame_view(camera, width, height, stamp_ns)
        if view is None:
            return status
        state = self.cameras[camera]
        canvas = state.canvas
        if canvas is None or canvas.encoding != encoding or canvas.scratch.shape != image.shape or canvas.scratch.dtype != image.dtype:
            canvas = state.canvas = Canvas(image, encoding)
        else:
            canvas.image = image
        try:
            render('position_only' if status.markers_only else variant, canvas, view, self._render_settings)
        finally:
            canvas.detach()
        return status
