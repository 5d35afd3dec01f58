"""What the demo leaves behind besides the recording: an MP4 of the overlay and a contact sheet of variants.

Both are made after the run from the recording alone (streamed, constant memory), so they can be
remade from any recording of the sim graph.

* :func:`write_overlay_video`: the external camera's overlay topic (what the policy saw) as an
  H.264 MP4 (imageio-ffmpeg).
* :func:`write_contact_sheet`: one frame of the held grasp (both pads pressing, the object at its
  highest), drawn once per overlay variant with the overlay's own engine
  (:class:`vt_overlay.overlay_engine.OverlayEngine`, fed the recorded joint states, camera info and
  normalized taxels), zoomed on the gripper and tiled with a label above each tile.

The sheet draws on the raw frame upscaled ``zoom`` times (the engine scales the calibration with
the image, as for any resized stream), so markers and arrows are drawn with crisp pixels at the
sheet's scale instead of being magnified afterwards; then every tile is the same crop around the
pads (and the binbars' fixed boxes, so that variant shows its bars).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np

from vt_msgs_py.bag import open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics, image_to_numpy, stamp_to_ns, taxels_to_numpy
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.renderers.base import RenderSettings
from vt_overlay.renderers.binbars import bar_boxes
from vt_overlay.rig import VARIANTS, Rig

SHEET_VARIANTS = tuple(v for v in VARIANTS if v != 'none')
OBJECT_TOPIC = '/vt_sim/object_pose'
#: normalized mean z on both pads counted as "held" when choosing the sheet's frame
PRESSING = 0.2
TILE = (480, 360)  # width, height of one tile, pixels
LABEL_HEIGHT = 30
#: the sheet's frame must sit in an unbroken taxel stream: neighbouring samples closer than this
MAX_GAP_NS = 40_000_000


def write_overlay_video(bag: Path, topic: str, output: Path, fps: float = 15.0) -> int:
    """Encode every image of ``topic`` (rgb8/bgr8 Image) in ``bag`` to ``output`` (MP4); returns frames."""
    frames = 0
    with imageio.get_writer(output, fps=fps, codec='libx264', quality=8, macro_block_size=8) as writer:
        for message in open_bag(bag, topics=[topic]):
            msg = message.decode()
            rgb = image_to_numpy(msg)
            if msg.encoding == 'bgr8':
                rgb = rgb[..., ::-1]
            writer.append_data(np.ascontiguousarray(rgb))
            frames += 1
    return frames


@dataclasses.dataclass(frozen=True)
class SheetResult:
    """What the contact sheet shows (or why there is none).

    :param stamp_ns: the image drawn; ``None``: no sheet was written.
    :param seconds: the image's time after the first taxel frame of the recording, s.
    :param mean_readings: (P, 3) mean normalized reading per pad at that image (pad axes).
    :param height_m: the object's height above its start, metres (``None``: no object pose recorded).
    """

    stamp_ns: int | None
    reason: str = ''
    seconds: float = 0.0
    mean_readings: tuple[tuple[float, float, float], ...] = ()
    height_m: float | None = None

    @property
    def written(self) -> bool:
        return self.stamp_ns is not None

    def describe(self) -> str:
        if not self.written:
            return self.reason
        normal = ', '.join(f'{r[2]:.2f}' for r in self.mean_readings)
        height = f', object {self.height_m * 100:.1f} cm up' if self.height_m is not None else ''
        return f'frame at {self.seconds:.1f} s: mean normal reading per pad {normal}{height}'


def choose_sheet_stamp(bag: Path, taxel_topic: str, image_topic: str,
                       object_topic: str = OBJECT_TOPIC) -> tuple[int | None, float | None, str]:
    """The taxel stamp to show: both pads pressing (mean z >= :data:`PRESSING`), the object highest.

    Only stamps inside an unbroken taxel stream (neighbours within :data:`MAX_GAP_NS`) with an
    image within half a gap are candidates, so the drawn frame has its own taxel sample.

    :return: ``(stamp, object height above its start in metres or None, '')``; without object
        poses the middle candidate; ``(None, None, why)`` when no frame qualifies.
    """
    taxels: list[tuple[int, bool]] = []
    images: list[int] = []
    heights: list[tuple[int, float]] = []
    table: float | None = None
    for message in open_bag(bag, topics=[taxel_topic, object_topic, image_topic]):
        if message.topic == image_topic:
            images.append(message.log_time_ns)  # the header is not needed to choose: no decoding
            continue
        msg = message.decode()
        if message.topic == object_topic:
            z = float(msg.pose.position.z)
            table = z if table is None else table
            heights.append((stamp_to_ns(msg.header.stamp), z - table))
            continue
        frame = taxels_to_numpy(msg)
        taxels.append((frame.stamp_ns, frame.normalized and float(frame.readings[:, :, 2].mean(axis=1).min()) >= PRESSING))
    if len(taxels) < 3 or not images:
        return None, None, f'too little on {taxel_topic} and {image_topic} ({len(taxels)} and {len(images)} messages)'
    stamps = np.array([t for t, _ in taxels])
    pressing = np.array([p for _, p in taxels])
    image_stamps = np.sort(np.array(images))
    near = np.abs(image_stamps[np.searchsorted(image_stamps, stamps).clip(0, len(image_stamps) - 1)] - stamps)
    before = np.abs(image_stamps[(np.searchsorted(image_stamps, stamps) - 1).clip(0)] - stamps)
    ok = pressing.copy()
    ok[0] = ok[-1] = False
    ok[1:-1] &= (np.diff(stamps)[:-1] < MAX_GAP_NS) & (np.diff(stamps)[1:] < MAX_GAP_NS)
    ok &= np.minimum(near, before) < MAX_GAP_NS // 2
    candidates = stamps[ok]
    if not len(candidates):
        return None, None, (f'no frame on {taxel_topic} with both pads pressing (mean normalized z >= {PRESSING}) '
                            f'and an image on {image_topic} beside it')
    if not heights:
        return int(candidates[len(candidates) // 2]), None, ''
    pose_stamps = np.array([t for t, _ in heights])
    values = np.array([h for _, h in heights])
    at = np.searchsorted(pose_stamps, candidates).clip(0, len(pose_stamps) - 1)
    best = int(np.argmax(values[at]))
    return int(candidates[best]), float(values[at[best]]), ''


def crop_box(centres: np.ndarray, extra: list[tuple[float, float, float, float]], width: int, height: int,
             aspect: float) -> tuple[int, int, int, int]:
    """A box (x0, y0, x1, y1) around the pads and ``extra`` boxes, of ``aspect`` (w / h), inside the image.

    :param centres: (P, 2) pad centres, pixels; the box spans 3.6 pad distances (high) around their
        middle: the gripper's fingers and the object between them.
    """
    middle = centres.mean(axis=0)
    spread = max(float(np.linalg.norm(centres[0] - centres[-1])), 0.05 * width)
    half = np.array([1.8 * spread * aspect, 1.8 * spread])
    lo, hi = middle - half, middle + half
    for x0, y0, x1, y1 in extra:
        lo, hi = np.minimum(lo, [x0 - 10, y0 - 10]), np.maximum(hi, [x1 + 10, y1 + 10])
    size = hi - lo
    size = np.maximum(size, [size[1] * aspect, size[0] / aspect])  # grow the short side to the aspect
    size = np.minimum(size, [width, height])
    size = np.array([min(size[0], size[1] * aspect), min(size[1], size[0] / aspect)])
    lo = np.clip((lo + hi) / 2 - size / 2, 0, [width - size[0], height - size[1]])
    x0, y0 = (int(round(v)) for v in lo)
    return x0, y0, x0 + int(round(size[0])), y0 + int(round(size[1]))


def label_tile(tile: np.ndarray, label: str) -> np.ndarray:
    """``tile`` with a dark band above it holding ``label`` (one anti-aliased putText, no overdraw)."""
    band = np.full((LABEL_HEIGHT, tile.shape[1], 3), 32, np.uint8)
    text = label if len(label) <= 48 else label[:47] + '...'
    cv2.putText(band, text, (8, LABEL_HEIGHT - 9), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([band, tile], axis=0)


def text_tile(lines: list[str], size: tuple[int, int]) -> np.ndarray:
    """A dark tile with ``lines`` of text (the sheet's legend)."""
    tile = np.full((size[1], size[0], 3), 32, np.uint8)
    for i, line in enumerate(lines):
        cv2.putText(tile, line, (12, 34 + 28 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (235, 235, 235), 1, cv2.LINE_AA)
    return tile


def write_contact_sheet(bag: Path, rig: Rig, camera: str, output: Path, zoom: int = 2,
                        object_topic: str = OBJECT_TOPIC) -> SheetResult:
    """Tile one held-grasp frame of ``camera`` drawn in every variant, zoomed on the pads; see the module docstring.

    :param zoom: the raw frame is upscaled this many times before drawing (1: the stream's own pixels).
    """
    config = rig.camera(camera)
    chosen_stamp, height_m, reason = choose_sheet_stamp(bag, rig.sensor.taxel_topic, config.image_topic,
                                                          object_topic)
    if chosen_stamp is None:
        return SheetResult(None, reason)
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))  # type: ignore[arg-type]
    chosen, first_taxel = None, None
    topics = [rig.robot.joint_state_topic, rig.sensor.taxel_topic, config.image_topic]
    if config.info_topic:
        topics.append(config.info_topic)
    for message in open_bag(bag, topics=topics):
        msg = message.decode()
        if message.topic == rig.robot.joint_state_topic:
            engine.joints.update_msg(msg)
        elif message.topic == rig.sensor.taxel_topic:
            frame = taxels_to_numpy(msg)
            first_taxel = frame.stamp_ns if first_taxel is None else first_taxel
            engine.add_taxels(frame)
        elif message.topic == config.info_topic:
            engine.set_intrinsics(camera, camera_info_to_intrinsics(msg))
        elif chosen is None or (abs(stamp_to_ns(msg.header.stamp) - chosen_stamp)
                                < abs(stamp_to_ns(chosen.header.stamp) - chosen_stamp)):
            chosen = msg
        if chosen is not None and stamp_to_ns(msg.header.stamp) > chosen_stamp + 200_000_000:
            break  # a little past it: the joint and taxel histories around the frame are in
    if chosen is None:
        return SheetResult(None, f'no image on {config.image_topic}')
    stamp = stamp_to_ns(chosen.header.stamp)
    readings, why = engine.readings_at(stamp)
    if readings is None:
        return SheetResult(None, f'no taxel frame for the image at {stamp} ns: {why}')
    base = image_to_numpy(chosen)
    if chosen.encoding == 'bgr8':
        base = np.ascontiguousarray(base[..., ::-1])
    encoding = 'rgb8'
    big = cv2.resize(base, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_CUBIC) if zoom != 1 else base
    height, width = big.shape[:2]
    centres, _ = engine.project_pad_points(camera, width, height, stamp, rig.sensor.positions.mean(axis=0)[None])
    bars = bar_boxes(width, height, len(rig.sensor.pads), RenderSettings(binbars=engine.settings.binbars))
    x0, y0, x1, y1 = crop_box(centres[:, 0], bars, width, height, TILE[0] / TILE[1])
    tiles = []
    for variant in ('none', *SHEET_VARIANTS):
        canvas = big.copy()
        status = engine.render(camera, canvas, encoding, stamp, variant=variant) if variant != 'none' else None
        label = 'none (the raw image)' if status is None else variant
        if status is not None and not status.drawn:
            label = f'{variant}: not drawn ({status.reason})'
        crop = cv2.resize(canvas[y0:y1, x0:x1], TILE, interpolation=cv2.INTER_AREA if x1 - x0 > TILE[0]
                          else cv2.INTER_CUBIC)
        tiles.append(label_tile(crop, label))
    means = readings.mean(axis=1)
    result = SheetResult(stamp, '', (stamp - (first_taxel or stamp)) / 1e9,
                         tuple(tuple(float(v) for v in row) for row in means), height_m)
    s = engine.settings
    legend = [f'{bag.name}/: {config.image_topic}', f'{result.seconds:.2f} s after the first taxel frame',
              f'shown: {x1 - x0}x{y1 - y0} px of {width}x{height} ({zoom}x the stream)']
    legend += [f'{pad.name} pad: mean s = ({m[0]:+.2f}, {m[1]:+.2f}, {m[2]:+.2f})'
               for pad, m in zip(rig.sensor.pads, means, strict=True)]
    legend += [f'object {height_m * 100:.1f} cm above the table' if height_m is not None else 'object pose: none',
               f'lambda {s.lambda_:g} m/unit, sigma {s.sigma:g}, alpha {s.alpha:g}', 'arrows: +z = pad pushes the object']
    tiles.append(label_tile(text_tile(legend, TILE), 'legend'))
    columns = 4
    rows = [np.concatenate(tiles[i:i + columns], axis=1) for i in range(0, len(tiles), columns)]
    imageio.imwrite(output, np.concatenate(rows, axis=0))
    return result
