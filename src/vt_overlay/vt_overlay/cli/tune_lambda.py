"""``vt-overlay tune-lambda``: propose lambda (and the binbars scale) so typical contact draws a visible arrow.

The paper tunes one scalar per sensor source (Section 3.1). From the recordings: every taxel
sample while its pad is in contact (|mean s| above the rig's ``overlay.threshold``), the 95th
percentile of |s_i| (multi_arrows) and of |mean s| (avg_arrow, binbars). For each camera, the
median depth of the pad centres and the focal length give lambda so that this reading draws an
arrow ``--pixels`` long: ``lambda = pixels * depth / (fx * p95)`` (sigma = 1). The rig's first
camera sets the proposal; every camera is listed. The binbars height (image fraction at |s| = 1)
is set so that the p95 pad mean draws a ``--pixels`` bar in the first camera. Prints a YAML
``overlay:`` snippet for the rig file.

Example:

    vt-overlay tune-lambda data/sample --rig config/rig/xarm7_d435.yaml --pixels 40
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics
from vt_msgs_py.errors import VtError
from vt_overlay.cli.replay import at_least
from vt_overlay.fast_cdr import recorded_joints, recorded_taxels
from vt_overlay.kinematics import JointStateError, RobotModel
from vt_overlay.normalize import Normalizer
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.replay_source import recorded_cameras, taxel_source
from vt_overlay.rig import Rig, load_rig

SUMMARY = 'propose lambda and the binbars scale from recordings'
#: FK is evaluated on every k-th JointState message for the depth statistics.
DEPTH_EVERY = 5


@dataclasses.dataclass(frozen=True)
class TuneConfig:
    bags: list[Path]
    rig: Path
    pixels: float
    scale: Path | None
    baseline_samples: int = 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bags', nargs='+', type=Path, metavar='BAGS', help='recordings with taxels and joint states')
    parser.add_argument('--rig', type=Path, required=True, help='rig YAML (pads, cameras, threshold)')
    parser.add_argument('--pixels', type=float, default=40.0, help='on-screen length of a typical contact arrow (default 40)')
    parser.add_argument('--scale', type=Path, help='scale file for recordings with only /vt/taxels/raw')
    parser.add_argument('--baseline-samples', type=at_least(0), default=0, metavar='K',
                        help='subtract the mean of the first K raw samples of each recording (raw recordings '
                             'without a baseline, as for replay); default 0')


def _taxel_source(rig: Rig, bag: Path, scale: Path | None, baseline_samples: int = 0) -> tuple[str, Normalizer | None]:
    """Replay's taxel source (:func:`vt_overlay.replay_source.taxel_source`); tuning needs taxels.

    The recording's camera types are checked against the rig's too (as replay does), so a rig
    that replay would refuse is not tuned either.
    """
    topics = bag_info(bag).topics
    recorded_cameras(rig, topics, str(bag))
    source = taxel_source(rig, topics, str(bag), scale, baseline_samples)
    if source.topic is None:
        raise VtError(f'{bag}: no {rig.sensor.taxel_topic} (or its /raw with a scale file) to tune from')
    return source.topic, source.normalizer()


def collect(cfg: TuneConfig, rig: Rig) -> tuple[np.ndarray, np.ndarray, dict[str, list[float]], dict[str, tuple[float, int]]]:
    """Contact |s_i|, contact |mean s|, per camera pad depths (m), per camera (fx, image height)."""
    assert rig.robot.urdf is not None
    robot = RobotModel.from_file(rig.robot.urdf)
    taxel_norms: list[np.ndarray] = []
    mean_norms: list[np.ndarray] = []
    depths: dict[str, list[float]] = {cam.name: [] for cam in rig.cameras}
    optics: dict[str, tuple[float, int]] = {}
    infos = {cam.info_topic: cam for cam in rig.cameras if cam.info_topic}
    for bag in cfg.bags:
        engine = OverlayEngine(rig, robot)
        topic, normalizer = _taxel_source(rig, bag, cfg.scale, cfg.baseline_samples)
        joint_messages = 0
        for msg in open_bag(bag):
            if msg.topic == topic:
                frame = recorded_taxels(msg)
                frame = normalizer(frame) if normalizer is not None else frame
                if frame is None:
                    continue
                norms = np.linalg.norm(frame.readings, axis=-1)
                means = np.linalg.norm(frame.readings.mean(axis=1), axis=-1)
                contact = means > rig.overlay.threshold
                taxel_norms.append(norms[contact].reshape(-1))
                mean_norms.append(means[contact])
            elif msg.topic == rig.robot.joint_state_topic:
                joints = recorded_joints(msg)
                engine.joints.update(joints.names, joints.positions.tolist(), joints.stamp_ns)
                joint_messages += 1
                if joint_messages % DEPTH_EVERY == 0:
                    _depths(engine, rig, joints.stamp_ns, depths)
            elif msg.topic in infos:
                intr = camera_info_to_intrinsics(msg.decode())
                optics[infos[msg.topic].name] = (float(intr.K[0, 0]), int(intr.height))
    for cam in rig.cameras:
        if cam.name not in optics and cam.intrinsics is not None:
            optics[cam.name] = (float(cam.intrinsics.K[0, 0]), cam.intrinsics.height)
    empty = np.zeros(0)
    return (np.concatenate(taxel_norms) if taxel_norms else empty, np.concatenate(mean_norms) if mean_norms else empty,
            depths, optics)


def _depths(engine: OverlayEngine, rig: Rig, stamp_ns: int, depths: dict[str, list[float]]) -> None:
    try:
        placements = engine.placements(stamp_ns)
    except JointStateError:
        return  # the other joints have not arrived yet
    for cam in rig.cameras:
        cam_m_base = engine.cam_M_base(cam.name, placements)
        for pad in rig.sensor.pads:
            centre = cam_m_base @ placements[engine.frames.index[pad.link]] @ pad.link_M_pad
            depths[cam.name].append(float(centre[2, 3]))


def run(args: argparse.Namespace) -> int:
    cfg = TuneConfig(list(args.bags), args.rig, float(args.pixels), args.scale, args.baseline_samples)
    if not cfg.pixels > 0:
        raise VtError(f'--pixels: {cfg.pixels} must be positive')
    rig = load_rig(cfg.rig)
    if rig.robot.urdf is None:
        raise VtError(f'{rig.source.name}: robot.urdf: tune-lambda needs a URDF file')
    taxels, means, depths, optics = collect(cfg, rig)
    if taxels.size == 0:
        raise VtError(f'no contact in {len(cfg.bags)} recording(s): no pad mean above threshold {rig.overlay.threshold}')
    p95_taxel, p95_mean = float(np.percentile(taxels, 95)), float(np.percentile(means, 95))
    lines = [f'# tune-lambda: {len(cfg.bags)} recording(s), {means.size} pad samples in contact'
             f' (|mean s| > {rig.overlay.threshold:g}); p95 |s_i| = {p95_taxel:.3f}, p95 |mean s| = {p95_mean:.3f}']
    proposal = None
    for cam in rig.cameras:
        if not depths[cam.name] or cam.name not in optics:
            lines.append(f'# camera {cam.name}: no depth or focal length (no joint states or CameraInfo)')
            continue
        depth = float(np.median(depths[cam.name]))
        fx, _ = optics[cam.name]
        lam = cfg.pixels * depth / (fx * p95_taxel)
        lines.append(f'# camera {cam.name}: pads at {depth:.3f} m, fx {fx:.1f} px -> lambda {lam:.5f}'
                     f' ({cfg.pixels:g} px at p95 |s_i|), avg_arrow lambda {cfg.pixels * depth / (fx * p95_mean):.5f}')
        proposal = proposal or (cam.name, lam)
    if proposal is None:
        raise VtError('no camera has both joint states and intrinsics in the recordings')
    first = rig.cameras[0].name
    height = optics.get(first, (0.0, 0))[1]
    bars = min(1.0, cfg.pixels / (height * p95_mean)) if height else rig.overlay.binbars.height
    lines += ['overlay:', f'  lambda: {proposal[1]:.5f}   # from camera {proposal[0]}',
              f'  binbars: {{height: {bars:.3f}}}   # {cfg.pixels:g} px bar at p95 |mean s| in camera {first}']
    sys.stdout.write('\n'.join(lines) + '\n')
    return 0
