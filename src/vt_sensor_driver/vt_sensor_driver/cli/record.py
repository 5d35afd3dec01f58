"""``vt-sensor record``: run the driver for S seconds and write ``/vt/taxels/raw`` to a new bag.

Other tools depend on exactly this interface (issue 3, item 6)::

    vt-sensor record --port /dev/ttyUSB0 --protocol vt1 --pads 2 --taxels 9 \\
        [--pad-names left,right] [--baud 115200] [--counts-to-microtesla 1.0] \\
        [--baseline-samples 25] --duration 10 -o out/taxels_001

The driver (:class:`~vt_sensor_driver.driver_node.DriverNode`, the very node ``ros2 run`` starts)
runs in the in-process executor on the wall clock for S seconds from the start of the command;
every ``/vt/taxels/raw`` message it publishes goes into the rosbag2 folder OUT, which must not
exist. The bag is written as the samples arrive and flushed at least once a second, so a killed
recorder leaves a bag readable up to about a second before the kill. ``--baseline-samples 0`` takes no baseline, so counts × factor arrive unchanged. A device
that is absent or goes away is retried (with backoff) until the duration ends.

Exit status: 0 when at least one sample was recorded, 1 when none, 2 for bad arguments
(including an existing OUT). The bag's ``custom_data`` records ``vt_sensor.protocol``,
``vt_sensor.port``, ``vt_sensor.counts_to_microtesla`` and ``vt_sensor.baseline_samples``, so
post-hoc tools can tell whether the raw readings are baseline-subtracted.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from tqdm import tqdm

from vt_msgs_py.errors import VtError
from vt_sensor_driver.cli._common import (
    add_layout_arguments,
    emit,
    non_negative_int,
    pad_names,
    positive_float,
    setup_logging,
)

TOPIC = '/vt/taxels/raw'
TAXEL_ARRAY = 'vt_msgs/msg/TaxelArray'


@dataclasses.dataclass(frozen=True)
class RecordConfig:
    """What one recording run does (built from the command line)."""

    # serial device or pyserial URL
    port: str
    # vt1 | csv | anyskin
    protocol: str
    # P and N
    pads: int
    taxels: int
    # one name per pad
    pad_names: list[str]
    # link baud rate
    baud: int
    # microtesla per count
    counts_to_microtesla: float
    # baseline readings (0: none)
    baseline_samples: int
    # seconds from start
    duration_s: float
    # the new rosbag2 folder
    out: str
    # show the progress bar
    progress: bool = True


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='vt-sensor record',
        description='Run the tactile driver for --duration seconds and record its /vt/taxels/raw messages '
                    'to a new rosbag2 folder. Exit 0 if at least one sample was recorded, 1 if none, 2 for bad '
                    'arguments.',
        epilog='example: vt-sensor record --port /dev/ttyUSB0 --protocol vt1 --pads 2 --taxels 9 '
               '--duration 10 -o out/taxels_001')
    parser.add_argument('--port', required=True,
                        help='serial device or pyserial URL (socket://host:port, loop://); retried until the '
                             'duration ends if absent')
    add_layout_arguments(parser, required=True)
    parser.add_argument('--baud', type=int, default=115200, help='baud rate (ignored by ptys); default 115200')
    parser.add_argument('--counts-to-microtesla', type=positive_float, default=1.0,
                        help='microtesla per raw count of the sensor model; default 1.0')
    parser.add_argument('--baseline-samples', type=non_negative_int, default=25,
                        help='readings averaged into the resting baseline before recording starts; 0 takes no '
                             'baseline, so counts x factor are recorded unchanged; default 25')
    parser.add_argument('--duration', type=positive_float, required=True, metavar='S',
                        help='seconds to run, counted from the start of the command')
    parser.add_argument('-o', '--out', required=True, metavar='OUT',
                        help='the rosbag2 folder to create; refused if it exists')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar (e.g. in scripts)')
    parser.add_argument('-v', '--verbose', action='store_true', help='log the driver at debug level')
    return parser


def parse_config(argv: list[str]) -> tuple[RecordConfig, bool]:
    """Parse and check the command line (argparse exits with status 2 on a bad one)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    names = pad_names(parser, args.pad_names, args.pads)
    if args.baud <= 0:
        parser.error(f'--baud {args.baud}: must be positive')
    if os.path.lexists(args.out):
        parser.error(f'-o {args.out}: exists; a recording is always written to a new folder')
    config = RecordConfig(args.port, args.protocol, args.pads, args.taxels, names, args.baud,
                          args.counts_to_microtesla, args.baseline_samples, args.duration, args.out,
                          progress=not args.no_progress)
    return config, args.verbose


