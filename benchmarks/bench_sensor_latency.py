"""Byte-to-publish latency over a real pty at 50 Hz, and what device-time stamping buys.

The fake device (vt1, 2 x 9 taxels), in its own process as a real board is, writes each frame to
a pseudo-terminal and notes the write time (``time.monotonic_ns()`` just before ``os.write``;
the monotonic clock is shared by all processes); the driver node runs in the real-time
in-process executor exactly as ``vt-sensor record`` runs it, and an executor tap notes each
``/vt/taxels/raw`` publish time (the executor stamps a publish with its wall clock) and its
delivery. Latency = publish (or delivery) - write, over the same clock.

Stamp jitter: each published stamp minus the instant the device sampled that frame, minus the
median of that difference (a constant offset is irrelevant; its spread is what misaligns taxels
with camera frames). Two conditions: the bare pty, and a USB-like link where each frame leaves
the device 0..2 ms after it was sampled (``--latency-jitter``). The naive stamp is the receive
time (what a driver without a device clock stamps, and what AnySkin's wrapper would if it
stamped at all); ours is the device-time-corrected stamp.

The first latency row is the floor of the machine: the same child process and pty read by a
bare loop that only counts bytes (pyserial's select/read), so the driver's own share is the
difference between the rows.

Target (issue 3): byte-to-publish p99 <= 2 ms at 50 Hz.

    .venv/bin/python benchmarks/bench_sensor_latency.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.convert import stamp_to_ns
from vt_runtime.executor import Executor
from vt_sensor_driver.driver_node import DriverNode
from vt_sensor_driver.errors import TransportError
from vt_sensor_driver.fake_device import FakeDevice, Faults
from vt_sensor_driver.transport import SerialTransport

RATE_HZ = 50.0
FRAME_BYTES = 124


def child(link: str, seconds: float, jitter_s: float, ledger_path: str) -> None:
    """The fake device, in its own process as a real board is (no GIL shared with the driver)."""
    device = FakeDevice('vt1', 2, 9, rate_hz=RATE_HZ, faults=Faults(latency_jitter_s=jitter_s), link=link)
    device.open()
    Path(ledger_path + '.ready').write_text(device.path)
    while not Path(ledger_path + '.go').exists():
        time.sleep(0.01)
    device.start()
    time.sleep(seconds)
    device.stop_streaming()
    time.sleep(0.5)  # let the driver drain before the pty goes away
    np.savez(ledger_path, write=[r.write_ns for r in device.ledger], sample=[r.sample_ns for r in device.ledger])
    device.close()


def run(seconds: float, jitter_s: float, folder: Path) -> dict[str, np.ndarray]:
    ledger_path = str(folder / f'ledger_{jitter_s}')
    link = str(folder / f'tty_{jitter_s}')
    process = subprocess.Popen([sys.executable, __file__, '--child', link, str(seconds), str(jitter_s), ledger_path])
    while not Path(ledger_path + '.ready').exists():
        if process.poll() is not None:
            raise RuntimeError('fake device process failed')
        time.sleep(0.01)
    wall_minus_mono = time.time_ns() - time.monotonic_ns()  # CLOCK_MONOTONIC is shared by processes
    published: list[tuple[int, int, int]] = []  # (header stamp, publish time, delivery time), wall ns

    def tap(topic: str, msg_type: str, msg: Any, stamp_ns: int) -> None:
        if topic == '/vt/taxels/raw':
            published.append((stamp_to_ns(msg.header.stamp), stamp_ns, time.time_ns()))

    with Executor(realtime=True) as executor:
        executor.add_tap(tap)
        node = executor.spawn(DriverNode, 'driver_node', parameters={'port': link, 'baseline_samples': 0})
        if not executor.spin_until(lambda: node.reader.connected, 5.0):
            raise RuntimeError('driver did not connect to the fake device')
        Path(ledger_path + '.go').write_text('')
        executor.spin_until(lambda: process.poll() is not None, seconds + 10.0)
        node.reader.stop()
    ledger = np.load(ledger_path + '.npz')
    if len(published) != len(ledger['write']):
        raise RuntimeError(f"{len(published)} published for {len(ledger['write'])} sent: frames lost on a clean pty")
    stamps, publish, delivery = (np.array(column, dtype=np.int64) for column in zip(*published, strict=True))
    write = ledger['write'] + wall_minus_mono
    sampled = ledger['sample'] + wall_minus_mono
    skip = int(2 * RATE_HZ)  # the clock estimator's first seconds
    return {
        'publish': (publish - write)[skip:] / 1e6,
        'delivery': (delivery - write)[skip:] / 1e6,
        'naive_jitter': _centred(publish - sampled)[skip:] / 1e3,
        'ours_jitter': _centred(stamps - sampled)[skip:] / 1e3,
    }


def floor(seconds: float, folder: Path) -> np.ndarray:
    """The platform's own write -> read latency on the same pty path: a bare select/read loop, no driver."""
    ledger_path = str(folder / 'ledger_floor')
    link = str(folder / 'tty_floor')
    process = subprocess.Popen([sys.executable, __file__, '--child', link, str(seconds), '0', ledger_path])
    while not Path(ledger_path + '.ready').exists():
        time.sleep(0.01)
    received: list[int] = []
    with SerialTransport(link, read_timeout_s=0.05) as port:
        Path(ledger_path + '.go').write_text('')
        pending = 0
        while process.poll() is None:
            try:
                data = port.read()
            except TransportError:  # the child closed the pty: done
                break
            now = time.monotonic_ns()
            pending += len(data)
            while pending >= FRAME_BYTES:
                pending -= FRAME_BYTES
                received.append(now)
    write = np.load(ledger_path + '.npz')['write']
    return (np.array(received) - write[: len(received)])[int(2 * RATE_HZ):] / 1e6


