"""Per-task demonstration statistics and task properties, optionally correlated with a Δ table.

Prints, per task over accepted episodes (after the idle trim): n, length mean ± std and min/max
in steps and seconds (Appendix F.2's table), and the task properties of Appendix C.4 (#grasps as
the median of gripper-close events, trajectory length, %contact, #contact onsets). With
``--deltas CSV`` (columns ``task``, ``delta``, optionally ``headroom`` and more predictors) it adds
Pearson and partial (headroom regressed out) correlations of every property with Δ.
Writes ``task_stats.csv`` (and ``correlations.csv``) into ``-o DIR``.

Example::

    vt-dataset stats demos/*/episode_* --rig config/rig/xarm7_d435.yaml --deltas deltas.csv -o out/stats
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from vt_dataset.cli.common import add_recording_arguments, expand, options_from
from vt_dataset.episode import damaged
from vt_dataset.export import scan_all
from vt_dataset.tables import format_table, write_csv
from vt_dataset.taskcorr import CORRELATION_HEADER, correlate, correlation_rows, load_delta_table
from vt_dataset.taskstats import STATS_HEADER, stats_rows, task_stats

_LOG = logging.getLogger('vt.dataset.stats')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_recording_arguments(parser)
    parser.add_argument('--deltas', default=None, help='per-task CSV with task, delta[, headroom, ...] columns')
    parser.add_argument('--delta-column', default='delta', help='column of the Δ table to correlate with')
    parser.add_argument('--control', default='headroom', help='Δ-table column regressed out for partial r')
    parser.add_argument('-o', '--output', default=None, help='folder for task_stats.csv and correlations.csv')
    parser.add_argument('--jobs', type=int, default=None, help='worker processes (default: every core)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    paths = expand(args.bags)
    results = scan_all(paths, options_from(args), args.jobs, not args.no_progress)
    for failure in (r for r in results if isinstance(r, str)):
        _LOG.error('skipped %s', failure)
    scans = [r for r in results if not isinstance(r, str)]
    broken = damaged(scans)
    for line in broken:
        _LOG.error('%s', line)
    summaries = [r.summary() for r in scans]
    rows = task_stats(summaries)
    print(format_table(STATS_HEADER, stats_rows(rows), digits=2))  # noqa: T201 - command output
    out = Path(args.output) if args.output else None
    if out is not None:
        write_csv(out / 'task_stats.csv', STATS_HEADER, stats_rows(rows))
    if args.deltas:
        table = load_delta_table(args.deltas, args.delta_column)
        corr, unmatched = correlate(rows, table, args.delta_column, args.control)
        if unmatched:
            _LOG.warning('tasks in only one input (left out): %s', ', '.join(unmatched))
        print()  # noqa: T201
        print(format_table(CORRELATION_HEADER, correlation_rows(corr)))  # noqa: T201
        if out is not None:
            write_csv(out / 'correlations.csv', CORRELATION_HEADER, correlation_rows(corr))
    return 0 if len(summaries) == len(results) and not broken else 1