def driver_parameters(config: RecordConfig) -> dict[str, Any]:
    """The driver node parameters of a recording run (fast reconnects: the duration is short)."""
    return {
        'port': config.port, 'baud': config.baud, 'protocol': config.protocol, 'pads': config.pads,
        'taxels_per_pad': config.taxels, 'pad_names': list(config.pad_names),
        'counts_to_microtesla': config.counts_to_microtesla, 'baseline_samples': config.baseline_samples,
        'reconnect_backoff_s': 0.05, 'reconnect_backoff_max_s': 0.5,
    }


def record(config: RecordConfig) -> int:
    """Run the driver and write the bag; return the number of samples recorded."""
    start = time.monotonic()  # the duration counts from here, before the driver's modules load
    from vt_msgs_py.bag import BagWriter
    from vt_runtime.context import SENSOR_DATA
    from vt_runtime.executor import Executor
    from vt_sensor_driver.driver_node import DriverNode

    end = start + config.duration_s
    custom = {'vt_sensor.protocol': config.protocol, 'vt_sensor.port': config.port,
              'vt_sensor.counts_to_microtesla': repr(config.counts_to_microtesla),
              'vt_sensor.baseline_samples': str(config.baseline_samples)}
    count = 0
    with Executor(realtime=True) as executor:
        node = executor.spawn(DriverNode, 'driver_node', parameters=driver_parameters(config))  # ConfigError: no bag
        with BagWriter(config.out, custom_data=custom) as writer:
            writer.add_topic(TOPIC, TAXEL_ARRAY)
            probe = executor.create_context('vt_sensor_record')

            def on_message(msg: Any) -> None:
                nonlocal count
                writer.write(TOPIC, msg, probe.now_ns(), TAXEL_ARRAY)
                count += 1

            probe.create_subscription(TAXEL_ARRAY, TOPIC, on_message, SENSOR_DATA)
            # chunks close after 1 s of log time as messages arrive; the timer closes them when the
            # device is silent too, so a crash of this process loses at most about a second
            probe.create_timer(1.0, writer.flush)
            try:
                _spin(executor, node, config, start, end, lambda: count)
            except KeyboardInterrupt:
                emit('vt-sensor record: interrupted')
            node.reader.stop()  # nothing is published after the duration ...
            executor.spin_for(0.02)  # ... and what was published within it is delivered
        last_error = node.reader.last_error
    if count == 0:
        emit(f'vt-sensor record: no samples recorded in {config.duration_s:g} s'
             f'{f" (last error: {last_error})" if last_error else ""}; {config.out} is an empty bag')
    else:
        emit(f'vt-sensor record: {count} samples of {TOPIC} written to {config.out}')
    return count


def _spin(executor: Any, node: Any, config: RecordConfig, start: float, end: float,
          count: Callable[[], int]) -> None:
    """Spin until ``end`` (monotonic seconds), updating the progress bar every 0.1 s."""
    with tqdm(total=round(config.duration_s, 1), unit='s', disable=not config.progress,
              desc=f'recording {config.out}', bar_format='{l_bar}{bar}| {n:.1f}/{total} s {postfix}') as bar:
        while (remaining := end - time.monotonic()) > 0:
            executor.spin_for(min(0.1, remaining))
            bar.n = round(min(config.duration_s, time.monotonic() - start), 1)
            bar.set_postfix_str(f'{count()} samples, {"connected" if node.reader.connected else "no device"}')


def main(argv: list[str] | None = None) -> int:
    config, verbose = parse_config(sys.argv[1:] if argv is None else argv)
    setup_logging(verbose)
    try:
        count = record(config)
    except VtError as error:  # e.g. a parameter combination the node refuses
        emit(f'vt-sensor record: {error}')
        return 2
    return 0 if count else 1
