"""``vt-overlay check-rig``: draw every pad's axes and taxel indices on a recorded frame of every camera.

A wrong mount (``xyz``/``rpy`` of a pad or camera), a swapped pad or a bad calibration shows at
once: each pad's frame is drawn as x (red, towards the fingertip), y (green) and z (blue,
towards the grasped object), 2 cm long, and every taxel carries its index i = r * cols + c, in
the pad's colour. The first frame of each camera with joint states around it is used; the
cameras are tiled side by side into one PNG. Exit status 3 when a taxel lies outside an image
or behind a camera (the PNG is still written).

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

from vt_msgs_py.bag import open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics
from vt_msgs_py.errors import VtError
from vt_overlay.canvas import Canvas, Layer
from vt_overlay.contact_sheet import write_png
from vt_overlay.image_io import decode_frame
from vt_overlay.kinematics import JointStateError, RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.replay import to_rgb_thumbnail
from vt_overlay.rig import Rig, load_rig

SUMMARY = "draw pad axes and taxel indices on a recorded frame of every camera"
AXIS_M = 0.02
AXIS_RGB = ((255, 40, 40), (40, 220, 40), (60, 110, 255))
#: joints may lag a frame by this much in the recording before the frame is used anyway.
MAX_JOINT_AGE_NS = 500_000_000


@dataclasses.dataclass(frozen=True)
class CheckRigConfig:
    bag: Path
    rig: Path
    output: Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, help='rosbag2 folder or .mcap with the camera, camera_info and joint topics')
    parser.add_argument('--rig', type=Path, required=True, help='rig YAML to check')
    parser.add_argument('-o', '--output', type=Path, required=True, help='PNG to write (cameras side by side)')


def draw_check(engine: OverlayEngine, rig: Rig, camera: str, pixels: np.ndarray, encoding: str,
               stamp_ns: int) -> tuple[np.ndarray, list[str]]:
    """Pad axes and taxel indices drawn on ``pixels`` in place; returns it and the problems found."""
    height, width = pixels.shape[:2]
    axes_pts = np.array([[0.0, 0.0, 0.0], [AXIS_M, 0, 0], [0, AXIS_M, 0], [0, 0, AXIS_M]])
    axes_uv, axes_ok = engine.project_pad_points(camera, width, height, stamp_ns, axes_pts)
    taxel_uv, taxel_ok = engine.project_pad_points(camera, width, height, stamp_ns, rig.sensor.positions)
    canvas = Canvas(pixels, encoding)
    layer = Layer(1.0)
    problems = []
    scale = max(0.35, min(width, height) / 1000)
    for p, pad in enumerate(rig.sensor.pads):
        for a in range(3):
            if axes_ok[p, 0] and axes_ok[p, a + 1]:
                layer.polylines(np.stack([axes_uv[p, 0], axes_uv[p, a + 1]])[None], canvas.color(AXIS_RGB[a]), 2)
        colour = canvas.color(pad.color)
        inside = taxel_ok[p] & (taxel_uv[p, :, 0] >= 0) & (taxel_uv[p, :, 0] < width) & (taxel_uv[p, :, 1] >= 0) & (taxel_uv[p, :, 1] < height)
        for i in range(len(rig.sensor.positions)):
            if taxel_ok[p, i]:
                layer.discs(taxel_uv[p, i][None], 1.5, colour)
                layer.text(taxel_uv[p, i, 0] + 2, taxel_uv[p, i, 1] - 2, str(i), colour, scale)
        if axes_ok[p, 0]:
            layer.text(axes_uv[p, 0, 0] + 6, axes_uv[p, 0, 1] + 14, pad.name, colour, scale * 1.3)
        if not inside.all():
            problems.append(f'camera {camera!r}: pad {pad.name!r}: taxels {np.flatnonzero(~inside).tolist()} '
                            'are outside the image or behind the camera')
    canvas.blend(layer)
    return pixels, problems


def run(args: argparse.Namespace) -> int:
    cfg = CheckRigConfig(args.bag, args.rig, args.output)
    rig = load_rig(cfg.rig)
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
                pixels, found = draw_check(engine, rig, cam.name, frame.pixels, frame.encoding, frame.stamp_ns)
            except (JointStateError, VtError) as exc:
                waiting[cam.name] = str(exc)
                continue
            done[cam.name] = to_rgb_thumbnail(pixels, frame.encoding, pixels.shape[1])
            problems += found
        if len(done) == len(rig.cameras):
            break
    missing = [cam.name for cam in rig.cameras if cam.name not in done]
    if not done:
        raise VtError(f'{cfg.bag}: no camera frame could be drawn ({waiting or "no camera topic of the rig"})')
    height = max(img.shape[0] for img in done.values())
    tiles = [cv2.resize(img, (round(img.shape[1] * height / img.shape[0]), height)) for img in done.values()]
    write_png(cfg.output, np.concatenate(tiles, axis=1))
    for name in missing:
        problems.append(f'camera {name!r}: no frame drawn ({waiting.get(name, "topic not in the recording")})')
    for problem in problems:
        sys.stderr.write(f'check-rig: {problem}\n')
    sys.stdout.write(f'{cfg.output}: {", ".join(done)} ({len(problems)} problem(s))\n')
    return 3 if problems else 0
