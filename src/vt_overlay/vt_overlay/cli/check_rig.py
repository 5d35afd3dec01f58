"""``vt-overlay check-rig``: draw every pad's axes and taxel indices on a recorded frame of every camera.

A wrong mount (``xyz``/``rpy`` of a pad or camera), a swapped pad or a bad calibration shows at
once: each pad's frame is drawn as x (red, towards the fingertip), y (green) and z (blue,
towards the grasped object), 2 cm long, and every taxel carries its index i = r * cols + c, in
the pad's colour. The first frame of each camera with joint states around it is used; each
camera gets one row of the PNG: the frame, and beside it a zoom onto the pads, magnified until
the indices of neighbouring taxels can be read (a 640x480 external view shows a pad a few dozen
pixels wide). Each camera topic is decoded as the type the recording gives it. Exit status 3 when a taxel lies outside an image or behind a camera (the PNG is
still written).

Example:

    vt-overlay check-rig data/sample --rig config/rig/xarm7_d435.yaml -o /tmp/rig_check.png
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import cv2
import numpy as np

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics
from vt_msgs_py.errors import VtError
from vt_overlay.canvas import Canvas, Layer
from vt_overlay.contact_sheet import write_png
from vt_overlay.image_io import decode_frame
from vt_overlay.kinematics import JointStateError, RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.preview import crop_box, to_rgb
from vt_overlay.replay_source import recorded_cameras
from vt_overlay.rig import Rig, load_rig

SUMMARY = "draw pad axes and taxel indices on a recorded frame of every camera"
AXIS_M = 0.02
AXIS_RGB = ((255, 40, 40), (40, 220, 40), (60, 110, 255))
#: joints may lag a frame by this much in the recording before the frame is used anyway.
MAX_JOINT_AGE_NS = 500_000_000
#: height of each camera's row in the PNG (the frame, and the zoom beside it), pixels.
TILE_HEIGHT = 480
#: side of each pad's zoom, pixels (two per camera row).
PANE = 240


@dataclasses.dataclass(frozen=True)
class CheckRigConfig:
    bag: Path
    rig: Path
    output: Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, help='rosbag2 folder or .mcap with the camera, camera_info and joint topics')
    parser.add_argument('--rig', type=Path, required=True, help='rig YAML to check')
    parser.add_argument('-o', '--output', type=Path, required=True, help='PNG to write (cameras side by side)')


def draw_pads(img: np.ndarray, encoding: str, rig: Rig, axes_uv: np.ndarray, axes_ok: np.ndarray, taxel_uv: np.ndarray,
              taxel_ok: np.ndarray, indices: bool, text_scale: float, names: bool = True) -> None:
    """Each pad's axes (x red, y green, z blue), its taxels (and their indices) and its name, in place."""
    canvas = Canvas(img, encoding)
    layer = Layer(1.0)
    for p, pad in enumerate(rig.sensor.pads):
        for a in range(3):
            if axes_ok[p, 0] and axes_ok[p, a + 1]:
                layer.polylines(np.stack([axes_uv[p, 0], axes_uv[p, a + 1]])[None], canvas.color(AXIS_RGB[a]), 2)
        colour = canvas.color(pad.color)
        for i in range(len(rig.sensor.positions)):
            if taxel_ok[p, i]:
                layer.discs(taxel_uv[p, i][None], max(1.5, 2.0 * text_scale), colour)
                if indices:
                    layer.text(taxel_uv[p, i, 0] + 3, taxel_uv[p, i, 1] - 3, str(i), colour, text_scale)
        if names and axes_ok[p, 0]:
            layer.text(axes_uv[p, 0, 0] + 6, axes_uv[p, 0, 1] + 18 * text_scale / 0.5, pad.name, colour, text_scale * 1.3)
    canvas.blend(layer)


