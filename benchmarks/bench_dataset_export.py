"""Dataset export throughput: ``vt_dataset.export`` on one core and on all cores, beside a naive exporter.

Recordings like ``data/sample`` are generated with ``scripts/make_sample_recording.py`` (the paper's
rig: 640x480 rgb8 external camera and a 424x240 JPEG wrist camera at 15 Hz, joints at 100 Hz, raw
and normalized taxels at 50 Hz), one seed each, into a memory-backed folder. Each is exported as
LeRobot v2.1 for every ``--variants`` entry (raw taxels normalized with the sample's scale file):

* ``ours, 1 core``: ``export(..., jobs=1)``: scan, then each frame decoded once, drawn per variant
  through the replay adapter, letterboxed, streamed to ffmpeg (libx264) and parquet;
* ``ours, all cores``: ``jobs=os.cpu_count()`` worker processes (one recording each);
* ``naive``: the obvious single-process exporter: decode every message of a recording into memory,
  draw every camera frame for every variant as it arrives, letterbox the frames each 10 Hz tick
  needs, then write each video with ``imageio.v2.mimwrite`` and the parquet with pyarrow.

Throughput is dataset frames per second: one frame = one 10 Hz step of one variant's dataset (its
two 224x224 images, state and action). Reported: the median and the best of ``--repeats`` wall-clock
runs (the machine may be shared; the best is the least disturbed), and the CPU time per frame of
this process and its children (ffmpeg encoders, pool workers) = frames per core-second. Even with
``jobs=1`` the ffmpeg encoders run beside the Python process, so "1 core" is one worker, not one CPU.
Ours does work the naive one skips: LeRobot's per-episode image statistics, the JPEG re-encode of
drawn wrist frames (what the robot's policy receives), constant memory (frames streamed to ffmpeg),
and the replay release rule.

    .venv/bin/python benchmarks/bench_dataset_export.py [--recordings 4] [--duration 6] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from openpi_client.image_tools import resize_with_pad

from vt_dataset.export import ExportOptions, export, scan_one
from vt_msgs_py.bag import open_bag
from vt_msgs_py.convert import camera_info_to_intrinsics, compressed_to_numpy, image_to_numpy, taxels_to_numpy
from vt_msgs_py.scale_file import load_scale
from vt_overlay.kinematics import RobotModel
from vt_overlay.normalize import Normalizer
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.rig import load_rig

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'
SCALE = ROOT / 'data' / 'sample' / 'scale.yaml'
MAKE_SAMPLE = ROOT / 'scripts' / 'make_sample_recording.py'
TASK = 'pick up the red cube'


def make_recordings(folder: Path, count: int, duration: float) -> list[Path]:
    paths = []
    for seed in range(count):
        path = folder / f'rec_{seed}'
        subprocess.run([sys.executable, str(MAKE_SAMPLE), '-o', str(path), '--seed', str(seed),
                        '--duration', str(duration)], check=True, stdout=subprocess.DEVNULL)
        paths.append(path)
    return paths


def naive_export(paths: list[Path], out: Path, options: ExportOptions) -> int:
    """Everything in memory, every frame drawn, one process; returns the dataset frames written."""
    rig = load_rig(RIG)
    robot = RobotModel.from_file(rig.robot.urdf)
    names = [p.name for p in rig.sensor.pads]
    _, scale = load_scale(SCALE, names, rig.sensor.taxels_per_pad)
    cams = {c.image_topic: c for c in rig.cameras}
    infos = {c.info_topic: c.name for c in rig.cameras}
    written = 0
    for index, path in enumerate(paths):
        scan = scan_one(options, str(path))  # the same ticks, trajectory and frame choice as ours
        assert not isinstance(scan, str), scan
        engine = OverlayEngine(rig, robot)
        normalizer = Normalizer(scale, names)
        drawn: dict[str, list[dict[str, np.ndarray]]] = {t: [] for t in cams}
        messages = [(m.topic, m.decode()) for m in open_bag(path)]  # the whole recording, decoded
        for topic, decoded in messages:
            if topic == rig.robot.joint_state_topic:
                engine.joints.update_msg(decoded)
            elif topic == '/vt/taxels/raw':
                frame = normalizer(taxels_to_numpy(decoded))
                if frame is not None:
                    engine.add_taxels(frame)
            elif topic in infos:
                engine.set_intrinsics(infos[topic], camera_info_to_intrinsics(decoded))
            elif topic in cams:
                cam = cams[topic]
                pixels = compressed_to_numpy(decoded) if cam.compressed else np.array(image_to_numpy(decoded))
                encoding = 'bgr8' if cam.compressed else decoded.encoding
                stamp = decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec
                variants = {}
                for variant in options.variants:
                    image = pixels.copy()
                    engine.render(cam.name, image, encoding, stamp, variant)
                    variants[variant] = cv2.cvtColor(image, cv2.COLOR_BGR2RGB) if encoding == 'bgr8' else image
                drawn[topic].append(variants)
        kept = scan.kept
        for variant in options.variants:
            root = out / variant
            for key, topic in (('image', rig.cameras[0].image_topic), ('wrist_image', rig.cameras[1].image_topic)):
                frames = [resize_with_pad(drawn[topic][k][variant], 224, 224) for k in scan.frames[topic][kept]]
                video = root / f'videos/chunk-000/{key}/episode_{index:06d}.mp4'
                video.parent.mkdir(parents=True, exist_ok=True)
                imageio.mimwrite(video, frames, fps=10, codec='libx264', macro_block_size=1,
                                 output_params=['-g', '2', '-crf', '30'])
            n = kept.stop - kept.start
            table = pa.table({'state': pa.array(list(scan.trajectory.positions[kept])),
                              'frame_index': pa.array(np.arange(n))})
            parquet = root / f'data/chunk-000/episode_{index:06d}.parquet'
            parquet.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(table, parquet)
            written += n
    return written


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def measure(run, repeats: int, work: Path, name: str) -> tuple[list[float], float, int]:
    """Wall times of ``repeats`` runs, CPU seconds of the last, dataset frames written."""
    walls, cpu, frames = [], 0.0, 0
    for r in range(repeats):
        out = work / f'{name}_{r}'
        c0, t0 = _cpu(), time.perf_counter()
        frames = run(out)
        walls.append(time.perf_counter() - t0)
        cpu = _cpu() - c0
        shutil.rmtree(out, ignore_errors=True)
    return walls, cpu, frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--recordings', type=int, default=4, help='recordings to export (default 4)')
    parser.add_argument('--duration', type=float, default=6.0, help='seconds per recording (default 6)')
    parser.add_argument('--variants', default='avg_arrow,multi_arrows', help='variants exported (default 2)')
    parser.add_argument('--repeats', type=int, default=3, help='runs per measurement (default 3)')
    args = parser.parse_args()
    variants = tuple(v for v in args.variants.split(',') if v)
    options = ExportOptions(str(RIG), variants=variants, scale=str(SCALE), task=TASK)
    shm = Path('/dev/shm')
    work = Path(tempfile.mkdtemp(prefix='dataset-export-bench-', dir=shm if shm.is_dir() else None))
    cores = os.cpu_count() or 1
    try:
        paths = make_recordings(work, args.recordings, args.duration)

        def ours(jobs: int):
            def run(out: Path) -> int:
                export(paths, options, out, jobs=jobs, progress=False)
                return sum(_lengths(out / variants[0])) * len(variants)
            return run

        export(paths[:1], options, work / 'warm', jobs=1, progress=False)  # imports, URDF, ffmpeg start
        results = {
            'ours, 1 core': measure(ours(1), args.repeats, work, 'one'),
            f'ours, {cores} cores': measure(ours(cores), args.repeats, work, 'all'),
            'naive, 1 process': measure(lambda out: naive_export(paths, out, options), args.repeats, work, 'naive'),
        }
        out = sys.stdout
        out.write(f'dataset export: {args.recordings} recordings x {args.duration:g} s (data/sample-like), '
                  f'variants {",".join(variants)}, LeRobot v2.1, {cores} cores, {work}\n')
        out.write(f'{"":20s} {"frames":>7s} {"median fr/s":>12s} {"best fr/s":>10s} {"CPU ms/frame":>13s} '
                  f'{"fr/CPU-s":>9s}\n')
        for name, (walls, cpu, frames) in results.items():
            out.write(f'{name:20s} {frames:7d} {frames / statistics.median(walls):12.1f} {frames / min(walls):10.1f} '
                      f'{cpu / frames * 1e3:13.1f} {frames / cpu:9.1f}\n')
        one = results['ours, 1 core']
        naive = results['naive, 1 process']
        out.write(f'ours 1 core / naive (median wall) = {statistics.median(one[0]) / statistics.median(naive[0]):.2f}; '
                  f'speed-up with {cores} cores = '
                  f'{statistics.median(one[0]) / statistics.median(results[f"ours, {cores} cores"][0]):.2f}\n')
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _lengths(root: Path) -> list[int]:
    import json

    return [json.loads(line)['length'] for line in (root / 'meta/episodes.jsonl').read_text().splitlines()]


if __name__ == '__main__':
    main()
