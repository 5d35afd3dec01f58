"""``vt-sensor monitor``: a live text view of one sensor link and every counter the driver keeps.

Runs the driver node (the same class ``ros2 run`` starts) in the in-process executor and
rewrites one status line twice a second: connection, rate, drops, CRC failures, resyncs,
reconnects, clock offset/drift and the mean |reading| per pad. Useful at the bench, with no
ROS installed::

    vt-sensor monitor /dev/ttyUSB0 --protocol vt1 --pads 2 --taxels 9 --baud 921600
    vt-sensor monitor /tmp/vt_fake          # next to `vt-sensor fake-device --link /tmp/vt_fake`
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from typing import Any

import numpy as np

from vt_sensor_driver.cli._common import add_layout_arguments, emit, pad_names, positive_float, setup_logging


@dataclasses.dataclass(frozen=True)
class MonitorConfig:
    """The parsed command line."""

    # serial device or pyserial URL
    port: str
    # driver parameters to override
    parameters: dict[str, Any]
    # seconds to run (None: until Ctrl-C)
    duration_s: float | None
    # seconds between lines
    interval_s: float


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='vt-sensor monitor', description=__doc__.split('\n\n')[0],
                                     epilog='example: vt-sensor monitor /dev/ttyUSB0 --protocol vt1')
    parser.add_argument('port', help='serial device or pyserial URL')
    add_layout_arguments(parser, required=False)
    parser.add_argument('--baud', type=int, default=921600, help='baud rate; default 921600')
    parser.add_argument('--counts-to-microtesla', type=positive_float, default=1.0, help='µT per count; default 1')
    parser.add_argument('--duration', type=positive_float, default=None, metavar='S', help='stop after S seconds')
    parser.add_argument('--interval', type=positive_float, default=0.5, metavar='S', help='seconds per line')
    parser.add_argument('--lines', action='store_true', help='print one line per update instead of rewriting one')
    parser.add_argument('-v', '--verbose', action='store_true', help='log the driver at debug level')
    return parser


def format_status(values: dict[str, Any], readings: np.ndarray | None, pads: list[str]) -> str:
    """One line: the counters that matter at the bench, and mean |reading| per pad (µT)."""
    line = (f"{'UP  ' if values['connected'] else 'DOWN'} {values['rate_hz']:7.1f} Hz  pub {values['published']}"
            f"  drop {values['dropped']}  crc {values['crc_failures']}  rej {values['rejected']}"
            f"  resync {values['resyncs']}  reconn {values['reconnects']}  drift {values['clock_drift_ppm']:+.1f} ppm"
            f"  lat {values['latency_ms']:.2f} ms  baseline {values['baseline']}")
    if readings is not None:
        norms = np.linalg.norm(readings, axis=2).mean(axis=1)
        line += '  |' + ' '.join(f'{pad} {norm:7.1f}' for pad, norm in zip(pads, norms, strict=True))
    return line


def main(argv: list[str] | None = None) -> int:
    from vt_msgs_py.convert import taxels_to_numpy
    from vt_runtime.context import SENSOR_DATA
    from vt_runtime.executor import Executor
    from vt_sensor_driver.driver_node import DriverNode
    from vt_sensor_driver.driver_status import SensorStatus

    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    setup_logging(args.verbose)
    names = pad_names(parser, args.pad_names, args.pads)
    parameters = {'port': args.port, 'baud': args.baud, 'protocol': args.protocol, 'pads': args.pads,
                  'taxels_per_pad': args.taxels, 'pad_names': names,
                  'counts_to_microtesla': args.counts_to_microtesla}
    config = MonitorConfig(args.port, parameters, args.duration, args.interval)
    latest: list[np.ndarray] = []
    status = SensorStatus()
    end = None if config.duration_s is None else time.monotonic() + config.duration_s
    with Executor(realtime=True) as executor:
        node = executor.spawn(DriverNode, 'driver_node', parameters=config.parameters)
        probe = executor.create_context('vt_sensor_monitor')

        def keep_latest(msg: Any) -> None:
            latest[:] = [taxels_to_numpy(msg).readings]

        probe.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels/raw', keep_latest, SENSOR_DATA)
        try:
            while end is None or time.monotonic() < end:
                executor.spin_for(config.interval_s)
                _, _, values = status(node, None)
                line = format_status(values, latest[0] if latest else None, names)
                if args.lines:
                    emit(line, sys.stdout)
                else:
                    sys.stdout.write('\r' + line[:200] + '\x1b[K')
                    sys.stdout.flush()
        except KeyboardInterrupt:
            pass
    if not args.lines:
        emit('', sys.stdout)
    return 0