def _centred(values: np.ndarray) -> np.ndarray:
    return values - np.median(values)


def _p(values: np.ndarray, q: float) -> float:
    return float(np.percentile(values, q))


def say(line: str) -> None:
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='seconds per condition (50 Hz)')
    parser.add_argument('--child', nargs=4, metavar=('LINK', 'S', 'JITTER', 'LEDGER'), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        link, seconds, jitter, ledger = args.child
        child(link, float(seconds), float(jitter), ledger)
        return
    logging.basicConfig(level=logging.ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        results = {jitter: run(args.seconds, jitter, Path(tmp)) for jitter in (0.0, 0.002)}
        bare_read = floor(args.seconds, Path(tmp))
    n = len(results[0.0]['publish'])
    say(f'vt1 2 x 9 at {RATE_HZ:g} Hz over a pty, {args.seconds:g} s per condition ({n} frames after warm-up)')
    bare = results[0.0]
    say(f"{'latency, ms':<40}{'p50':>10}{'p99':>10}{'max':>10}")
    rows = (('write -> read, bare loop (no driver)', bare_read), ('write -> publish (driver thread)', bare['publish']),
            ('write -> delivery (subscriber)', bare['delivery']))
    for label, values in rows:
        say(f'{label:<40}{_p(values, 50):>10.3f}{_p(values, 99):>10.3f}{values.max():>10.3f}')
    say('target: write -> publish p99 <= 2 ms')
    say('')
    say(f"{'stamp error around its median, us':<58}{'std':>10}{'p1..p99':>12}{'max |e|':>10}")
    for jitter, label in ((0.0, 'bare pty'), (0.002, 'USB-like: frames leave 0..2 ms late')):
        for key, name in (('naive_jitter', 'naive (receive time)'), ('ours_jitter', 'ours (device time)')):
            values = results[jitter][key]
            spread = _p(values, 99) - _p(values, 1)
            say(f'{label + ", " + name:<58}{values.std():>10.1f}{spread:>12.1f}{np.abs(values).max():>10.1f}')


if __name__ == '__main__':
    main()
