"""``vt-sensor stats``: the per-channel scale file from demonstration recordings.

For every channel (pad, taxel, axis): the maximum absolute value of the baseline-subtracted
raw readings over all given recordings, as the Visible Touch paper normalizes. Streams the
bags (constant memory), with a progress bar over messages::

    vt-sensor stats out/demo_001 out/demo_002 -o scale.yaml
    vt-sensor stats demos/*.mcap --baseline-samples 0 -o scale.yaml   # already baseline-subtracted

Baseline per recording (``--baseline-samples``): ``auto`` (default) subtracts nothing when the
bag says the driver already took one (``vt_sensor.baseline_samples`` > 0 in its custom data, as
``vt-sensor record`` writes), and otherwise the mean of the first 25 readings of that bag; an
integer K forces the mean of the first K readings (0: none). A channel that never moved gets
``--min-scale`` so the file stays valid (and a warning names it). Exit 0 on success, 1 when the
recordings hold no readings, 2 for bad arguments or unreadable / inconsistent recordings.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
from tqdm import tqdm

from vt_msgs_py.errors import BagError, VtError
from vt_sensor_driver.cli._common import emit, positive_float, setup_logging

AUTO_BASELINE = 25


@dataclasses.dataclass(frozen=True)
class StatsConfig:
    """The parsed command line."""

    # input recordings (rosbag2 folders or .mcap files)
    bags: list[str]
    # output YAML
    out: str
    # TaxelArray topic to read
    topic: str
    # None: auto; else K readings per bag
    baseline_samples: int | None
    # floor for channels that never moved, microtesla
    min_scale: float
    progress: bool = True


class ScaleAccumulator:
    """Running per-channel max-abs over recordings (one bag at a time, constant memory)."""

    def __init__(self) -> None:
        self.pads: list[str] | None = None
        self.max_abs: np.ndarray | None = None
        self.samples = 0
        self.too_short: list[str] = []

    def start_bag(self, name: str, baseline_samples: int) -> None:
        self.finish_bag()
        self._name = name
        self._baseline_samples = baseline_samples
        self._pending: list[np.ndarray] = []
        self._baseline: np.ndarray | None = None if baseline_samples else 0.0  # type: ignore[assignment]

    def finish_bag(self) -> None:
        """Note a bag that ended before its baseline was complete (it contributed nothing)."""
        if getattr(self, '_baseline', 0.0) is None:
            self.too_short.append(self._name)
            self._baseline = 0.0  # type: ignore[assignment]

    def add(self, pads: list[str], readings: np.ndarray) -> None:
        """Account one TaxelArray's readings, ``(P, N, 3)`` microtesla."""
        if self.pads is None:
            self.pads, self.max_abs = list(pads), np.zeros(readings.shape)
        elif list(pads) != self.pads or readings.shape != self.max_abs.shape:  # type: ignore[union-attr]
            raise BagError(f'{self._name}: pads {list(pads)} x {readings.shape[1]} taxels differ from the earlier '
                          f'recordings ({self.pads} x {self.max_abs.shape[1]})')  # type: ignore[union-attr]
        if self._baseline is None:
            self._pending.append(readings)
            if len(self._pending) < self._baseline_samples:
                return
            self._baseline = np.mean(self._pending, axis=0)
            batch, self._pending = self._pending, []
        else:
            batch = [readings]
        for item in batch:
            np.maximum(self.max_abs, np.abs(item - self._baseline), out=self.max_abs)
            self.samples += 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='vt-sensor stats',
        description='Per-channel max-abs of baseline-subtracted raw taxel readings over recordings, '
                    'written as the scale file the driver (scale_file) and the overlay replay read.',
        epilog='example: vt-sensor stats out/demo_001 out/demo_002 -o scale.yaml')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folders or .mcap files')
    parser.add_argument('-o', '--out', required=True, help='the scale YAML to write (replaced if it exists)')
    parser.add_argument('--topic', default='/vt/taxels/raw', help='TaxelArray topic; default /vt/taxels/raw')
    parser.add_argument('--baseline-samples', default='auto', metavar='K|auto',
                        help='readings per recording averaged into its baseline (0: none); auto (default): none '
                             'when the bag says the driver took one, else 25')
    parser.add_argument('--min-scale', type=positive_float, default=1.0,
                        help='scale for channels that never moved, microtesla; default 1.0')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    parser.add_argument('-v', '--verbose', action='store_true', help='log at debug level')
    return parser


def _baseline_for(info_custom: dict[str, str], option: int | None) -> int:
    if option is not None:
        return option
    try:
        taken = int(info_custom.get('vt_sensor.baseline_samples', '0'))
    except ValueError:
        taken = 0
    return 0 if taken > 0 else AUTO_BASELINE


def compute(config: StatsConfig) -> ScaleAccumulator:
    """Stream every bag into a :class:`ScaleAccumulator`."""
    from vt_msgs_py.bag import bag_info, open_bag
    from vt_msgs_py.convert import taxels_to_numpy

    infos = [bag_info(path) for path in config.bags]
    total = sum(info.topics[config.topic].count for info in infos if config.topic in info.topics)
    accumulator = ScaleAccumulator()
    with tqdm(total=total, unit='msg', disable=not config.progress, desc='stats') as bar:
        for path, info in zip(config.bags, infos, strict=True):
            accumulator.start_bag(path, _baseline_for(info.custom_data, config.baseline_samples))
            for message in open_bag(path, topics=[config.topic]):
                frame = taxels_to_numpy(message.decode())
                accumulator.add(list(frame.pads), frame.readings)
                bar.update()
        accumulator.finish_bag()
    return accumulator


def main(argv: list[str] | None = None) -> int:
    from vt_msgs_py.scale_file import write_scale

    parser = build_parser()
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    setup_logging(args.verbose)
    option: int | None = None
    if args.baseline_samples != 'auto':
        try:
            option = int(args.baseline_samples)
        except ValueError:
            parser.error(f'--baseline-samples {args.baseline_samples!r}: an integer >= 0 or auto')
        if option < 0:
            parser.error(f'--baseline-samples {option}: must be >= 0')
    config = StatsConfig(list(args.bags), args.out, args.topic, option, args.min_scale, not args.no_progress)
    try:
        accumulator = compute(config)
    except VtError as error:
        emit(f'vt-sensor stats: {error}')
        return 2
    for name in accumulator.too_short:
        emit(f'vt-sensor stats: warning: {name} has fewer readings than its baseline needs; it contributed none')
    if accumulator.max_abs is None or accumulator.samples == 0:
        emit(f'vt-sensor stats: no {config.topic} readings (after baselines) in {len(config.bags)} recording(s)')
        return 1
    still = np.argwhere(accumulator.max_abs < config.min_scale)
    if len(still):
        channels = ', '.join(f'{accumulator.pads[p]}[{t}].{"xyz"[a]}' for p, t, a in still[:8])  # type: ignore[index]
        emit(f'vt-sensor stats: warning: {len(still)} channel(s) below {config.min_scale:g} uT get that scale: '
             f'{channels}{" ..." if len(still) > 8 else ""}')
    scale = np.maximum(accumulator.max_abs, config.min_scale)
    write_scale(config.out, accumulator.pads, scale,  # type: ignore[arg-type]
                extra={'units': 'microtesla', 'samples': accumulator.samples, 'recordings': config.bags})
    emit(f'vt-sensor stats: {accumulator.samples} readings from {len(config.bags)} recording(s) -> {config.out}')
    return 0
