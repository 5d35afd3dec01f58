"""The rig file (DESIGN.md, **contract**): robot, tactile pads and cameras, loaded once into frozen dataclasses.

Everything geometric the overlay knows about the hardware comes from here: which URDF, where each
pad sits on which link, how chip axes map to pad axes, where each camera is and what its
intrinsics are. A wrong file fails once, at load, with the file, the field and the value
(``rig.yaml: cameras[1].parent: 'link_eef2' is not a URDF link``); paths are relative to the file.
A key outside the format is warned of, naming file and field (a typo would silently mean the default).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml
from vt_overlay.geometry import pose_matrix
from vt_overlay.rig_fields import FieldReader, parse_axes, parse_color

VARIANTS = ('multi_arrows', 'avg_arrow', 'binbars', 'position_only', 'binary_1x', 'binary_9x', 'none')
DISTORTION_MODELS = ('plumb_bob', 'rational_polynomial', 'equidistant', 'none', '')


@dataclasses.dataclass(frozen=True)
class RobotConfig:
    """Where the kinematics come from and how JointState names map to URDF joints."""

    #: URDF file (absolute), or ``None`` when the URDF text arrives on ``robot_description``.
    urdf: Path | None
    #: topic carrying the URDF text (latched), used when ``urdf`` is ``None``.
    robot_description: str | None
    #: the frame every pose is expressed in (a URDF link).
    base_frame: str
    joint_state_topic: str
    #: JointState name -> URDF joint name.
    joint_names: dict[str, str]


@dataclasses.dataclass(frozen=True)
class PadConfig:
    """One tactile pad: its mount on a link and how to draw it."""

    name: str
    link: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    #: RGB 0..255, whatever the image encoding.
    color: tuple[int, int, int]
    #: 3x3 signed permutation: pad-frame reading = axes @ chip reading.
    axes: np.ndarray

    @property
    def link_M_pad(self) -> np.ndarray:  # noqa: N802 - frame-pair name
        """4x4 pose of the pad frame in its link frame (metres)."""
        return pose_matrix(self.xyz, self.rpy)


@dataclasses.dataclass(frozen=True)
class SensorConfig:
    taxel_topic: str
    #: per-channel scale file for normalizing a raw recording post hoc (absolute), or None.
    scale_file: Path | None
    #: (N, 3) taxel positions in the pad frame, metres, in taxel-index order.
    positions: np.ndarray
    rows: int | None
    cols: int | None
    pads: tuple[PadConfig, ...]

    @property
    def taxels_per_pad(self) -> int:
        return int(self.positions.shape[0])


@dataclasses.dataclass(frozen=True)
class RigIntrinsics:
    """Calibration written in the rig file (fallback when no CameraInfo arrives)."""

    width: int
    height: int
    K: np.ndarray
    D: np.ndarray
    distortion_model: str


@dataclasses.dataclass(frozen=True)
class CameraConfig:
    name: str
    image_topic: str
    info_topic: str | None
    intrinsics: RigIntrinsics | None
    overlay_topic: str
    #: link the camera is mounted on (static camera: the base or any link that does not move).
    parent: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    #: the input is sensor_msgs/CompressedImage: the rig's ``compressed`` key, else image_transport
    #: naming (``.../compressed``); replay takes it from the recording instead
    #: (:func:`vt_overlay.replay_source.recorded_cameras`).
    compressed: bool = False
    #: ``compressed`` is written in the rig file: a recording of the other type is then an error.
    compressed_given: bool = False

    @property
    def msg_type(self) -> str:
        return 'sensor_msgs/msg/CompressedImage' if self.compressed else 'sensor_msgs/msg/Image'

    @property
    def parent_M_cam(self) -> np.ndarray:  # noqa: N802 - frame-pair name
        """4x4 pose of the camera optical frame in ``parent`` (metres)."""
        return pose_matrix(self.xyz, self.rpy)


@dataclasses.dataclass(frozen=True)
class BinbarsConfig:
    """Image fractions: the first pad's bar base (x, y), bar width, bar height at |s| = 1."""

    x: float = 0.05
    y: float = 0.95
    width: float = 0.03
    height: float = 0.3


@dataclasses.dataclass(frozen=True)
class OverlayConfig:
    variant: str = 'avg_arrow'
    sigma: float = 1.0
    lambda_: float = 0.02
    alpha: float = 0.8
    threshold: float = 0.05
    binbars: BinbarsConfig = dataclasses.field(default_factory=BinbarsConfig)
    tac_view: bool = False


