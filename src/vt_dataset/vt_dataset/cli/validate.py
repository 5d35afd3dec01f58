"""Check a dataset folder against the LeRobot v2.1 layout rules (what openpi's pinned LeRobot reads).

Lists every broken rule: meta files and info.json fields, features, contiguous episode and
frame indices, timestamps = frame_index / fps, stats shapes, one parquet and one MP4 per camera
per episode (decoded: frame count and presentation times, unless ``--no-videos``).

Example::

    vt-dataset validate datasets/avg_arrow
"""

from __future__ import annotations

import argparse

from vt_dataset.lerobot.validate import validate


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('roots', nargs='+', metavar='DIR', help='LeRobot dataset folders')
    parser.add_argument('--no-videos', action='store_true', help='do not decode the MP4s')


def run(args: argparse.Namespace) -> int:
    bad = 0
    for root in args.roots:
        problems = validate(root, check_videos=not args.no_videos)
        print(f'{root}: ' + ('valid LeRobot v2.1 dataset' if not problems else f'{len(problems)} problem(s)'))  # noqa: T201
        for problem in problems:
            print(f'  {problem}')  # noqa: T201
        bad += bool(problems)
    return 1 if bad else 0
