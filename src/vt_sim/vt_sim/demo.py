"""``make demo`` / ``vt-sim demo``: ``vt-graph run config/graph/sim_demo.yaml``, then the demo's products.

The run is vt_runtime's own: :func:`vt_runtime.cli.graph_run.run_graph` loads the graph file, spawns
its nodes (sim + sensor driver through a pty + overlay + policy bridge + scripted policy server +
the episode runner) on the wall clock and records every topic with :class:`vt_runtime.recorder.Recorder`
into ``OUT/recording``, exactly as ``vt-graph run config/graph/sim_demo.yaml --record OUT/recording``
does. The only differences are two kinds of ``--param`` override, printed with the equivalent
command: a free TCP port for the policy server (and the bridge) and a private pty link for the pads,
so that two runs (two demos, a demo and the test suite) never collide. The run ends when the
episode node (``end_run: true``) says the episode is over, or after ``--timeout`` seconds.

Afterwards, from the recording alone: ``external_overlay.mp4`` (the overlaid external view the
policy saw) and ``contact_sheet.png`` (the grasp in every overlay variant, zoomed on the gripper).
It prints what it did, where the files are, and whether the object was lifted (exit 0 only then).
It runs in the checkout root whatever the working directory (the graph's paths are relative to
it, as for ``make demo``); ``--out`` and ``--graph`` are taken relative to where it was started.

Example::

    .venv/bin/python -m vt_sim.demo                      # -> out/demo_<time>/
    vt-sim demo --out out/demo_try --timeout 90
"""

from __future__ import annotations

import argparse
import datetime
import logging
import os
import socket
import sys
import tempfile
import time
from pathlib import Path

from vt_msgs_py.errors import VtError
from vt_overlay.rig import load_rig
from vt_runtime.cli.graph_run import RunConfig, RunResult, run_graph
from vt_runtime.graph import Graph, load_graph
from vt_sim.cli import emit
from vt_sim.demo_episode import DemoEpisodeNode, EpisodeResult
from vt_sim.demo_products import write_contact_sheet, write_overlay_video
from vt_sim.paths import workspace_root
from vt_sim.scene import resolve_rig_file

_LOG = logging.getLogger('vt_sim.demo')
DEFAULT_GRAPH = 'config/graph/sim_demo.yaml'
DEFAULT_RIG = 'config/rig/sim_xarm7.yaml'


def free_port() -> int:
    """A TCP port nobody listens on right now (the OS picks it)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def private_endpoints(graph: Graph, pty_link: Path, port: int) -> list[str]:
    """``NODE.PARAM:=VALUE`` overrides giving this run its own policy port and pads pty link.

    Applies to the nodes of the graph by what they are (package and executable), whatever their
    names: ``vt_sim/scripted_policy.port``, ``vt_policy_bridge/bridge_node.policy_port``,
    ``vt_sim/sim_node.tactile_link`` and ``vt_sensor_driver/driver_node.port``.
    """
    targets = {('vt_sim', 'scripted_policy'): ('port', port), ('vt_policy_bridge', 'bridge_node'): ('policy_port', port),
               ('vt_sim', 'sim_node'): ('tactile_link', str(pty_link)),
               ('vt_sensor_driver', 'driver_node'): ('port', str(pty_link))}
    out = []
    for node in graph.nodes:
        found = targets.get((node.package, node.executable))
        if found is not None:
            out.append(f'{node.fully_qualified_name}.{found[0]}:={found[1]}')
    return out


def episode_of(result: RunResult) -> EpisodeResult:
    """The episode node's result, or a ``VtError`` if the graph has no vt_sim ``demo_episode`` node."""
    for node in result.nodes.values():
        if isinstance(node, DemoEpisodeNode):
            return node.result
    raise VtError(f'{result.graph.path.name}: no vt_sim demo_episode node, so nothing started the episode')