@dataclasses.dataclass(frozen=True)
class Rig:
    source: Path
    robot: RobotConfig
    sensor: SensorConfig
    cameras: tuple[CameraConfig, ...]
    overlay: OverlayConfig

    def camera(self, name: str) -> CameraConfig:
        for camera in self.cameras:
            if camera.name == name:
                return camera
        raise ConfigError(str(self.source), 'cameras', f'no camera named {name!r}')

    def links(self) -> list[tuple[str, str]]:
        """Every (field, link name) the rig refers to, for checking against the URDF."""
        fields = [('robot.base_frame', self.robot.base_frame)]
        fields += [(f'sensor.pads[{i}].link', pad.link) for i, pad in enumerate(self.sensor.pads)]
        fields += [(f'cameras[{i}].parent', cam.parent) for i, cam in enumerate(self.cameras)]
        return fields

    def check_links(self, urdf_links: set[str] | list[str]) -> None:
        """Fail on the first link the URDF does not have, naming the rig field."""
        known = set(urdf_links)
        for field, link in self.links():
            if link not in known:
                raise ConfigError(self.source.name, field, f'{link!r} is not a URDF link')


def overlay_topic_for(image_topic: str) -> str:
    """Default overlay topic: the last segment -> ``image_overlay`` (image_transport aware).

    ``/camera/external/color/image_raw`` -> ``/camera/external/color/image_overlay``;
    ``<x>/image_raw/compressed`` -> ``<x>/image_overlay/compressed``.
    """
    topic = image_topic.rstrip('/')
    suffix = ''
    if topic.endswith('/compressed'):
        topic, suffix = topic[: -len('/compressed')], '/compressed'
    head, _, _ = topic.rpartition('/')
    return f'{head}/image_overlay{suffix}'


def _parse_layout(sensor: FieldReader) -> tuple[np.ndarray, int | None, int | None]:
    layout = sensor.sub('layout', required=True)
    layout.warn_unknown(('positions',) if layout.has('positions') else ('rows', 'cols', 'pitch'))
    if layout.has('positions'):
        raw = layout.data['positions']
        try:
            positions = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise layout.fail('positions', f'expected [[x, y, z], ...] in metres, got {raw!r}') from None
        if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
            raise layout.fail('positions', f'expected [[x, y, z], ...] in metres, got {raw!r}')
        if not np.isfinite(positions).all():
            raise layout.fail('positions', 'positions must be finite')
        return positions, None, None
    rows, cols = layout.integer('rows'), layout.integer('cols')
    pitch = layout.number('pitch', None, low=1e-5, high=1.0)  # type: ignore[arg-type]
    r, c = np.divmod(np.arange(rows * cols), cols)
    positions = np.stack([(c - (cols - 1) / 2) * pitch, (r - (rows - 1) / 2) * pitch, np.zeros(rows * cols)], axis=1)
    return positions, rows, cols


