"""Replay marginal cost per camera frame: ours beside a plain copy, the I/O floor and two naive replays, one run.

A synthetic recording is written to a memory-backed folder (/dev/shm when it exists): 640x480
rgb8 Images at 30 Hz (a moving scene with sensor noise) with CameraInfo, the arm's and the gripper's JointStates in separate
messages at 100 Hz, normalized 2x9 TaxelArrays at 100 Hz (rosbag2 layout, zstd chunks as the
recorder writes them). Five ways to process it, each writing a new bag:

* copy: read every message and write it back unchanged (``write_raw``), with our writer's default
  chunks: the baseline of the 1.5 x target;
* floor: the copy, plus every camera frame written a second time as its "overlay" (nothing
  drawn), in the chunks replay writes: what no overlay replay on our bag I/O can go below, since
  it writes the same messages (not a target; it shows how much of a replay the bag I/O is);
* ours: ``vt_overlay.replay`` with multi_arrows (all input topics copied, the overlay topic added);
* naive: the replay as a lab writes it first, the baseline of the 0.7 x target: mcap's own ROS 2
  libraries (mcap-ros2-support's ``read_ros2_messages`` and ``Writer``) decode every message and
  encode it again, each frame is drawn on a full-frame layer that ``cv2.addWeighted`` blends over
  the frame (the frame benchmark's naive approach), and the overlay is a new Image message;
* naive_our_io: the same naive replay on our bag reader and writer, so that only decoding and the
  full-frame blend differ from ours (for information: our bag I/O is most of any replay's cost,
  and it is ours, so this ratio cannot go far below floor / naive_our_io).

The marginal cost per frame is (time for 2N frames - time for N frames) / N, so start-up
(imports, URDF, first chunk) cancels out. Times are this process's CPU time, in ``--repeats``
rounds that run all five one after the other (so that load on a shared machine hits all alike;
in a balanced order, :data:`ORDERS`), each right after an untimed run of its own (so that it is
timed in the heap it leaves itself, not in the one the approach before it left); the medians
over rounds are printed. The process keeps freed frame-sized buffers
(:func:`vt_overlay.replay_runner.steady_allocator`, as ``vt-overlay replay`` does): otherwise
page faults add 10-30 % and most of the spread, differently for each approach. Targets
(issue 4): ours <= 1.5 x copy and <= 0.7 x naive. The last line says how often other tasks
took the core during the rounds (:mod:`contention`): the ratios read worse on a busy machine.

    .venv/bin/python benchmarks/bench_overlay_replay.py [--frames 150] [--repeats 10]
"""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from contention import Contention

from vt_msgs_py.bag import BagWriter, open_bag
from vt_msgs_py.convert import (
    CameraIntrinsics,
    TaxelFrame,
    camera_info_to_intrinsics,
    dict_to_joint_state,
    image_to_numpy,
    intrinsics_to_camera_info,
    numpy_to_image,
    numpy_to_taxels,
    taxels_to_numpy,
)
from vt_overlay.canvas import Canvas, draw_op
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import OverlayEngine
from vt_overlay.renderers import RENDERERS
from vt_overlay.replay import ReplayJob, replay_job
from vt_overlay.replay_runner import steady_allocator
from vt_overlay.rig import load_rig

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'
IMAGE = '/camera/external/color/image_raw'
INFO = '/camera/external/color/camera_info'
Q_READY = np.array([0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0])
START = 1_700_000_000_000_000_000