def zoom_pane(rgb: np.ndarray, box: tuple[int, int, int, int], rig: Rig, axes_uv: np.ndarray, axes_ok: np.ndarray,
              taxel_uv: np.ndarray, taxel_ok: np.ndarray, title: str) -> np.ndarray:
    """A :data:`PANE`-pixel square: ``box`` of the frame magnified, every pad drawn with its taxel indices."""
    x0, y0, x1, y1 = box
    s = PANE / max(x1 - x0, y1 - y0)
    zoom = cv2.resize(rgb[y0:y1, x0:x1], (round((x1 - x0) * s), round((y1 - y0) * s)), interpolation=cv2.INTER_CUBIC)
    shift = np.array([x0, y0], dtype=float)  # pixel centres as cv2.resize maps them

    def to_zoom(uv: np.ndarray) -> np.ndarray:
        return (uv - shift + 0.5) * s - 0.5

    draw_pads(zoom, 'rgb8', rig, to_zoom(axes_uv), axes_ok, to_zoom(taxel_uv), taxel_ok, True, 0.5, names=False)
    pane = np.full((PANE, PANE, 3), 16, np.uint8)
    top, left = (PANE - zoom.shape[0]) // 2, (PANE - zoom.shape[1]) // 2
    pane[top : top + zoom.shape[0], left : left + zoom.shape[1]] = zoom
    cv2.putText(pane, f'{title} x{s:.1f}', (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (240, 240, 240), 1, cv2.LINE_AA)
    return pane


def draw_check(engine: OverlayEngine, rig: Rig, camera: str, pixels: np.ndarray, encoding: str,
               stamp_ns: int) -> tuple[np.ndarray, list[str]]:
    """Pad axes and taxels drawn on an RGB copy of the frame, next to a zoom onto each pad with every taxel index.

    :return: the RGB tile (frame at :data:`TILE_HEIGHT`, the pads' zooms beside it) and the problems found.
    """
    height, width = pixels.shape[:2]
    axes_pts = np.array([[0.0, 0.0, 0.0], [AXIS_M, 0, 0], [0, AXIS_M, 0], [0, 0, AXIS_M]])
    axes_uv, axes_ok = engine.project_pad_points(camera, width, height, stamp_ns, axes_pts)
    taxel_uv, taxel_ok = engine.project_pad_points(camera, width, height, stamp_ns, rig.sensor.positions)
    problems = []
    for p, pad in enumerate(rig.sensor.pads):
        u, v = taxel_uv[p, :, 0], taxel_uv[p, :, 1]
        inside = taxel_ok[p] & (u >= 0) & (u < width) & (v >= 0) & (v < height)
        if not inside.all():
            problems.append(f'camera {camera!r}: pad {pad.name!r}: taxels {np.flatnonzero(~inside).tolist()} '
                            'are outside the image or behind the camera')
    rgb = to_rgb(pixels, encoding)
    # one zoom per pad, magnified so that the indices of neighbouring taxels do not overlap
    panes = []
    for p, pad in enumerate(rig.sensor.pads):
        box = crop_box(np.concatenate([axes_uv[p], taxel_uv[p]]), np.concatenate([axes_ok[p], taxel_ok[p]]), width, height)
        if box is not None:
            panes.append(zoom_pane(rgb, box, rig, axes_uv, axes_ok, taxel_uv, taxel_ok, f'{camera}, {pad.name}'))
    # the full frame: indices only where the taxels are far enough apart to read them
    d = taxel_uv[:, :, None] - taxel_uv[:, None, :]
    gaps = np.sqrt((d * d).sum(axis=-1))[:, ~np.eye(len(rig.sensor.positions), dtype=bool)]
    full_scale = max(0.35, min(width, height) / 1000)
    draw_pads(rgb, 'rgb8', rig, axes_uv, axes_ok, taxel_uv, taxel_ok, bool(gaps.size and gaps.min() > 14), full_scale)
    tile = cv2.resize(rgb, (round(width * TILE_HEIGHT / height), TILE_HEIGHT), interpolation=cv2.INTER_AREA)
    per_column = TILE_HEIGHT // PANE
    for k in range(0, len(panes), per_column):
        column = np.zeros((TILE_HEIGHT, PANE, 3), np.uint8)
        for j, pane in enumerate(panes[k : k + per_column]):
            column[j * PANE : (j + 1) * PANE] = pane
        tile = np.concatenate([tile, np.zeros((TILE_HEIGHT, 6, 3), np.uint8), column], axis=1)
    return tile, problems


def run(args: argparse.Namespace) -> int:
    cfg = CheckRigConfig(args.bag, args.rig, args.output)
    rig = recorded_cameras(load_rig(cfg.rig), bag_info(cfg.bag).topics, str(cfg.bag))
    if rig.robot.urdf is None:
        raise VtError(f'{rig.source.name}: robot.urdf: check-rig needs a URDF file')
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))
    engine.settings = dataclasses.replace(engine.settings, max_joint_age_ns=MAX_JOINT_AGE_NS)
    cameras = {cam.image_topic: cam for cam in rig.cameras}
    infos = {cam.info_topic: cam for cam in rig.cameras if cam.info_topic}
    done: dict[str, np.ndarray] = {}
    problems: list[str] = []
    waiting: dict[str, str] = {}
    for msg in open_bag(cfg.bag):
        if msg.topic == rig.robot.joint_state_topic:
            engine.joints.update_msg(msg.decode())
        elif msg.topic in infos:
            engine.set_intrinsics(infos[msg.topic].name, camera_info_to_intrinsics(msg.decode()))
        elif msg.topic in cameras and cameras[msg.topic].name not in done:
            cam = cameras[msg.topic]
            frame = decode_frame(msg.decode(), cam.compressed)
            try:
                tile, found = draw_check(engine, rig, cam.name, frame.pixels, frame.encoding, frame.stamp_ns)
            except (JointStateError, VtError) as exc:
                waiting[cam.name] = str(exc)
                continue
            done[cam.name] = tile
            problems += found
        if len(done) == len(rig.cameras):
            break
    missing = [cam.name for cam in rig.cameras if cam.name not in done]
    if not done:
        raise VtError(f'{cfg.bag}: no camera frame could be drawn ({waiting or "no camera topic of the rig"})')
    width = max(img.shape[1] for img in done.values())
    rows = [np.pad(img, ((0, 6), (0, width - img.shape[1]), (0, 0))) for img in done.values()]  # cameras one below the other
    write_png(cfg.output, np.concatenate(rows, axis=0)[:-6])
    for name in missing:
        problems.append(f'camera {name!r}: no frame drawn ({waiting.get(name, "topic not in the recording")})')
    for problem in problems:
        sys.stderr.write(f'check-rig: {problem}\n')
    sys.stdout.write(f'{cfg.output}: {", ".join(done)} ({len(problems)} problem(s))\n')
    return 3 if problems else 0
