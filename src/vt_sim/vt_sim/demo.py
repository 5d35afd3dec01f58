"""``make demo`` / ``vt-sim demo``: one closed-loop grasp-and-lift on the simulated rig, in real time.

Runs the graph file (default ``config/graph/sim_demo.yaml``: sim + sensor driver through a pty +
overlay + policy bridge + scripted policy server + the episode runner) in the in-process executor
on the wall clock, records every topic to a rosbag2 folder, and afterwards writes an MP4 of the
external overlay and a contact sheet of all overlay variants at the moment of strongest contact.
It prints what it did, where the files are, and whether the object was lifted (exit 0 only then).

Example::

    .venv/bin/python -m vt_sim.demo                      # -> out/demo_<time>/
    vt-sim demo --out out/demo_try --timeout 90
"""

from __future__ import annotations

import argparse
import datetime
import logging
import queue
import sys
import threading
import time
from pathlib import Path
from typing import Any

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.errors import VtError
from vt_overlay.rig import load_rig
from vt_runtime.executor import Executor
from vt_runtime.graph import load_graph
from vt_sim.cli import emit
from vt_sim.demo_episode import DemoEpisodeNode
from vt_sim.demo_products import write_contact_sheet, write_overlay_video
from vt_sim.paths import workspace_root
from vt_sim.scene import resolve_rig_file

_LOG = logging.getLogger('vt_sim.demo')
DEFAULT_GRAPH = 'config/graph/sim_demo.yaml'


class _Recorder:
    """Writes every delivered message on a thread, so serialization never stalls the real-time loop."""

    def __init__(self, folder: Path) -> None:
        self.writer = BagWriter(folder, custom_data={'vt_sim.demo': 'closed-loop grasp-and-lift'})
        self._queue: queue.Queue[tuple[str, str, Any, int] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._run, name='vt-sim-recorder', daemon=True)
        self.errors = 0
        self._thread.start()

    def tap(self, topic: str, msgtype: str, msg: Any, stamp_ns: int) -> None:
        self._queue.put((topic, msgtype, msg, stamp_ns))

    def _run(self) -> None:
        while (item := self._queue.get()) is not None:
            topic, msgtype, msg, stamp = item
            try:
                self.writer.write(topic, msg, stamp, msgtype=msgtype)
            except VtError as exc:  # one bad message must not lose the rest of the recording
                self.errors += 1
                _LOG.warning('not recorded: %s: %s', topic, exc)

    def finish(self) -> int:
        self._queue.put(None)
        self._thread.join()
        self.writer.finish()
        return self.writer.message_count


def spawn_graph(ex: Executor, graph_path: Path, overrides: dict[str, dict[str, Any]] | None = None,
                skip: tuple[str, ...] = ()) -> list[Any]:
    """Construct every node of a graph file in ``ex``.

    :param overrides: node name -> parameter overrides (e.g. a free port, a private pty link).
    :param skip: node names to leave out.
    :raises ConfigError: naming the graph file and field for an unknown package or executable.
    """
    graph = load_graph(graph_path, check_nodes=not skip)
    nodes = []
    for spec in graph.nodes:
        if spec.name in skip:
            continue
        params = spec.resolved_parameters((overrides or {}).get(spec.name))
        nodes.append(ex.spawn(spec.load_class(), spec.name, spec.namespace, params, spec.remap_rules()))
    return nodes


def run_demo(graph_path: Path, out: Path, timeout_s: float) -> int:
    """Run the demo graph once; returns the exit status (0: lifted)."""
    out.mkdir(parents=True, exist_ok=True)
    recording = out / 'recording'
    recorder = _Recorder(recording)
    start = time.monotonic()
    episode: DemoEpisodeNode | None = None
    with Executor(realtime=True) as ex:
        ex.add_tap(recorder.tap)
        nodes = spawn_graph(ex, graph_path)
        episodes = [n for n in nodes if isinstance(n, DemoEpisodeNode)]
        if not episodes:
            raise VtError(f'{graph_path.name}: no vt_sim demo_episode node, so nothing starts the episode')
        episode = episodes[0]
        emit(f'graph {graph_path.name}: {len(nodes)} nodes running on the wall clock; waiting for the episode ...')
        ex.spin_until(episode.finished.is_set, timeout_s=timeout_s)
    count = recorder.finish()
    wall = time.monotonic() - start
    result = episode.result
    rig = load_rig(resolve_rig_file('config/rig/sim_xarm7.yaml'))
    camera = rig.camera('external')
    video, sheet = out / 'external_overlay.mp4', out / 'contact_sheet.png'
    frames = write_overlay_video(recording, camera.overlay_topic, video)
    stamp, contact = write_contact_sheet(recording, rig, 'external', sheet)
    emit(f'episode: {result.reason or "did not finish within the timeout"}')
    emit(f'  started: {result.start_message or "no"}')
    first = f'{result.first_contact_s:.1f} s' if result.first_contact_s is not None else 'never'
    emit(f'  first contact at {first}; peak normalized |z| {result.peak_contact:.2f}; object up to '
         f'{result.max_height_m * 100:.1f} cm; episode {result.duration_s:.1f} s, run {wall:.1f} s wall')
    emit(f'recording: {recording} ({count} messages, every topic)')
    emit(f'video:     {video} ({frames} frames of {camera.overlay_topic})' if frames
         else f'video:     not written: nothing was published on {camera.overlay_topic}')
    emit(f'contact sheet: {sheet}' + (f' (frame at peak contact, mean |s| {contact:.2f})' if stamp else ' (no contact)'))
    emit(f'LIFTED: {"yes" if result.lifted else "no"}')
    return 0 if result.lifted else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='vt-sim demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--graph', type=Path, default=None, help=f'graph file (default: {DEFAULT_GRAPH})')
    parser.add_argument('--out', type=Path, default=None, help='output folder (default: out/demo_<date-time>)')
    parser.add_argument('--timeout', type=float, default=100.0, help='give up after this many seconds (default 100)')
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format='%(levelname)s %(name)s: %(message)s')
    graph = args.graph or workspace_root() / DEFAULT_GRAPH
    out = args.out or Path('out') / datetime.datetime.now().strftime('demo_%Y%m%d_%H%M%S')
    try:
        return run_demo(graph, out, args.timeout)
    except VtError as error:
        emit(f'vt-sim demo: {error}', sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
