"""Record demonstrations: run a graph and write each episode's raw streams to its own rosbag2 folder.

Runs GRAPH (a vt_runtime graph file, loaded and spawned exactly as ``vt-graph run`` does) on its
clock and records, per episode, the raw streams only (images, camera_info, joint states, raw
taxels, gripper) to ``OUTPUT/episode_NNNN`` with the task and operator in the metadata's
custom_data. Episodes start and stop with Enter (on a TTY) or the std_srvs/Trigger services
``/vt_dataset_recorder/start`` and ``/vt_dataset_recorder/stop``; ``--start``, ``--duration`` and
``--episodes`` script a session. Ctrl-C (or SIGTERM) closes an open episode cleanly. Prints one
line per episode written: its folder and message count.

Example::

    vt-dataset record config/graph/sim_demo.yaml --task "lift the cube" --operator alice -o demos/lift --start
    vt-dataset record config/graph/replay_sample.yaml --bag data/sample --task "pick up the cube" \\
        -o /tmp/demos --start --duration 2
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
from pathlib import Path

from vt_dataset.session import Session, SessionConfig
from vt_runtime.stop_signals import stop_signals_interrupt

_LOG = logging.getLogger('vt.dataset.record')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('graph', metavar='GRAPH', type=Path,
                        help='vt_runtime graph file (YAML: nodes, parameters, remappings; see vt-graph)')
    parser.add_argument('--task', required=True, help='the task, stored with every episode (its prompt later)')
    parser.add_argument('--operator', default='', help='who demonstrates (stored with every episode)')
    parser.add_argument('-o', '--output', required=True, type=Path, help='folder for episode_NNNN bags')
    parser.add_argument('--topics', default=None, help='comma-separated topics to record instead of every raw stream')
    parser.add_argument('--bag', type=Path, default=None,
                        help='play this recording into the graph (as vt-graph run --bag), e.g. to re-record a session')
    parser.add_argument('--param', action='append', default=[], metavar='NODE.NAME:=VALUE',
                        help='override one node parameter (YAML value, as vt-graph run --param); repeatable')
    parser.add_argument('--realtime', action=argparse.BooleanOptionalAction, default=None,
                        help='force the wall clock or the simulated (bag) clock; default: what the graph file says')
    parser.add_argument('--start', action='store_true', help='start the first episode at once')
    parser.add_argument('--duration', type=float, default=None,
                        help='end the session after this many seconds of its clock (an open episode is closed)')
    parser.add_argument('--episodes', type=int, default=None, help='end the session after this many episodes')
    parser.add_argument('--name', default='vt_dataset_recorder', help='node name of the start/stop services')


def _bind_enter(session: Session) -> None:
    """Enter on a TTY toggles an episode (read on a thread, handed to the executor thread)."""
    stdin = sys.stdin
    if stdin is None or not stdin.isatty():
        return
    recorder, ctx, executor = session.recorder, session.ctx, session.executor

    def toggle() -> None:
        _LOG.info('%s', recorder.toggle(ctx.now_ns())[1])

    def keys() -> None:
        for _line in stdin:
            executor.call_soon_threadsafe(toggle)

    threading.Thread(target=keys, name='vt-dataset-keys', daemon=True).start()
    _LOG.info('Enter starts/stops an episode; Ctrl-C ends the session')


def run(args: argparse.Namespace) -> int:
    topics = tuple(t for t in args.topics.split(',') if t) if args.topics else None
    config = SessionConfig(args.graph, args.output, args.task, args.operator, topics, args.bag, tuple(args.param),
                           args.realtime, args.start, args.duration, args.episodes, args.name)
    with stop_signals_interrupt():  # SIGTERM/SIGHUP (a supervisor) close the open episode like Ctrl-C, once
        session = Session(config)
        _bind_enter(session)
        result = session.run()
    for folder, count, lost in zip(result.episodes, result.counts, result.losses, strict=True):
        sys.stdout.write(f'{folder}\t{count} messages' + (f'\t{lost} LOST (see the log)' if lost else '') + '\n')
    for line in result.callback_errors.summary():
        _LOG.error('%s', line)
    if result.skipped_chunks:
        _LOG.error('%s: %d corrupt chunk(s) skipped (see the warnings): the episodes lack what they held',
                   config.bag, result.skipped_chunks)
    return 1 if result.callback_errors or any(result.losses) or result.skipped_chunks else 0
