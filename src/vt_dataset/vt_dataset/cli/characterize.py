"""Sensor characterization (Appendix B.3): response r = ||s||_2 versus a reference normal force.

Per sensor (pad) and force level: the mean and std of r over trials, a monotonicity check, a CSV
and a PNG of the curves (drawn with OpenCV). Input is either a trials CSV (``force_n, bag,
start_s, end_s[, sensor, pad, baseline_start_s, baseline_end_s]``) or recordings with the force on
a WrenchStamped topic (``--force-topic``, binned to ``--force-bin`` newtons).

Example::

    vt-dataset characterize --trials probe/trials.csv -o out/characterization
    vt-dataset characterize probe/*.mcap --force-topic /ft/wrench --force-bin 0.5 -o out/characterization
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vt_dataset.characterize import (
    LEVEL_HEADER,
    from_force_topic,
    from_trials,
    level_rows,
    monotonicity,
    plot_levels,
)
from vt_dataset.cli.common import expand
from vt_dataset.errors import DatasetError
from vt_dataset.tables import format_table, write_csv


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bags', nargs='*', metavar='BAG', help='recordings carrying taxels and the force topic')
    parser.add_argument('--trials', default=None, help='CSV of trials: force_n, bag, start_s, end_s, ...')
    parser.add_argument('--force-topic', default=None, help='geometry_msgs/WrenchStamped of the reference force')
    parser.add_argument('--force-bin', type=float, default=0.5, help='force level width in newtons (0.5)')
    parser.add_argument('--topic', default='/vt/taxels/raw', help='TaxelArray topic, raw microtesla')
    parser.add_argument('--tolerance', type=float, default=0.0, help='allowed dip of the mean between levels, uT')
    parser.add_argument('-o', '--output', required=True, help='folder for characterization.csv and .png')
    parser.add_argument('--strict', action='store_true', help='exit 1 when a sensor is not monotonic')


def run(args: argparse.Namespace) -> int:
    if args.trials:
        levels = from_trials(args.trials, args.topic)
    elif args.bags and args.force_topic:
        levels = from_force_topic(expand(args.bags), args.force_topic, args.force_bin, args.topic)
    else:
        raise DatasetError('give --trials CSV, or recordings with --force-topic')
    out = Path(args.output)
    write_csv(out / 'characterization.csv', LEVEL_HEADER, level_rows(levels))
    plot_levels(levels, out / 'characterization.png')
    print(format_table(LEVEL_HEADER, level_rows(levels), digits=2))  # noqa: T201 - command output
    checks = monotonicity(levels, args.tolerance)
    for check in checks:
        verdict = 'monotonic' if check.monotonic else 'NOT monotonic: falls ' + ', '.join(
            f'{a:g}->{b:g} N' for a, b in check.violations)
        print(f'{check.sensor}: {verdict}')  # noqa: T201
    return 1 if args.strict and not all(c.monotonic for c in checks) else 0
