"""The replay demo: the sample recording through the graph, on the bag's clock, recorded to out/.

    python -m vt_runtime.demo                      # what `make demo` runs until the simulated rig exists
    python -m vt_runtime.demo --bag data/sample --graph config/graph/replay_sample.yaml --out out/demo

It replays ``data/sample`` through ``config/graph/replay_sample.yaml`` (the overlay on both
cameras, and a topic monitor), records every topic — the inputs and the overlay images — into a
new rosbag2 folder under ``out/demo/``, and prints what ran, what each topic carried and where
the recording is (open it in Foxglove, or ``vt-overlay``/rosbags).
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from vt_msgs_py.bag import open_bag
from vt_msgs_py.errors import VtError
from vt_runtime.cli.graph_cli import summarize
from vt_runtime.cli.graph_run import GraphRuntimeError, RunConfig, RunResult, run_graph

SAMPLE = Path('data/sample')
GRAPH = Path('config/graph/replay_sample.yaml')
OUT = Path('out/demo')
_LEVELS = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}


def checkout_root() -> Path:
    """The working directory if it is a checkout (``make demo``), else the one this file lives in."""
    cwd = Path.cwd()
    if (cwd / GRAPH).is_file():
        return cwd
    return Path(__file__).resolve().parents[3]


def build_parser() -> argparse.ArgumentParser:
    root = checkout_root()
    parser = argparse.ArgumentParser(prog='python -m vt_runtime.demo', description=__doc__.split('\n\n')[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--bag', type=Path, default=root / SAMPLE,
                        help='the recording to replay (default: the checkout\'s data/sample)')
    parser.add_argument('--graph', type=Path, default=root / GRAPH,
                        help='the graph file to run (default: config/graph/replay_sample.yaml)')
    parser.add_argument('--out', type=Path, default=root / OUT,
                        help='parent folder of the new recording (default: out/demo); a new '
                             'replay_<date>_<time> folder is created in it')
    parser.add_argument('--no-progress', action='store_true', help='do not draw the progress bar')
    return parser


def last_statuses(folder: Path) -> dict[str, tuple[int, str]]:
    """``{status name: (level, message)}`` of the last ``/diagnostics`` messages in a recording."""
    statuses: dict[str, tuple[int, str]] = {}
    for message in open_bag(folder, topics='/diagnostics'):
        for status in message.decode().status:
            statuses[status.name] = (int(status.level), status.message)
    return statuses


def report(result: RunResult) -> str:
    """What the demo prints: the run summary plus what the monitor and the overlay saw."""
    lines = [summarize(result).rstrip()]
    monitor = next((n for n in result.nodes.values() if hasattr(n, 'summary')), None)
    if monitor is not None:
        lines.append('topic monitor (count, rate over the last seconds):')
        for topic, entry in monitor.summary().items():
            lines.append(f"  {topic}: {entry['count']} at {entry['rate_hz']:.1f} Hz")
    if result.recorder is not None:
        statuses = last_statuses(result.recorder.folder)
        if statuses:
            lines.append('last /diagnostics of each node:')
            for name, (level, message) in sorted(statuses.items()):
                lines.append(f'  [{_LEVELS.get(level, level)}] {name}: {message}')
        lines.append(f'output: {result.recorder.folder} (rosbag2: metadata.yaml + .mcap; open it in Foxglove, '
                     f'or read it with vt_msgs_py.bag.open_bag)')
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format='[%(levelname)s] [%(name)s] %(message)s')
    folder = args.out / time.strftime('replay_%Y%m%d_%H%M%S')
    suffix = 1
    while folder.exists():
        folder = args.out / f'{time.strftime("replay_%Y%m%d_%H%M%S")}_{suffix}'
        suffix += 1
    sys.stdout.write(f'replaying {args.bag} through {args.graph} (simulated clock, as fast as possible)\n')
    try:
        result = run_graph(RunConfig(graph=args.graph, bag=args.bag, record=folder,
                                     progress=not args.no_progress))
    except GraphRuntimeError as exc:
        sys.stderr.write(f'demo: {exc}\n')
        return 1
    except VtError as exc:
        sys.stderr.write(f'demo: error: {exc}\n')
        return 2
    sys.stdout.write(report(result))
    return result.exit_code


if __name__ == '__main__':
    sys.exit(main())
