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

With ``--priority P`` (default 50) two more conditions: the driver with ``realtime_priority: P``
(its reader thread under SCHED_FIFO), and the whole driver process under SCHED_FIFO P, as
``chrt -f P ros2 run ...`` runs it (under full CPU load the reader thread alone can still wait for
the GIL, held by a preempted normal-priority thread).

The first latency row is the floor of the machine: the same child process and pty read by a
bare loop that only counts bytes (pyserial's select/read), so the driver's own share is the
difference between the rows.

Target (issue 3): byte-to-publish p99 <= 2 ms at 50 Hz.

    .venv/bin/python benchmarks/bench_sensor_latency.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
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
#: SCHED_FIFO priority of the fake device process (above the driver's, as hardware is)
DEVICE_PRIORITY = 60
FRAME_BYTES = 124


def child(link: str, seconds: float, jitter_s: float, ledger_path: str) -> None:
    """The fake device, in its own process as a real board is (no GIL shared with the driver).

    It runs under SCHED_FIFO when allowed: it stands in for hardware, which no scheduler delays
    between noting the write time and writing (otherwise the device's own preemption would be
    counted as the driver's latency).
    """
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(DEVICE_PRIORITY))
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


def run(seconds: float, jitter_s: float, folder: Path, priority: int = 0, whole_process: bool = False
        ) -> dict[str, np.ndarray]:
    """One condition; ``priority``: the driver's realtime_priority, ``whole_process``: also ``chrt -f``."""
    ledger_path = str(folder / f'ledger_{jitter_s}_{priority}_{whole_process}')
    link = str(folder / f'tty_{jitter_s}_{priority}_{whole_process}')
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

    # whole_process: every thread of the driver under SCHED_FIFO, as `chrt -f P ros2 run ...` does;
    # a reader thread alone at high priority can still wait for the GIL held by a preempted thread
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    if whole_process:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    try:
        return _measure(process, link, ledger_path, seconds, priority, wall_minus_mono, published, tap)
    finally:
        os.sched_setscheduler(0, *before)


def _measure(process: subprocess.Popen, link: str, ledger_path: str, seconds: float, priority: int,
             wall_minus_mono: int, published: list[tuple[int, int, int]], tap: Any) -> dict[str, np.ndarray]:
    with Executor(realtime=True) as executor:
        executor.add_tap(tap)
        node = executor.spawn(DriverNode, 'driver_node', parameters={'port': link, 'baseline_samples': 0,
                                                                     'realtime_priority': priority})
        if not executor.spin_until(lambda: node.reader.connected, 5.0):
            raise RuntimeError('driver did not connect to the fake device')
        Path(ledger_path + '.go').write_text('')
        executor.spin_until(lambda: process.poll() is not None, seconds + 10.0)
        node.reader.stop()
        if priority and not node.reader.realtime:
            raise RuntimeError(f'realtime_priority {priority} was refused here: run as a user with an rtprio limit')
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
    parser.add_argument('--priority', type=int, default=50,
                        help='also measure with the reader thread under SCHED_FIFO at this priority '
                             '(the realtime_priority parameter; needs an rtprio limit or root; 0: skip)')
    parser.add_argument('--child', nargs=4, metavar=('LINK', 'S', 'JITTER', 'LEDGER'), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        link, seconds, jitter, ledger = args.child
        child(link, float(seconds), float(jitter), ledger)
        return
    logging.basicConfig(level=logging.ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        results = {jitter: run(args.seconds, jitter, Path(tmp)) for jitter in (0.0, 0.002)}
        fifo = run(args.seconds, 0.0, Path(tmp), args.priority) if args.priority else None
        chrt = run(args.seconds, 0.0, Path(tmp), args.priority, whole_process=True) if args.priority else None
        bare_read = floor(args.seconds, Path(tmp))
    n = len(results[0.0]['publish'])
    say(f'vt1 2 x 9 at {RATE_HZ:g} Hz over a pty, {args.seconds:g} s per condition ({n} frames after warm-up)')
    bare = results[0.0]
    say(f"{'latency, ms':<44}{'p50':>10}{'p99':>10}{'max':>10}")
    rows = [('write -> read, bare loop (no driver)', bare_read), ('write -> publish (driver thread)', bare['publish']),
            ('write -> delivery (subscriber)', bare['delivery'])]
    if fifo is not None and chrt is not None:
        rows.append((f'write -> publish, reader thread FIFO {args.priority}', fifo['publish']))
        rows.append((f'write -> publish, process FIFO {args.priority}', chrt['publish']))
    for label, values in rows:
        say(f'{label:<44}{_p(values, 50):>10.3f}{_p(values, 99):>10.3f}{values.max():>10.3f}')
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
