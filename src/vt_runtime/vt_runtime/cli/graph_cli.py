"""vt-graph: run or check a graph file with the in-process executor (no ROS needed).

Examples::

    vt-graph check config/graph/replay_sample.yaml
    vt-graph run config/graph/replay_sample.yaml --bag data/sample --record out/replay_1
    vt-graph run config/graph/sim_demo.yaml --duration 20 --param overlay.alpha:=0.5

Exit codes: 0 ok; 1 the graph failed while running (a callback raised, a bag turned out
corrupt half-way); 2 bad arguments or configuration (nothing ran). SIGTERM and SIGHUP (a
supervisor, ``timeout``, ``docker stop``, a closed terminal) stop a run as Ctrl-C does: the
nodes are shut down and a ``--record`` bag is finished (summary and ``metadata.yaml``). On the robot the same
file runs under ROS with ``ros2 launch vt_runtime graph.launch.py graph:=FILE``.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from vt_msgs_py.errors import VtError
from vt_runtime.cli.graph_check import check_graph, format_report
from vt_runtime.cli.graph_run import GraphRuntimeError, RunConfig, RunResult, run_graph
from vt_runtime.stop_signals import stop_signals_interrupt

_LOG = logging.getLogger('vt.graph')
_GRAPH_HELP = ('the graph file (YAML): top-level "realtime" and "nodes", each with package, executable, '
               'name, optional namespace, parameters (dicts or params files relative to the graph file) '
               'and remappings ("from:=to" or [from, to])')
_PARAM_HELP = ('override one node parameter, NODE.NAME:=VALUE (NODE is the node name or its full name; '
               'VALUE is YAML, as with ros2 run -p); repeatable, applied after the graph\'s parameters')


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='vt-graph', description=__doc__.split('\n\n')[0],
        epilog='Examples:\n  vt-graph check config/graph/replay_sample.yaml\n'
               '  vt-graph run config/graph/replay_sample.yaml --bag data/sample --record out/replay_1\n'
               'Exit codes: 0 ok, 1 runtime failure, 2 bad arguments or configuration.',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--log-level', default='warning', choices=['debug', 'info', 'warning', 'error'],
                        help='how much the nodes and the runtime log to stderr (default: warning)')
    verbs = parser.add_subparsers(dest='verb', required=True, metavar='{run,check}')

    run = verbs.add_parser('run', help='run a graph in-process', description=(
        'Run the graph on a fresh in-process executor. With --bag the bag is replayed into it on '
        "the bag's clock, as fast as possible (the wall clock instead if the graph sets realtime: true "
        'or --realtime is given); without --bag it runs for --duration (or, in real time, until Ctrl-C).'))
    run.add_argument('graph', type=Path, help=_GRAPH_HELP)
    run.add_argument('--bag', type=Path, metavar='IN',
                     help='a rosbag2 folder or .mcap file to play into the graph, each message at its log time')
    run.add_argument('--record', type=Path, metavar='OUT',
                     help='record every topic (inputs and outputs) into this new rosbag2 folder')
    run.add_argument('--duration', type=float, metavar='S',
                     help="seconds to run, of the executor's clock (default: until the bag ends)")
    run.add_argument('--param', action='append', default=[], metavar='NODE.NAME:=VALUE', help=_PARAM_HELP)
    run.add_argument('--realtime', action=argparse.BooleanOptionalAction, default=None,
                     help='force the wall clock (--realtime) or the simulated clock (--no-realtime); default: '
                          'what the graph file says (realtime is needed with ptys, sockets or servers)')
    run.add_argument('--no-progress', action='store_true', help='do not draw the progress bar')

    check = verbs.add_parser('check', help='validate a graph and print its nodes and topics', description=(
        'Validate the graph file, then construct its nodes without running them to print every '
        'resolved topic and service with its publishers and subscribers.'))
    check.add_argument('graph', type=Path, help=_GRAPH_HELP)
    check.add_argument('--param', action='append', default=[], metavar='NODE.NAME:=VALUE', help=_PARAM_HELP)
    check.add_argument('--no-spawn', action='store_true',
                       help='only validate the file; do not construct the nodes (topics are then not listed)')
    return parser


def _say(text: str) -> None:
    sys.stdout.write(text if text.endswith('\n') else text + '\n')


def summarize(result: RunResult) -> str:
    """The lines ``vt-graph run`` prints when it is done."""
    span = (result.end_ns - result.start_ns) / 1e9
    clock = 'wall clock' if result.realtime else 'simulated clock'
    lines = [f'{result.graph.path.name}: ran {len(result.nodes)} node(s) for {span:.2f} s ({clock}) '
             f'in {result.wall_s:.2f} s' + (' (interrupted)' if result.interrupted else '')
             + (f' (ended by {result.ended_by})' if result.ended_by else '')]
    if result.player is not None:
        p = result.player
        lines.append(f'  replayed {p.bag}: {p.decoded} messages decoded and delivered, {p.copied_raw} copied '
                     f'unread, {p.skipped} skipped' + (f', {p.decode_errors} undecodable' if p.decode_errors else '')
                     + (f'; {p.read_stats.skipped_chunks} corrupt chunk(s) of the bag skipped (see the warnings)'
                        if p.read_stats.skipped_chunks else ''))
    for topic, count in sorted(result.delivered.items()):
        lines.append(f'  {topic}: {count} messages')
    if result.recorder is not None:
        rec = result.recorder
        lines.append(f'  recorded {rec.message_count} messages to {rec.folder}'
                     + (f'; FAILED: {rec.dropped} dropped, {rec.errors} recording error(s) (see the log)'
                        if rec.dropped or rec.errors else ''))
    lines += [f'  {line}' for line in result.callback_errors.summary()]
    return '\n'.join(lines) + '\n'


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), format='[%(levelname)s] [%(name)s] %(message)s')
    try:
        if args.verb == 'check':
            _say(format_report(check_graph(args.graph, spawn=not args.no_spawn, params=args.param)))
            return 0
        with stop_signals_interrupt():
            result = run_graph(RunConfig(graph=args.graph, bag=args.bag, record=args.record,
                                         duration_s=args.duration, params=tuple(args.param),
                                         realtime=args.realtime, progress=not args.no_progress))
    except GraphRuntimeError as exc:
        sys.stderr.write(f'vt-graph: {exc}\n')
        return 1
    except VtError as exc:
        sys.stderr.write(f'vt-graph: error: {exc}\n')
        return 2
    except Exception:  # noqa: BLE001 - a node's bug: report it with its traceback, exit 1
        _LOG.exception('vt-graph %s failed', args.verb)
        return 1
    _say(summarize(result))
    return result.exit_code


if __name__ == '__main__':
    sys.exit(main())