def make_recording(folder: Path, frames: int) -> None:
    """``frames`` camera frames at 30 Hz with 100 Hz joints and taxels, in log-time order (``--compression`` chunks)."""
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.integers(0, 255, (480, 640, 3), dtype=np.uint8), (0, 0), 2)
    k = np.array([[616.82, 0, 321.82], [0, 616.61, 239.91], [0, 0, 1]])
    intrinsics = CameraIntrinsics(640, 480, k, np.zeros(5), 'plumb_bob', 'external')
    duration = int(frames * 1e9 / 30)
    events = [(i * 33_333_333, 'image') for i in range(frames)] + [(i * 10_000_000, 'fast') for i in range(duration // 10_000_000)]
    with BagWriter(folder, compression=COMPRESSION) as bag:
        for t, kind in sorted(events):
            stamp = START + t
            if kind == 'image':
                # a moving scene with sensor noise, so that no two frames share long byte runs (as on a camera)
                frame = np.roll(base, (t // 33_333_333) % 640, axis=1)
                frame = cv2.add(frame, rng.integers(0, 4, frame.shape, dtype=np.uint8))
                bag.write(IMAGE, numpy_to_image(frame, 'rgb8', stamp, 'external'), stamp + 12_000_000)
                bag.write(INFO, intrinsics_to_camera_info(intrinsics, stamp), stamp + 12_000_000)
                continue
            q = Q_READY + 0.05 * np.sin(t / 1e9 + np.arange(7))
            bag.write('/joint_states', dict_to_joint_state(dict(zip([f'joint{j}' for j in range(1, 8)], q.tolist(), strict=True)), stamp), stamp + 2_000_000)
            bag.write('/joint_states', dict_to_joint_state({'drive_joint': 0.3}, stamp), stamp + 2_000_000)
            readings = np.clip(rng.normal(0, 0.3, (2, 9, 3)), -1, 1)
            bag.write('/vt/taxels', numpy_to_taxels(readings, ['left', 'right'], True, stamp), stamp + 3_000_000)


COMPRESSION = 'zstd'
#: the order of the five approaches, round by round: a Williams design for five (two Latin squares),
#: so that over ten rounds each approach runs in every position twice and right after each of the
#: others twice
ORDERS = ((0, 1, 4, 2, 3), (1, 2, 0, 3, 4), (2, 3, 1, 4, 0), (3, 4, 2, 0, 1), (4, 0, 3, 1, 2),
          (3, 2, 4, 1, 0), (4, 3, 0, 2, 1), (0, 4, 1, 3, 2), (1, 0, 2, 4, 3), (2, 1, 3, 0, 4))


def copy(src: Path, dst: Path) -> None:
    with BagWriter(dst, compression=COMPRESSION) as bag:
        for msg in open_bag(src):
            bag.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)


def floor(src: Path, dst: Path) -> None:
    overlay = load_rig(RIG).cameras[0].overlay_topic
    with BagWriter(dst, compression=COMPRESSION, chunk_size=max(1 << 20, int(1.5 * 640 * 480 * 3))) as bag:
        for msg in open_bag(src):
            bag.write_raw(msg.topic, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)
            if msg.topic == IMAGE:
                bag.write_raw(overlay, msg.msgtype, msg.data, msg.log_time_ns, msg.publish_time_ns)


def ours(src: Path, dst: Path) -> None:
    replay_job(ReplayJob(src, {'multi_arrows': dst}, RIG, compression=COMPRESSION))


def _draw_naive(engine: OverlayEngine, frame: np.ndarray, stamp: int) -> None:
    """multi_arrows on a full-frame layer, then ``cv2.addWeighted`` over the whole frame (in place)."""
    view, _ = engine.frame_view('external', 640, 480, stamp)
    if view is None:
        return
    canvas = Canvas(frame, 'rgb8')
    for layer in RENDERERS['multi_arrows'](canvas, view, engine._render_settings):
        full = frame.copy()
        for _, ops in layer.groups:
            for op in ops:
                draw_op(full, op)
        cv2.addWeighted(full, layer.alpha, frame, 1.0 - layer.alpha, 0.0, dst=frame)


def naive_our_io(src: Path, dst: Path) -> None:
    """:func:`naive` on our bag reader and writer: only decoding and the full-frame blend differ from ours."""
    rig = load_rig(RIG)
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))
    overlay = rig.cameras[0].overlay_topic
    with BagWriter(dst, compression=COMPRESSION) as bag:
        for msg in open_bag(src):
            decoded = msg.decode()
            bag.write(msg.topic, decoded, msg.log_time_ns, msg.msgtype)
            if msg.topic == '/joint_states':
                engine.joints.update_msg(decoded)
            elif msg.topic == '/vt/taxels':
                engine.add_taxels(taxels_to_numpy(decoded))
            elif msg.topic == IMAGE:
                frame = np.array(image_to_numpy(decoded))
                stamp = decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec
                _draw_naive(engine, frame, stamp)
                bag.write(overlay, numpy_to_image(frame, 'rgb8', stamp, decoded.header.frame_id), msg.log_time_ns)


def naive(src: Path, dst: Path) -> None:
    """The obvious replay: mcap's own ROS 2 reader and writer decode and encode every message, each
    frame gets a full-frame layer + ``cv2.addWeighted``, and its overlay is a new Image message."""
    from mcap.writer import CompressionType
    from mcap_ros2.reader import read_ros2_messages
    from mcap_ros2.writer import Writer

    rig = load_rig(RIG)
    engine = OverlayEngine(rig, RobotModel.from_file(rig.robot.urdf))
    overlay = rig.cameras[0].overlay_topic
    dst.mkdir()
    with open(dst / f'{dst.name}_0.mcap', 'wb') as out:
        kind = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, 'none': CompressionType.NONE}[COMPRESSION]
        writer = Writer(out, compression=kind)
        schemas = {}
        for m in read_ros2_messages(next(src.glob('*.mcap'))):
            msg, topic = m.ros_msg, m.channel.topic
            schema = schemas.get(m.schema.name)
            if schema is None:
                schema = schemas[m.schema.name] = writer.register_msgdef(m.schema.name, m.schema.data.decode())
            writer.write_message(topic, schema, msg, m.log_time_ns, m.publish_time_ns)
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if topic == '/joint_states':
                engine.joints.update(list(msg.name), list(msg.position), stamp)
            elif topic == '/vt/taxels':
                forces = [(t.wrench.force.x, t.wrench.force.y, t.wrench.force.z) for t in msg.taxels]
                readings = np.array(forces).reshape(len(msg.pads), msg.taxels_per_pad, 3)
                frame_ids = [t.header.frame_id for t in msg.taxels[:: msg.taxels_per_pad]]
                engine.add_taxels(TaxelFrame(stamp, list(msg.pads), readings, msg.normalized, frame_ids))
            elif topic == INFO:
                engine.set_intrinsics('external', camera_info_to_intrinsics(msg))
            elif topic == IMAGE:
                frame = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, 3).copy()
                _draw_naive(engine, frame, stamp)
                image = {'header': {'stamp': {'sec': msg.header.stamp.sec, 'nanosec': msg.header.stamp.nanosec},
                                    'frame_id': msg.header.frame_id},
                         'height': msg.height, 'width': msg.width, 'encoding': msg.encoding, 'is_bigendian': 0,
                         'step': msg.step, 'data': frame.tobytes()}
                writer.write_message(overlay, schema, image, m.log_time_ns, m.publish_time_ns)
        writer.finish()


