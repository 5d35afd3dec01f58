"""Aggregate recorded evaluation trials into the paper's table (successes/trials per sub-task).

Reads every ``/vt/eval/trial`` record in the given recordings (episode folders, bare .mcap files,
or folders of episode folders, e.g. the bridge's ``record_dir``), and prints per condition and
task the successes/trials of each sub-stage, the per-task mean, and with ``--baseline`` the
macro-averaged difference against that condition in percentage points.

Example::

    vt-policy eval-report vt_episodes/ --baseline baseline
    vt-policy eval-report day1/ day2/ --baseline baseline --format json > table.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys

from tqdm import tqdm

from vt_msgs_py.errors import VtError
from vt_policy_bridge.evaluation.report import aggregate, load_trials, render_markdown, report_json

_LOG = logging.getLogger('vt.policy.cli')


@dataclasses.dataclass(frozen=True)
class ReportConfig:
    paths: tuple[str, ...]
    baseline: str | None = None
    fmt: str = 'markdown'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('paths', nargs='+', help='episode recordings, .mcap files, or folders of recordings')
    parser.add_argument('--baseline', default=None,
                        help='condition the macro-averaged difference is taken against (e.g. baseline)')
    parser.add_argument('--format', dest='fmt', choices=('markdown', 'json'), default='markdown',
                        help='output format (default markdown)')


def run(args: argparse.Namespace) -> int:
    config = ReportConfig(tuple(args.paths), args.baseline, args.fmt)
    try:
        records, unscored = load_trials(config.paths, wrap=lambda bags: tqdm(
            bags, desc='recordings', unit='bag', disable=len(bags) < 20, file=sys.stderr))
        if not records:
            _LOG.error('no scored trials in %s', ', '.join(config.paths))
            return 1
        report = aggregate(records, baseline=config.baseline)
    except (VtError, ValueError) as exc:
        _LOG.error('%s', exc)
        return 1
    if unscored:
        _LOG.warning('%d trial(s) were never scored and are left out', unscored)
    if config.fmt == 'json':
        sys.stdout.write(json.dumps(report_json(report), indent=2) + '\n')
    else:
        sys.stdout.write(render_markdown(report))
    return 0


def main(argv: list[str] | None = None) -> int:
    from vt_policy_bridge.cli import main as vt_policy

    return vt_policy(['eval-report', *(argv or [])])
