"""``vt-sensor fake-device``: a fake tactile board on a pseudo-terminal, with fault injection.

Prints the pty's path (and the stable ``--link``, which survives ``--disconnect-every``) on
stdout, then streams until ``--duration`` ends or Ctrl-C, and prints what it injected on
stderr. Examples::

    # 50 Hz vt1, the default press pattern; point the driver at /tmp/vt_fake
    vt-sensor fake-device --link /tmp/vt_fake
    ros2 run vt_sensor_driver driver_node --ros-args -p port:=/tmp/vt_fake

    # a noisy, flaky link with a fast device clock
    vt-sensor fake-device --link /tmp/vt_fake --rate 200 --garbage 0.02 --bit-flips 0.01 \\
        --drop-bytes 0.01 --truncate 0.01 --disconnect-every 5 --reconnect 1 --clock-drift-ppm 80

    # two presses on chosen taxels; or replay a recording's /vt/taxels/raw
    vt-sensor fake-device --press 1:0.5:left:4:0,0,-800 --press 2:1:right:0:200,0,-400
    vt-sensor fake-device --bag out/taxels_001 --loop
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from typing import TYPE_CHECKING

from vt_sensor_driver.cli._common import (
    add_layout_arguments,
    emit,
    non_negative_int,
    pad_names,
    positive_float,
    probability,
    setup_logging,
)

if TYPE_CHECKING:
    from vt_sensor_driver.faults import Faults


@dataclasses.dataclass(frozen=True)
class FakeDeviceConfig:
    """The parsed command line."""

    # framing and layout
    protocol: str
    pads: int
    taxels: int
    pad_names: list[str]
    # samples per second
    rate_hz: float
    # seconds to stream (None: until Ctrl-C)
    duration_s: float | None
    # stable symlink to the current pty
    link: str | None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='vt-sensor fake-device',
        description='Create a pseudo-terminal, print its path, and stream a fake tactile board on it.',
        epilog='example: vt-sensor fake-device --link /tmp/vt_fake --rate 50 --garbage 0.01')
    add_layout_arguments(parser, required=False)
    parser.add_argument('--rate', type=positive_float, default=50.0, help='samples per second; default 50')
    parser.add_argument('--duration', type=positive_float, default=None, metavar='S',
                        help='stop after S seconds; default: run until Ctrl-C (or the end of --bag)')
    parser.add_argument('--link', default=None, metavar='PATH',
                        help='keep a symlink at PATH to the current pty (a driver can follow it across '
                             '--disconnect-every, like a /dev/serial/by-id link)')
    signal = parser.add_argument_group('signal (default: the middle taxel of each pad pressed in turn)')
    signal.add_argument('--press', action='append', default=[], metavar='T:DUR:PAD:TAXEL:FX,FY,FZ',
                        help='a press starting at T s for DUR s on TAXEL of PAD (name or index), peak counts '
                             'FX,FY,FZ in chip axes; repeatable')
    signal.add_argument('--repeat', type=positive_float, default=None, metavar='S',
                        help='repeat the --press schedule every S seconds')
    signal.add_argument('--noise', type=float, default=2.0, help='white noise, counts (std); default 2')
    signal.add_argument('--bag', default=None, help="replay this recording's taxel readings instead")
    signal.add_argument('--bag-topic', default='/vt/taxels/raw', help='the TaxelArray topic of --bag')
    signal.add_argument('--counts-to-microtesla', type=positive_float, default=1.0,
                        help='--bag readings are divided by this to get counts; default 1.0')
    signal.add_argument('--loop', action='store_true', help='replay --bag in a loop')
    faults = parser.add_argument_group('fault injection (probabilities per frame)')
    faults.add_argument('--garbage', type=probability, default=0.0, help='a burst of random bytes before a frame')
    faults.add_argument('--garbage-max-bytes', type=int, default=48, help='bursts are 1..this long; default 48')
    faults.add_argument('--bit-flips', type=probability, default=0.0, help='one random bit of a frame flipped')
    faults.add_argument('--drop-bytes', type=probability, default=0.0, help='1..4 bytes of a frame left out')
    faults.add_argument('--truncate', type=probability, default=0.0, help='a frame cut short')
    faults.add_argument('--disconnect-every', type=positive_float, default=None, metavar='S',
                        help='close the pty every S seconds (a new one opens after --reconnect)')
    faults.add_argument('--reconnect', type=float, default=0.5, metavar='S',
                        help='seconds until the new pty opens after a disconnect; default 0.5')
    faults.add_argument('--reset-on-reconnect', action='store_true',
                        help='restart seq and device time at 0 after a disconnect (a device reboot)')
    faults.add_argument('--clock-drift-ppm', type=float, default=0.0,
                        help='the device clock runs this many ppm fast (negative: slow)')
    faults.add_argument('--clock-scale', type=float, default=1.0, metavar='K',
                        help='device microseconds per real microsecond, on top of the drift: 0.001 sends '
                             'millis() as device time (a firmware bug), 0 a stalled timer; default 1')
    faults.add_argument('--latency-jitter', type=float, default=0.0, metavar='MS',
                        help='write each frame 0..MS milliseconds after sampling it (USB-like latency jitter)')
    device = parser.add_argument_group('device')
    device.add_argument('--start-seq', type=non_negative_int, default=0, help='first sequence number')
    device.add_argument('--start-device-time-us', type=non_negative_int, default=0,
                        help='first device time, microseconds (e.g. 4294000000 to see the wrap soon)')
    device.add_argument('--no-device-time', action='store_true', help='vt1: send frames with flags bit 0 clear')
    device.add_argument('--seed', type=int, default=0, help='random seed of signal noise and faults')
    parser.add_argument('-v', '--verbose', action='store_true', help='log at debug level')
    return parser


def faults_from(args: argparse.Namespace) -> Faults:
    """The :class:`Faults` the flags ask for (by field name: a field added to Faults must not shift
    the others).

    :raises ValueError: a value out of its range.
    """
    from vt_sensor_driver.faults import Faults

    return Faults(garbage=args.garbage, garbage_max_bytes=args.garbage_max_bytes, bit_flips=args.bit_flips,
                  drop_bytes=args.drop_bytes, truncate=args.truncate, disconnect_every_s=args.disconnect_every,
                  reconnect_after_s=args.reconnect, clock_drift_ppm=args.clock_drift_ppm,
                  clock_scale=args.clock_scale, reset_on_reconnect=args.reset_on_reconnect,
                  latency_jitter_s=args.latency_jitter / 1000.0)


def main(argv: list[str] | None = None) -> int:
    from vt_msgs_py.errors import VtError
    from vt_sensor_driver.fake_device import FakeDevice
    from vt_sensor_driver.signal_model import BagSignal, SignalModel, parse_press

    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    setup_logging(args.verbose)
    names = pad_names(parser, args.pad_names, args.pads)
    config = FakeDeviceConfig(args.protocol, args.pads, args.taxels, names, args.rate, args.duration, args.link)
    try:
        faults = faults_from(args)
        if args.bag:
            source = BagSignal(args.bag, args.counts_to_microtesla, args.bag_topic, args.loop)
        elif args.press:
            presses = [parse_press(text, names) for text in args.press]
            source = SignalModel(config.pads, config.taxels, presses, noise_counts=args.noise,
                                 period_s=args.repeat, seed=args.seed)
        else:
            source = SignalModel.demo(config.pads, config.taxels, seed=args.seed)
    except (ValueError, VtError) as error:
        parser.error(str(error))
    device = FakeDevice(config.protocol, config.pads, config.taxels, config.rate_hz, source, faults, args.seed,
                        link=config.link, keep_ledger=False, start_seq=args.start_seq,
                        start_device_time_us=args.start_device_time_us, time_valid=not args.no_device_time)
    device.open()
    emit(device.slave_path + (f' {config.link}' if config.link else ''), sys.stdout)
    emit(f'streaming {config.protocol} {config.pads}x{config.taxels} at {config.rate_hz:g} Hz'
         f' on {device.path}; Ctrl-C stops')
    device.start()
    deadline = None if config.duration_s is None else time.monotonic() + config.duration_s
    try:
        while not device.finished.is_set():
            wait = 0.2 if deadline is None else min(0.2, deadline - time.monotonic())
            if wait <= 0:
                break
            device.finished.wait(wait)
    except KeyboardInterrupt:
        emit('fake-device: interrupted')
    device.stop()
    injected = ', '.join(f'{key} {value}' for key, value in device.counters.items())
    emit(f'fake-device: {injected}')
    if device.source_error:
        emit(f'fake-device: the sample source failed: {device.source_error}')
        return 1
    return 0
