"""Record demonstrations: run a graph and write each episode's raw streams to its own rosbag2 folder.

Runs GRAPH in-process on the wall clock (vt_runtime) and records, per episode, the raw streams
only (images, camera_info, joint states, raw taxels, gripper) to ``OUTPUT/episode_NNNN`` with the
task and operator in the metadata's custom_data. Episodes start and stop with Enter (on a TTY) or
the std_srvs/Trigger services ``/vt_dataset_recorder/start`` and ``/vt_dataset_recorder/stop``.
Ctrl-C closes an open episode cleanly.

Example::

    vt-dataset record config/graphs/robot.yaml --task "pick up the cube" --operator alice -o demos/cube
"""

from __future__ import annotations

import argparse
import logging
import sys
import threading
import time

from vt_dataset.recorder import EpisodeRecorder
from vt_runtime.executor import Executor
from vt_runtime.graph import load_graph

_LOG = logging.getLogger('vt.dataset.record')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('graph', metavar='GRAPH', help='graph file (YAML: nodes, parameters, remappings)')
    parser.add_argument('--task', required=True, help='the task, stored with every episode (its prompt later)')
    parser.add_argument('--operator', default='', help='who demonstrates (stored with every episode)')
    parser.add_argument('-o', '--output', required=True, help='folder for episode_NNNN bags')
    parser.add_argument('--topics', default=None, help='comma-separated topics to record instead of every raw stream')
    parser.add_argument('--start', action='store_true', help='start the first episode at once')
    parser.add_argument('--duration', type=float, default=None, help='stop everything after this many seconds')
    parser.add_argument('--episodes', type=int, default=None, help='stop after this many episodes')
    parser.add_argument('--name', default='vt_dataset_recorder', help='node name of the start/stop services')


def run(args: argparse.Namespace) -> int:
    graph = load_graph(args.graph)
    topics = [t for t in args.topics.split(',') if t] if args.topics else None
    recorder = EpisodeRecorder(args.output, args.task, args.operator, topics)
    executor = Executor(realtime=True)
    for spec in graph.nodes:
        executor.spawn(spec.load_class(), spec.name, spec.namespace, spec.resolved_parameters(), spec.remap_rules())
    ctx = recorder.attach(executor, args.name)
    if args.start:
        recorder.start(ctx.now_ns())
    if sys.stdin is not None and sys.stdin.isatty():
        def keys() -> None:
            for _line in sys.stdin:
                executor.call_soon_threadsafe(lambda: _LOG.info('%s', recorder.toggle(ctx.now_ns())[1]))
        threading.Thread(target=keys, name='vt-dataset-keys', daemon=True).start()
        _LOG.info('Enter starts/stops an episode; Ctrl-C quits')
    deadline = None if args.duration is None else time.monotonic() + args.duration
    try:
        while deadline is None or time.monotonic() < deadline:
            executor.spin_once(0.1)
            if args.episodes is not None and len(recorder.episodes) >= args.episodes:
                break
    except KeyboardInterrupt:
        _LOG.info('interrupted')
    finally:
        if recorder.recording:
            recorder.stop()
        executor.shutdown()
    for folder in recorder.episodes:
        print(folder)  # noqa: T201 - command output: the episodes written
    return 0
