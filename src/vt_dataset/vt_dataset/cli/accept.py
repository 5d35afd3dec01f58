"""Demonstration acceptance (Appendix F.2): which episodes train, and why the others do not.

An episode is accepted with at least one gripper open->close transition and at least 5
non-paused control steps after its leading idle frames are trimmed (idle: translation < 0.5 mm
and rotation < 0.5 deg per step). Prints per task the accepted and rejected episodes with the
reasons; ``--csv`` writes one row per episode.

Example::

    vt-dataset accept demos/episode_* --rig config/rig/xarm7_d435.yaml --csv out/acceptance.csv
"""

from __future__ import annotations

import argparse
import logging

from vt_dataset.cli.common import add_recording_arguments, expand, options_from
from vt_dataset.episode import EpisodeScan, damaged
from vt_dataset.export import scan_all
from vt_dataset.tables import format_table, write_csv

_LOG = logging.getLogger('vt.dataset.accept')
HEADER = ('source', 'task', 'operator', 'accepted', 'steps', 'active_steps', 'leading_idle', 'close_events', 'reasons')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_recording_arguments(parser)
    parser.add_argument('--csv', default=None, help='write one row per episode to this CSV file')
    parser.add_argument('--jobs', type=int, default=None, help='worker processes (default: every core)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def episode_rows(scans: list[EpisodeScan]) -> list[list[object]]:
    return [[s.source, s.task, s.operator, s.acceptance.accepted, s.acceptance.steps, s.acceptance.active_steps,
             s.acceptance.leading_idle, s.acceptance.close_events, '; '.join(s.acceptance.reasons)] for s in scans]


def report(scans: list[EpisodeScan]) -> str:
    """Per task: counts, then every rejected episode with its reasons."""
    lines = []
    tasks = list(dict.fromkeys(s.task for s in scans))
    rows = []
    for task in tasks:
        group = [s for s in scans if s.task == task]
        rows.append([task, sum(s.acceptance.accepted for s in group), sum(not s.acceptance.accepted for s in group)])
    lines.append(format_table(('task', 'accepted', 'rejected'), rows))
    for task in tasks:
        for s in scans:
            if s.task == task and not s.acceptance.accepted:
                lines.append(f'rejected [{task}] {s.source}: {"; ".join(s.acceptance.reasons)}')
    return '\n'.join(lines)


def run(args: argparse.Namespace) -> int:
    paths = expand(args.bags)
    results = scan_all(paths, options_from(args), args.jobs, not args.no_progress)
    scans = [r for r in results if not isinstance(r, str)]
    for failure in (r for r in results if isinstance(r, str)):
        _LOG.error('skipped %s', failure)
    broken = damaged(scans)
    for line in broken:
        _LOG.error('%s', line)
    print(report(scans))  # noqa: T201 - the report is this command's output
    if args.csv:
        write_csv(args.csv, HEADER, episode_rows(scans))
    return 0 if len(scans) == len(results) and not broken else 1
