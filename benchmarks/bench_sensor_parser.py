"""vt1 parser throughput on one core, 2 pads x 9 taxels (124-byte frames), beside a naive parser.

What is timed: turning a byte stream into accepted samples (header checks, CRC, seq/time,
int16 readings -> float64 (P, N, 3) arrays) with :class:`vt_sensor_driver.protocols.vt1.Vt1Parser`,
fed the way a serial port delivers it: 4 KiB chunks (a busy 921600-baud link), one frame per
read (50 Hz, the driver's usual case) and, for reference, a clean stream and one with 5 %
garbage/bit-flipped frames. The naive baseline is the usual hand-written receiver: a per-byte
state machine that assembles a frame, then ``struct.unpack`` per field and per reading (with
the same C CRC, so the difference is the framing and decoding, not the checksum).

Target (issue 3): >= 50,000 frames/s per core. Printed: the median rate over repeats and the p99
of the per-frame cost of single reads (a slow read delays every frame it completes).

    .venv/bin/python benchmarks/bench_sensor_parser.py [--frames 20000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import binascii
import statistics
import struct
import sys
import time

import numpy as np

from vt_sensor_driver.protocols.vt1 import Vt1Parser, encode_frame

PADS, TAXELS = 2, 9
SIZE = 16 + 6 * PADS * TAXELS


class NaiveParser:
    """Per-byte state machine + struct.unpack per field: the baseline."""

    def __init__(self) -> None:
        self.state = 0
        self.frame = bytearray()
        self.samples: list[tuple[int, int, np.ndarray]] = []

    def feed(self, data: bytes) -> list[tuple[int, int, np.ndarray]]:
        out = []
        for byte in data:
            if self.state == 0:
                if byte == 0xA5:
                    self.state, self.frame = 1, bytearray([byte])
            elif self.state == 1:
                self.state = 2 if byte == 0x5A else (1 if byte == 0xA5 else 0)
                if self.state == 2:
                    self.frame.append(byte)
            else:
                self.frame.append(byte)
                if len(self.frame) == 6 and (self.frame[2] != 1 or self.frame[3] != PADS or self.frame[4] != TAXELS):
                    self.state = 0
                elif len(self.frame) == SIZE:
                    self.state = 0
                    (crc,) = struct.unpack('<H', self.frame[-2:])
                    if binascii.crc_hqx(bytes(self.frame[2:-2]), 0xFFFF) != crc:
                        continue
                    (seq,) = struct.unpack('<I', self.frame[6:10])
                    (device_time,) = struct.unpack('<I', self.frame[10:14])
                    values = [struct.unpack('<h', self.frame[14 + 2 * i : 16 + 2 * i])[0] for i in range(3 * PADS * TAXELS)]
                    out.append((seq, device_time, np.array(values, dtype=np.float64).reshape(PADS, TAXELS, 3)))
        return out


def make_stream(frames: int, faulty: float, seed: int = 0) -> tuple[bytes, int]:
    rng = np.random.default_rng(seed)
    parts, good = [], 0
    for i in range(frames):
        frame = bytearray(encode_frame(rng.integers(-2000, 2000, (PADS, TAXELS, 3)), i, i * 20_000))
        draw = rng.random()
        if draw < faulty / 2:
            frame[int(rng.integers(0, SIZE))] ^= 1 << int(rng.integers(0, 8))
        elif draw < faulty:
            parts.append(rng.integers(0, 256, 24, dtype=np.uint8).tobytes())
            good += 1
        else:
            good += 1
        parts.append(bytes(frame))
    return b''.join(parts), good


def chunks(stream: bytes, size: int) -> list[bytes]:
    return [stream[i : i + size] for i in range(0, len(stream), size)]


def measure(make_parser: type, pieces: list[bytes], expected: int, repeats: int) -> tuple[float, float]:
    """Median frames/s over the repeats, and the p99 of the cost per frame of single reads, microseconds.

    Each ``feed`` call is timed on its own; a read that completed k frames costs its time / k per
    frame (reads that completed none are folded into the next one that did).
    """
    rates, per_frame = [], []
    for repeat in range(repeats + 1):
        parser = make_parser(PADS, TAXELS) if make_parser is Vt1Parser else make_parser()
        count, carried, total = 0, 0.0, 0.0
        costs = []
        for piece in pieces:
            start = time.perf_counter()
            got = len(parser.feed(piece))
            elapsed = time.perf_counter() - start
            total += elapsed
            carried += elapsed
            if got:
                costs.append(carried / got)
                carried = 0.0
            count += got
        assert count == expected, f'{make_parser.__name__}: {count} samples, expected {expected}'
        if repeat:  # the first pass warms caches and is not counted
            rates.append(count / total)
            per_frame.extend(costs)
    return statistics.median(rates), float(np.percentile(per_frame, 99)) * 1e6


def say(line: str) -> None:
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--frames', type=int, default=20000, help='frames per stream')
    parser.add_argument('--repeats', type=int, default=7, help='timed repeats (median reported)')
    args = parser.parse_args()
    say(f'vt1 parser, {PADS} x {TAXELS} taxels ({SIZE}-byte frames), {args.frames} frames, '
          f'median of {args.repeats} repeats, one core')
    say(f"{'stream':<30}{'ours median':>14}{'ours p99':>11}{'naive median':>15}{'naive p99':>12}{'speed-up':>10}")
    say(f"{'':<30}{'frames/s':>14}{'us/frame':>11}{'frames/s':>15}{'us/frame':>12}")
    for label, faulty, size in (('clean, 4 KiB reads', 0.0, 4096), ('clean, one frame per read', 0.0, SIZE),
                                ('5 % faulty, 4 KiB reads', 0.05, 4096)):
        stream, good = make_stream(args.frames, faulty)
        pieces = chunks(stream, size)
        ours, ours_p99 = measure(Vt1Parser, pieces, good, args.repeats)
        naive, naive_p99 = measure(NaiveParser, pieces, good, max(1, args.repeats // 2))
        say(f'{label:<30}{ours:>14,.0f}{ours_p99:>11.1f}{naive:>15,.0f}{naive_p99:>12.1f}{ours / naive:>9.1f}x')
    say('target: >= 50,000 frames/s per core (ours, median)')


if __name__ == '__main__':
    main()