def _parse_intrinsics(reader: FieldReader) -> RigIntrinsics:
    reader.warn_unknown(('width', 'height', 'K', 'D', 'distortion_model'))
    width, height = reader.integer('width'), reader.integer('height')
    k_raw = reader.data.get('K')
    try:
        k = np.asarray(k_raw, dtype=float).reshape(3, 3)
    except (TypeError, ValueError):
        raise reader.fail('K', f'expected 9 numbers (row-major 3x3), got {k_raw!r}') from None
    if not np.isfinite(k).all() or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise reader.fail('K', f'fx and fy must be positive and finite, got {k_raw!r}')
    d_raw = reader.data.get('D', [])
    try:
        d = np.asarray(d_raw if d_raw is not None else [], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise reader.fail('D', f'expected a list of numbers, got {d_raw!r}') from None
    model = reader.data.get('distortion_model', 'plumb_bob' if len(d) else 'none')
    if model not in DISTORTION_MODELS:
        raise reader.fail('distortion_model', f'{model!r} is not one of {", ".join(m for m in DISTORTION_MODELS if m)}')
    return RigIntrinsics(width, height, k, d, model)


def parse_rig(data: Any, source: Path) -> Rig:
    """Build a :class:`Rig` from parsed YAML; ``source`` names the file and anchors relative paths."""
    name, base = source.name, source.parent
    top = FieldReader(name, data, '')
    top.warn_unknown(('robot', 'sensor', 'cameras', 'overlay'))
    robot_r = top.sub('robot', required=True)
    robot_r.warn_unknown(('urdf', 'robot_description', 'base_frame', 'joint_state_topic', 'joint_names'))
    if robot_r.has('urdf') == robot_r.has('robot_description'):
        raise robot_r.fail('urdf', 'give exactly one of urdf (a file) or robot_description (a topic)')
    urdf = robot_r.path_value('urdf', base) if robot_r.has('urdf') else None
    if urdf is not None and not urdf.is_file():
        raise robot_r.fail('urdf', f'{str(urdf)!r} does not exist')
    renames = robot_r.data.get('joint_names') or {}
    if not isinstance(renames, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in renames.items()):
        raise robot_r.fail('joint_names', f'expected a mapping JointState name -> URDF joint name, got {renames!r}')
    robot = RobotConfig(
        urdf=urdf,
        robot_description=robot_r.opt_text('robot_description'),
        base_frame=robot_r.text('base_frame', 'link_base'),
        joint_state_topic=robot_r.text('joint_state_topic', '/joint_states'),
        joint_names=dict(renames),
    )

    sensor_r = top.sub('sensor', required=True)
    sensor_r.warn_unknown(('taxel_topic', 'scale_file', 'layout', 'pads'))
    positions, rows, cols = _parse_layout(sensor_r)
    pads_raw = sensor_r.data.get('pads')
    if not isinstance(pads_raw, list) or not pads_raw:
        raise sensor_r.fail('pads', f'expected a list of pads, got {pads_raw!r}')
    pads = []
    for i, raw in enumerate(pads_raw):
        pad_r = FieldReader(name, raw, f'sensor.pads[{i}]')
        pad_r.warn_unknown(('name', 'link', 'xyz', 'rpy', 'color', 'axes'))
        pads.append(
            PadConfig(
                name=pad_r.text('name'),
                link=pad_r.text('link'),
                xyz=pad_r.vector('xyz', 3, [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
                rpy=pad_r.vector('rpy', 3, [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
                color=parse_color(pad_r, 'color'),
                axes=parse_axes(pad_r, 'axes'),
            )
        )
    names = [p.name for p in pads]
    if len(set(names)) != len(names):
        raise sensor_r.fail('pads', f'pad names must be unique, got {names!r}')
    sensor = SensorConfig(
        taxel_topic=sensor_r.text('taxel_topic', '/vt/taxels'),
        scale_file=sensor_r.path_value('scale_file', base) if sensor_r.has('scale_file') else None,
        positions=positions,
        rows=rows,
        cols=cols,
        pads=tuple(pads),
    )

    cameras_raw = top.data.get('cameras')
    if not isinstance(cameras_raw, list) or not cameras_raw:
        raise top.fail('cameras', f'expected a list of cameras, got {cameras_raw!r}')
    cameras = []
    for i, raw in enumerate(cameras_raw):
        cam_r = FieldReader(name, raw, f'cameras[{i}]')
        cam_r.warn_unknown(('name', 'image_topic', 'info_topic', 'intrinsics', 'overlay_topic', 'parent', 'xyz', 'rpy',
                            'compressed'))
        image_topic = cam_r.text('image_topic')
        info_topic = cam_r.opt_text('info_topic')
        intrinsics = _parse_intrinsics(cam_r.sub('intrinsics')) if cam_r.has('intrinsics') else None
        if info_topic is None and intrinsics is None:
            raise cam_r.fail('info_topic', 'give info_topic (CameraInfo) or intrinsics: {width, height, K, D}')
        cameras.append(
            CameraConfig(
                name=cam_r.text('name'),
                image_topic=image_topic,
                info_topic=info_topic,
                intrinsics=intrinsics,
                overlay_topic=cam_r.text('overlay_topic', overlay_topic_for(image_topic)),
                parent=cam_r.text('parent'),
                xyz=cam_r.vector('xyz', 3),  # type: ignore[arg-type]
                rpy=cam_r.vector('rpy', 3),  # type: ignore[arg-type]
                compressed=cam_r.flag('compressed', image_topic.rstrip('/').endswith('/compressed')),
                compressed_given=cam_r.has('compressed'),
            )
        )
    cam_names = [c.name for c in cameras]
    if len(set(cam_names)) != len(cam_names):
        raise top.fail('cameras', f'camera names must be unique, got {cam_names!r}')
    topics = [c.overlay_topic for c in cameras]
    if len(set(topics)) != len(topics) or set(topics) & {c.image_topic for c in cameras}:
        raise top.fail('cameras', f'overlay topics must be distinct from each other and the inputs, got {topics!r}')

    ov = top.sub('overlay')
    ov.warn_unknown(('variant', 'sigma', 'lambda', 'alpha', 'threshold', 'binbars', 'tac_view'))
    variant = ov.text('variant', 'avg_arrow')
    if variant not in VARIANTS:
        raise ov.fail('variant', f'{variant!r} is not one of {", ".join(VARIANTS)}')
    bars = ov.sub('binbars')
    bars.warn_unknown(('x', 'y', 'width', 'height'))
    overlay = OverlayConfig(
        variant=variant,
        sigma=ov.number('sigma', 1.0, low=1e-6),
        lambda_=ov.number('lambda', 0.02, low=0.0),
        alpha=ov.number('alpha', 0.8, low=0.0, high=1.0),
        threshold=ov.number('threshold', 0.05, low=0.0),
        binbars=BinbarsConfig(
            x=bars.number('x', 0.05, 0.0, 1.0),
            y=bars.number('y', 0.95, 0.0, 1.0),
            width=bars.number('width', 0.03, 1e-4, 1.0),
            height=bars.number('height', 0.3, 0.0, 10.0),
        ),
        tac_view=ov.flag('tac_view', False),
    )
    return Rig(source=source, robot=robot, sensor=sensor, cameras=tuple(cameras), overlay=overlay)


def load_rig(path: str | Path) -> Rig:
    """Read and check a rig file.

    :raises ConfigError: naming the file and the field, for unreadable YAML or any bad value.
    """
    source = Path(path).resolve()
    return parse_rig(load_yaml(path, 'rig file'), source)
