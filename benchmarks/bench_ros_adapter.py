"""Cost of crossing the ROS boundary with a 640x480 bgr8 Image, beside a naive per-element conversion.

What is timed, per image, on one core:

* publish direction: a typestore ``sensor_msgs/msg/Image`` (what our nodes build) converted to the
  rclpy message class by :func:`vt_runtime.rclpy_messages.to_rclpy`, which hands ``data`` over as an
  ``array.array('B')`` filled in one copy; the naive converter assigns every field itself and
  ``data`` as a list of ints, which rosidl's setter checks element by element (as
  ``rosidl_generator_py``'s generated ``data`` setter does) before it builds its array;
* receive direction: an rclpy Image (``data`` an ``array.array``, as rclpy delivers it) viewed as
  an (H, W, 3) array by :func:`vt_msgs_py.convert.image_to_numpy` (zero-copy), beside the naive
  ``np.array(list(msg.data))``.

rclpy cannot be installed here: the message classes are those of the rclpy test double
(``src/vt_runtime/test/rclpy_double``), which mirror rosidl_generator_py's setters (type checks,
``array.array`` fast path). On a ROS machine the generated classes behave the same way, so the
ratio carries over; the absolute numbers depend on the machine. Median and p99 over repeats.

    .venv/bin/python benchmarks/bench_ros_adapter.py [--repeats 200] [--naive-repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src' / 'vt_runtime' / 'test' / 'rclpy_double'))

import builtin_interfaces.msg  # noqa: E402 - the rclpy test double, put on sys.path above
import sensor_msgs.msg  # noqa: E402
import std_msgs.msg  # noqa: E402

from vt_msgs_py.convert import image_to_numpy, numpy_to_image  # noqa: E402
from vt_runtime.rclpy_messages import to_rclpy  # noqa: E402

WIDTH, HEIGHT = 640, 480


def naive_to_rclpy(msg: Any) -> Any:
    """The hand-written converter: every field by hand, ``data`` as a list of Python ints."""
    out = sensor_msgs.msg.Image()
    out.header = std_msgs.msg.Header(
        stamp=builtin_interfaces.msg.Time(sec=int(msg.header.stamp.sec), nanosec=int(msg.header.stamp.nanosec)),
        frame_id=str(msg.header.frame_id))
    out.height, out.width, out.step = int(msg.height), int(msg.width), int(msg.step)
    out.encoding, out.is_bigendian = str(msg.encoding), int(msg.is_bigendian)
    out.data = [int(v) for v in msg.data]
    return out


def naive_to_numpy(msg: Any) -> np.ndarray:
    """The hand-written reader: a list of the bytes, then an array."""
    return np.array(list(msg.data), dtype=np.uint8).reshape(msg.height, msg.width, 3)


def timings(function: Callable[[], Any], repeats: int) -> list[float]:
    """Seconds per call, after one untimed warm-up call."""
    function()
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        out.append(time.perf_counter() - start)
    return out


def p99(values: list[float]) -> float:
    return float(np.percentile(values, 99))


def say(line: str) -> None:
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=200, help='timed conversions of ours (median, p99)')
    parser.add_argument('--naive-repeats', type=int, default=5, help='timed conversions of the naive baseline')
    args = parser.parse_args()

    pixels = np.random.default_rng(0).integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    ours_msg = numpy_to_image(pixels, 'bgr8', stamp_ns=1_700_000_000_123_456_789, frame_id='camera_optical')
    converted = to_rclpy(ours_msg, sensor_msgs.msg.Image)
    assert converted == naive_to_rclpy(ours_msg), 'the two converters disagree'
    assert np.array_equal(image_to_numpy(converted), naive_to_numpy(converted)), 'the two readers disagree'
    assert np.array_equal(image_to_numpy(converted), pixels)

    rows = (
        ('typestore Image -> rclpy Image (publish)',
         timings(lambda: to_rclpy(ours_msg, sensor_msgs.msg.Image), args.repeats),
         timings(lambda: naive_to_rclpy(ours_msg), args.naive_repeats)),
        ('rclpy Image -> numpy (receive)',
         timings(lambda: image_to_numpy(converted), args.repeats),
         timings(lambda: naive_to_numpy(converted), args.naive_repeats)),
    )
    say(f'{WIDTH}x{HEIGHT} bgr8 Image ({WIDTH * HEIGHT * 3:,} bytes), rclpy test-double message classes, '
        f'one core; ours: {args.repeats} repeats, naive: {args.naive_repeats}')
    say(f"{'conversion':<42}{'ours p50 ms':>12}{'ours p99 ms':>12}{'naive p50 ms':>14}{'naive p99 ms':>14}"
        f"{'speed-up':>10}")
    for label, ours, naive in rows:
        speedup = statistics.median(naive) / statistics.median(ours)
        say(f'{label:<42}{statistics.median(ours) * 1e3:>12.3f}{p99(ours) * 1e3:>12.3f}'
            f'{statistics.median(naive) * 1e3:>14.1f}{p99(naive) * 1e3:>14.1f}{speedup:>9.0f}x')


if __name__ == '__main__':
    main()
