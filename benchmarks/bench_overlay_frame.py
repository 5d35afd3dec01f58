"""Per-frame cost of the contact overlay: ours (regions only) beside the naive full-frame blend.

What is timed, per camera frame, on one core: time sync (nearest taxel sample, joint
interpolation at the image stamp), FK, the sensor-to-camera chain and projection, drawing and
blending (multi_arrows, 2 pads x 9 taxels, the paper's rig file). Each frame starts from a fresh
copy of the camera image (not timed), as a real frame arrives in new memory. The naive approach
does the same sync, FK, projection and the same primitives, but draws them on a full-frame copy
and ``cv2.addWeighted``-s the whole frame. Both run in one process, in alternating blocks of 100
frames (each in its steady state; load on a shared machine drifts over both alike), each with its
own engine over the same input sequence.

Targets (issue 4): 640x480 median <= 250 us and <= 0.4 x naive; 224x224 median <= 150 us.
Each result line is followed by how often other tasks took the core during it
(:mod:`contention`): the ratio reads worse on a busy machine.

    .venv/bin/python benchmarks/bench_overlay_frame.py [--frames 3000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np
from contention import Contention

from vt_msgs_py.convert import TaxelFrame
from vt_overlay.canvas import draw_op
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.renderers import RENDERERS
from vt_overlay.rig import load_rig

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'
Q_READY = np.array([0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0])
ARM = [f'joint{i}' for i in range(1, 8)]
FRAME_NS = 33_333_333


def naive_render(engine: OverlayEngine, camera: str, image: np.ndarray, encoding: str, stamp_ns: int) -> None:
    """Same geometry and primitives, drawn on a full-frame layer blended over the whole frame."""
    view, status = engine.frame_view(camera, image.shape[1], image.shape[0], stamp_ns)
    if view is None:
        return
    canvas = engine.cameras[camera].canvas
    if canvas is None:
        from vt_overlay.canvas import Canvas

        canvas = engine.cameras[camera].canvas = Canvas(image, encoding)
    canvas.image = image
    layers = RENDERERS['position_only' if status.markers_only else 'multi_arrows'](canvas, view, engine.settings.render_settings)
    for layer in layers:
        full = image.copy()
        for _, ops in layer.groups:
            for op in ops:
                draw_op(full, op)
        cv2.addWeighted(full, layer.alpha, image, 1.0 - layer.alpha, 0.0, dst=image)


def feed(engines: list[OverlayEngine], i: int, rng: np.random.Generator) -> int:
    """Inputs between frame i-1 and i: arm + gripper JointStates (separate messages) and 3 taxel samples."""
    t = i * FRAME_NS
    q = Q_READY + 0.05 * np.sin(0.01 * i + np.arange(7))
    grip = 0.3 + 0.2 * np.sin(0.02 * i)
    readings = [np.clip(rng.normal(0.0, 0.3, (2, 9, 3)), -1, 1) for _ in range(3)]
    for engine in engines:
        engine.joints.update(ARM, q.tolist(), t - 5_000_000)
        engine.joints.update(['drive_joint'], [grip], t - 2_000_000)
        for k, r in enumerate(readings):
            engine.add_taxels(TaxelFrame(t - 20_000_000 + k * 10_000_000, ('left', 'right'), r, True, ('l', 'r')))
    return t


#: frames per block; the approaches alternate block by block, the first WARMUP frames of a block are dropped.
BLOCK = 100
WARMUP = 10


def run(size: tuple[int, int], frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame times (us) of ours and of the naive approach, in alternating blocks of frames.

    Each approach runs in its own steady state (a block of consecutive frames, its first
    :data:`WARMUP` dropped), and the blocks alternate, so that load from other processes on a
    shared machine drifts over both alike. Both engines get the same inputs; every frame starts
    from a fresh copy of the image (untimed), as a real frame arrives in new memory.
    """
    rig = load_rig(RIG)
    engines = [OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf)) for _ in range(2)]
    rng = np.random.default_rng(0)
    width, height = size
    base = cv2.GaussianBlur(rng.integers(0, 255, (height, width, 3), dtype=np.uint8), (0, 0), 3)
    frame = np.empty_like(base)
    times: list[list[float]] = [[], []]
    i = 0
    for block in range(2 * max(1, frames // (BLOCK - WARMUP))):
        which = block % 2
        for k in range(BLOCK):
            t = feed(engines, i, rng)  # both engines see every input, in order
            i += 1
            np.copyto(frame, base)
            t0 = time.perf_counter()
            if which == 1:
                naive_render(engines[1], 'external', frame, 'rgb8', t)
            else:
                status = engines[0].render('external', frame, 'rgb8', t, 'multi_arrows')
            t1 = time.perf_counter()
            if which == 0 and (not status.drawn or status.markers_only):
                raise RuntimeError(f'benchmark frame not fully drawn: {status}')
            if k >= WARMUP:
                times[which].append(t1 - t0)
    ours, naive = (np.array(ts) * 1e6 for ts in times)
    return ours, naive


def say(line: str) -> None:
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--frames', type=int, default=3000, help='timed frames per approach and resolution')
    args = parser.parse_args()
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cv2.setNumThreads(1)
    targets = {(640, 480): 250.0, (224, 224): 150.0}
    say(f'overlay per-frame cost, multi_arrows, 2 pads x 9 taxels, one core, {args.frames} frames')
    for size, target in targets.items():
        with Contention() as contention:
            ours, naive = run(size, args.frames)
        mo, mn = float(np.median(ours)), float(np.median(naive))
        say(
            f'{size[0]}x{size[1]}: ours median {mo:7.1f} us (p99 {np.percentile(ours, 99):7.1f}) | '
            f'naive median {mn:7.1f} us (p99 {np.percentile(naive, 99):7.1f}) | ratio {mo / mn:.3f} | '
            f'target median <= {target:.0f} us' + (' and <= 0.4 x naive' if size == (640, 480) else '')
        )
        say(f'  {contention.line()}')


if __name__ == '__main__':
    main()
