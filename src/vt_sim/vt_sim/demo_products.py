"""What the demo leaves behind besides the recording: an MP4 of the overlay and a contact sheet of variants.

Both are made after the run from the recording alone (streamed, constant memory), so they can be
remade from any recording of the sim graph.

* :func:`write_overlay_video`: the external camera's overlay topic as an H.264 MP4 (imageio-ffmpeg).
* :func:`write_contact_sheet`: the frame of strongest contact, drawn once per overlay variant with
  the overlay's own engine (:class:`vt_overlay.overlay_engine.OverlayEngine`, fed the recorded
  joint states and normalized taxels), tiled with labels into one PNG.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np

from vt_msgs_py.bag import open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics, image_to_numpy, stamp_to_ns, taxels_to_numpy
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.rig import VARIANTS, Rig

SHEET_VARIANTS = tuple(v for v in VARIANTS if v != 'none')


def write_overlay_video(bag: Path, topic: str, output: Path, fps: float = 15.0) -> int:
    """Encode every image of ``topic`` (rgb8/bgr8 Image) in ``bag`` to ``output`` (MP4); returns frames."""
    frames = 0
    with imageio.get_writer(output, fps=fps, codec='libx264', quality=7, macro_block_size=8) as writer:
        for message in open_bag(bag, topics=[topic]):
            msg = message.decode()
            rgb = image_to_numpy(msg)
            if msg.encoding == 'bgr8':
                rgb = rgb[..., ::-1]
            writer.append_data(np.ascontiguousarray(rgb))
            frames += 1
    return frames


def _peak_contact_stamp(bag: Path, taxel_topic: str) -> tuple[int | None, float]:
    best, best_value = None, 0.0
    for message in open_bag(bag, topics=[taxel_topic]):
        frame = taxels_to_numpy(message.decode())
        value = float(np.abs(frame.readings).mean())
        if value > best_value:
            best, best_value = frame.stamp_ns, value
    return best, best_value


def write_contact_sheet(bag: Path, rig: Rig, camera: str, output: Path) -> tuple[int | None, float]:
    """Tile the strongest-contact frame of ``camera`` drawn in every variant; returns (stamp, mean |s|)."""
    config = rig.camera(camera)
    peak, value = _peak_contact_stamp(bag, rig.sensor.taxel_topic)
    if peak is None:
        return None, 0.0
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))  # type: ignore[arg-type]
    chosen = None
    topics = [rig.robot.joint_state_topic, rig.sensor.taxel_topic, config.image_topic]
    if config.info_topic:
        topics.append(config.info_topic)
    for message in open_bag(bag, topics=topics):
        msg = message.decode()
        if message.topic == rig.robot.joint_state_topic:
            engine.joints.update_msg(msg)
        elif message.topic == rig.sensor.taxel_topic:
            engine.add_taxels(taxels_to_numpy(msg))
        elif message.topic == config.info_topic:
            engine.set_intrinsics(camera, camera_info_to_intrinsics(msg))
        elif chosen is None or abs(stamp_to_ns(msg.header.stamp) - peak) < abs(stamp_to_ns(chosen.header.stamp) - peak):
            chosen = msg
        if chosen is not None and stamp_to_ns(msg.header.stamp) > peak + 200_000_000:
            break  # a little past the peak: the taxel and joint histories around it are in
    if chosen is None:
        return None, 0.0
    base = image_to_numpy(chosen)
    stamp = stamp_to_ns(chosen.header.stamp)
    tiles = []
    for variant in ('none', *SHEET_VARIANTS):
        tile = np.ascontiguousarray(base.copy())
        status = engine.render(camera, tile, chosen.encoding, stamp, variant=variant) if variant != 'none' else None
        label = variant if status is None or status.drawn else f'{variant} (not drawn: {status.reason})'
        cv2.putText(tile, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 2, cv2.LINE_AA)
        cv2.putText(tile, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        tiles.append(tile)
    columns = 4
    while len(tiles) % columns:
        tiles.append(np.zeros_like(base))
    rows = [np.concatenate(tiles[i:i + columns], axis=1) for i in range(0, len(tiles), columns)]
    sheet = np.concatenate(rows, axis=0)
    if chosen.encoding == 'bgr8':
        sheet = sheet[..., ::-1]
    imageio.imwrite(output, sheet)
    return stamp, value
