"""Writing camera frames with their overlays: our MCAP writer beside mcap's own Writer, one run.

Each round writes ``--pairs`` frame + overlay pairs (rgb8 Images, a noisy moving scene; the
overlay differs by one drawn line) to a memory-backed file, the way ``vt-overlay replay`` writes
them: a chunk holds a frame and its overlay (chunk size 1.5 x the frame). Both writers compress with zstd at level 3; ours
gives each chunk a window covering it (:mod:`vt_msgs_py.bag.mcap_writer`), mcap's uses zstd's
default window (2 MiB). Printed per size: the median CPU time per pair over ``--repeats``
rounds and the bytes per pair, for both.

    .venv/bin/python benchmarks/bench_bag_writer.py [--pairs 40] [--repeats 5]
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import time
from collections.abc import Callable

import cv2
import numpy as np
from mcap.writer import CompressionType, Writer

from vt_msgs_py.bag.mcap_writer import McapWriter
from vt_overlay.replay_runner import steady_allocator

SIZES = ((640, 480), (1280, 720))


def frames(width: int, height: int, count: int) -> list[tuple[bytes, bytes]]:
    """``count`` (frame, overlay) byte pairs."""
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.integers(0, 255, (height, width, 3), dtype=np.uint8), (0, 0), 2)
    pairs = []
    for i in range(count):
        frame = cv2.add(np.roll(base, 7 * i, axis=1), rng.integers(0, 4, base.shape, dtype=np.uint8))
        overlay = frame.copy()
        cv2.line(overlay, (width // 4, height // 4), (width // 2, height // 3), (0, 255, 255), 3, cv2.LINE_AA)
        pairs.append((b'\x00\x01\x00\x00' + frame.tobytes(), b'\x00\x01\x00\x00' + overlay.tobytes()))
    return pairs


def write(make: Callable[[io.BytesIO], McapWriter | Writer], pairs: list[tuple[bytes, bytes]]) -> tuple[float, int]:
    """CPU seconds and bytes for writing ``pairs``, one chunk per pair."""
    out = io.BytesIO()
    t0 = time.process_time()
    writer = make(out)
    writer.start('ros2', 'bench')
    schema = writer.register_schema('sensor_msgs/msg/Image', 'ros2msg', b'')
    image = writer.register_channel('/camera/color/image_raw', 'cdr', schema, {})
    overlay = writer.register_channel('/camera/color/image_overlay', 'cdr', schema, {})
    for i, (frame, drawn) in enumerate(pairs):
        writer.add_message(image, i, frame, i, i)
        writer.add_message(overlay, i, drawn, i, i)
        writer.flush()
    writer.finish()
    return time.process_time() - t0, out.tell()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--pairs', type=int, default=40, help='frame + overlay pairs written per round')
    parser.add_argument('--repeats', type=int, default=5, help='rounds; each writes with both writers')
    args = parser.parse_args()
    if hasattr(os, 'sched_setaffinity'):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    steady = steady_allocator()
    sys.stdout.write(f'frame + overlay pairs written to MCAP, zstd level 3, one chunk per pair, CPU time,'
                     f' {args.pairs} pairs x {args.repeats} rounds, steady allocator: {steady}\n')
    for width, height in SIZES:
        pairs = frames(width, height, args.pairs)
        chunk_size = max(1 << 20, int(1.5 * len(pairs[0][0])))  # as vt-overlay replay sizes its chunks
        writers: dict[str, Callable[[io.BytesIO], McapWriter | Writer]] = {
            'ours': lambda out, size=chunk_size: McapWriter(out, 'zstd', chunk_size=size),
            'mcap': lambda out: Writer(out, chunk_size=sys.maxsize, compression=CompressionType.ZSTD),
        }
        times: dict[str, list[float]] = {name: [] for name in writers}
        sizes: dict[str, int] = {}
        for _ in range(args.repeats):  # interleaved, so that load hits both alike
            for name, make in writers.items():
                seconds, size = write(make, pairs)
                times[name].append(seconds / args.pairs * 1e3)
                sizes[name] = size // args.pairs
        med = {name: float(np.median(values)) for name, values in times.items()}
        raw = len(pairs[0][0]) + len(pairs[0][1])
        sys.stdout.write(f'  {width}x{height} ({raw / 1e6:.2f} MB raw per pair):\n')
        for name in writers:
            sys.stdout.write(f'    {name:4s}  median {med[name]:6.2f} ms/pair   {sizes[name] / 1e6:5.2f} MB/pair'
                             f'  (rounds: {", ".join(f"{v:.2f}" for v in times[name])})\n')
        sys.stdout.write(f'    ours / mcap: time {med["ours"] / med["mcap"]:.2f}, bytes {sizes["ours"] / sizes["mcap"]:.2f}\n')


if __name__ == '__main__':
    main()