def timed(fn, src: Path, dst: Path) -> float:
    """CPU time (s) of this process for one run of ``fn`` (the output is removed afterwards)."""
    t0 = time.process_time()
    fn(src, dst)
    elapsed = time.process_time() - t0
    shutil.rmtree(dst)
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--frames', type=int, default=150, help='frames of the short recording (the long one has twice as many)')
    parser.add_argument('--repeats', type=int, default=10,
                        help='rounds; each round runs all five on both recordings (the medians over them are printed);'
                             ' a multiple of 10 balances the order of the approaches')
    parser.add_argument('--compression', default='zstd', choices=('zstd', 'lz4', 'none'),
                        help='chunk compression of the recording and of all five outputs (default zstd, as recorded)')
    args = parser.parse_args()
    global COMPRESSION
    COMPRESSION = args.compression
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    cv2.setNumThreads(1)
    # the synthetic recording has the rig's external camera only: replay's warning that the wrist
    # camera is missing would repeat for every run
    logging.getLogger('vt_overlay.replay_source').setLevel(logging.ERROR)
    steady = steady_allocator()  # as vt-overlay replay does; for all five alike
    shm = Path('/dev/shm')
    work = Path(tempfile.mkdtemp(prefix='overlay-replay-bench-', dir=shm if shm.is_dir() else None))
    try:
        short, long = work / 'short', work / 'long'
        make_recording(short, args.frames)
        make_recording(long, 2 * args.frames)
        ours(short, work / 'warm')  # imports, caches
        shutil.rmtree(work / 'warm')
        approaches = (copy, floor, ours, naive, naive_our_io)
        marginal: dict[str, list[float]] = {fn.__name__: [] for fn in approaches}
        with Contention() as contention:
            for r in range(args.repeats):  # interleaved, so that load from other processes hits all five alike
                for fn in [approaches[k] for k in ORDERS[r % len(ORDERS)]]:
                    # one untimed run first: an approach timed right after another inherits that one's heap
                    # (right after naive's decoded messages, a replay ran up to 1 ms a frame slower)
                    timed(fn, short, work / f'{fn.__name__}_warm_{r}')
                    t_long = timed(fn, long, work / f'{fn.__name__}_long_{r}')
                    t_short = timed(fn, short, work / f'{fn.__name__}_short_{r}')
                    marginal[fn.__name__].append((t_long - t_short) / args.frames * 1e3)
        med = {name: float(np.median(values)) for name, values in marginal.items()}

        def ratio(name: str) -> float:
            return float(np.median(np.divide(marginal['ours'], marginal[name])))

        out = sys.stdout
        out.write(f'replay marginal cost per 640x480 frame (multi_arrows, {args.frames} vs {2 * args.frames} frames,'
                  f' {COMPRESSION} outputs, CPU time, {args.repeats} interleaved rounds, steady allocator: {steady},'
                  f' {work}):\n')
        for name, ms in med.items():
            spread = ', '.join(f'{v:.2f}' for v in marginal[name])
            out.write(f'  {name:12s} median {ms:7.3f} ms/frame  (rounds: {spread})\n')
        out.write(f'  ours / copy  = {ratio("copy"):.3f} (median of rounds; target <= 1.5)\n')
        out.write(f'  ours / naive = {ratio("naive"):.3f} (median of rounds; target <= 0.7)\n')
        out.write(f'  ours / naive_our_io = {ratio("naive_our_io"):.3f} (median of rounds; for information:'
                  f' the I/O floor alone is {med["floor"] / med["naive_our_io"]:.2f} of it)\n')
        out.write(f'  beyond the floor: ours {med["ours"] - med["floor"]:.3f} ms,'
                  f' naive_our_io {med["naive_our_io"] - med["floor"]:.3f} ms per frame\n')
        out.write(f'  {contention.line()}\n')
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == '__main__':
    main()