def run_demo(graph_path: Path, out: Path, timeout_s: float, extra_params: tuple[str, ...] = ()) -> int:
    """Run the demo graph once with ``run_graph``, then write the products; returns the exit status (0: lifted).

    :param timeout_s: end the run after this many seconds of wall clock if the episode has not.
    :param extra_params: more ``NODE.PARAM:=VALUE`` overrides (after the private endpoints).
    :raises VtError: bad graph or parameters (ConfigError), the run failed (GraphRuntimeError).
    """
    out.mkdir(parents=True, exist_ok=True)
    recording = out / 'recording'
    start = time.monotonic()
    graph = load_graph(graph_path)
    with tempfile.TemporaryDirectory(prefix='vt_sim_demo_') as tmp:
        params = (*private_endpoints(graph, Path(tmp) / 'pads', free_port()), *extra_params)
        command = ' '.join(['vt-graph run', _shown(graph_path), '--record', str(recording),
                            *(f'--param {p}' for p in params)])
        emit(f'running: {command}')
        emit(f'  until the episode node ends the run (at most {timeout_s:g} s) ...')
        result = run_graph(RunConfig(graph=graph_path, record=recording, duration_s=timeout_s, params=params,
                                     progress=False))
    episode = episode_of(result)
    rig = load_rig(resolve_rig_file(DEFAULT_RIG))
    camera = rig.camera('external')
    video, sheet_path = out / 'external_overlay.mp4', out / 'contact_sheet.png'
    frames = write_overlay_video(recording, camera.overlay_topic, video)
    sheet = write_contact_sheet(recording, rig, 'external', sheet_path)
    wall = time.monotonic() - start
    span = (result.end_ns - result.start_ns) / 1e9
    ended = f'ended by {result.ended_by}' if result.ended_by else (
        'interrupted' if result.interrupted else 'ended by the timeout')
    emit(f'graph {result.graph.path.name}: {len(result.nodes)} nodes for {span:.1f} s on the wall clock ({ended})')
    emit(f'episode: {episode.reason or "did not finish within the timeout"}')
    emit(f'  started: {episode.start_message or "no"}')
    first = f'{episode.first_contact_s:.1f} s' if episode.first_contact_s is not None else 'never'
    emit(f'  first contact at {first}; peak normalized |z| {episode.peak_contact:.2f}; object up to '
         f'{episode.max_height_m * 100:.1f} cm; episode {episode.duration_s:.1f} s')
    for line in result.callback_errors.summary(limit=5):
        emit(f'  {line}')
    count = result.recorder.message_count if result.recorder is not None else 0
    emit(f'recording: {recording} ({count} messages, every topic)')
    emit(f'video:     {video} ({frames} frames of {camera.overlay_topic})' if frames
         else f'video:     not written: nothing was published on {camera.overlay_topic}')
    emit(f'contact sheet: {sheet_path} ({sheet.describe()})' if sheet.written
         else f'contact sheet: not written: {sheet.describe()}')
    emit(f'wall time: {wall:.1f} s (run and products)')
    emit(f'LIFTED: {"yes" if episode.lifted else "no"}')
    return 0 if episode.lifted else 1


def _shown(path: Path) -> str:
    """``path`` relative to the checkout when it is inside it (what the user would type there)."""
    try:
        return str(path.resolve().relative_to(workspace_root()))
    except ValueError:
        return str(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='vt-sim demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--graph', type=Path, default=None,
                        help=f'graph file to run (default: the checkout\'s {DEFAULT_GRAPH}); it needs a vt_sim '
                             'demo_episode node')
    parser.add_argument('--out', type=Path, default=None,
                        help='output folder for recording/, external_overlay.mp4 and contact_sheet.png '
                             '(default: out/demo_<date-time>); recording/ must not exist yet')
    parser.add_argument('--timeout', type=float, default=100.0,
                        help='end the run after this many seconds of wall clock if the episode has not (default 100)')
    parser.add_argument('--param', action='append', default=[], metavar='NODE.NAME:=VALUE',
                        help='override a node parameter, as vt-graph run --param (repeatable)')
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format='%(levelname)s %(name)s: %(message)s')
    graph = (args.graph or workspace_root() / DEFAULT_GRAPH).resolve()
    out = (args.out or Path('out') / datetime.datetime.now().strftime('demo_%Y%m%d_%H%M%S')).resolve()
    started_in = Path.cwd()
    os.chdir(workspace_root())  # the graph's relative paths (rig, scale file, URDF) are the checkout's
    try:
        return run_demo(graph, out, args.timeout, tuple(args.param))
    except VtError as error:
        emit(f'vt-sim demo: {error}', sys.stderr)
        return 2
    finally:
        os.chdir(started_in)


if __name__ == '__main__':
    sys.exit(main())
