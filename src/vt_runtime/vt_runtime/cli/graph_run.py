"""``vt-graph run``: run a graph file in-process, optionally replaying and recording a bag.

    vt-graph run config/graph/replay_sample.yaml --bag data/sample --record out/replay_1
    vt-graph run config/graph/sim_demo.yaml --duration 20 --param overlay.alpha:=0.5

With ``--bag`` the graph runs on the bag's clock as fast as it can (unless the graph or
``--realtime`` asks for the wall clock); ``--record`` writes every topic to a new rosbag2
folder. :func:`run_graph` is the library form the demo also uses; the graph is loaded, its clock
picked and its nodes spawned by :func:`vt_runtime.graph_start.prepare_graph`, as for vt_dataset's
recording sessions.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from vt_msgs_py.errors import ConfigError, VtError
from vt_runtime.callback_failures import CallbackFailures
from vt_runtime.executor import Executor
from vt_runtime.graph import Graph
from vt_runtime.graph_start import prepare_graph
from vt_runtime.player import Player
from vt_runtime.recorder import Recorder
from vt_runtime.stop_signals import finishing

_LOG = logging.getLogger('vt.graph')
_STEP_S = 0.1


class GraphRuntimeError(VtError):
    """The graph started but failed while running (exit code 1, not 2)."""


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """What ``vt-graph run`` was asked to do."""

    # the graph file
    graph: Path
    # a rosbag2 folder or .mcap to replay into the graph
    bag: Path | None = None
    # a new rosbag2 folder receiving every topic
    record: Path | None = None
    # seconds to run (of the executor's clock); None: until the bag ends (or Ctrl-C in real time)
    duration_s: float | None = None
    # NODE.PARAMETER:=VALUE overrides, applied after the graph's parameters
    params: tuple[str, ...] = ()
    # True/False forces the clock; None: real time only if the graph asks for it
    realtime: bool | None = None
    # draw a progress bar on a terminal
    progress: bool = True


@dataclasses.dataclass
class RunResult:
    """What happened, for the CLI summary and the demo."""

    graph: Graph
    realtime: bool
    nodes: dict[str, Any]
    delivered: dict[str, int]
    #: every callback failure of the run, counted (the first few kept whole)
    callback_errors: CallbackFailures
    start_ns: int
    end_ns: int
    wall_s: float
    interrupted: bool = False
    #: The reason a node gave when it ended the run (``NodeContext.request_shutdown``), else ``None``.
    ended_by: str | None = None
    player: Player | None = None
    recorder: Recorder | None = None

    @property
    def exit_code(self) -> int:
        """0, or 1 when a callback failed while running (the graph survived it, the run did not
        pass), the recording lost messages (refused topics, a full queue, a failing disk) or the
        played bag had corrupt chunks (skipped and warned of: the run saw less than the bag held)."""
        lost = self.recorder is not None and (self.recorder.errors or self.recorder.dropped)
        damaged = self.player is not None and self.player.read_stats.skipped_chunks
        return 1 if self.callback_errors or lost or damaged else 0


def _check(config: RunConfig) -> None:
    if config.duration_s is not None and not config.duration_s > 0:
        raise ConfigError('--duration', '', f'{config.duration_s!r} s is not positive')
    if config.record is not None and config.record.exists() and any(config.record.iterdir()):
        raise ConfigError('--record', '', f'{config.record} exists and is not empty; record to a new folder')


def run_graph(config: RunConfig) -> RunResult:
    """Build the graph on a fresh executor, run it, and shut everything down.

    :raises ConfigError: bad graph, parameters or arguments (before anything runs).
    :raises BagError: the bag cannot be read or the recording cannot be created.
    """
    _check(config)
    prepared = prepare_graph(config.graph, config.params, config.realtime, config.bag, config.duration_s)
    graph, realtime, executor = prepared.graph, prepared.realtime, prepared.executor
    recorder = Recorder(executor, config.record) if config.record is not None else None
    nodes: dict[str, Any] = {}
    player: Player | None = None
    wall_start = time.monotonic()
    start_ns = executor.now_ns()
    interrupted = False
    try:
        nodes = prepared.spawn()
        if config.bag is not None:
            player = Player(executor, config.bag, recorder=recorder)
            player.start()
        try:
            _spin(executor, config, player)
        except KeyboardInterrupt:
            interrupted = True
            _LOG.warning('interrupted: shutting the graph down')
        except VtError as exc:
            raise GraphRuntimeError(f'{graph.path.name}: failed at {executor.now_ns()} ns: {exc}') from exc
    finally:
        end_ns = executor.now_ns()
        ended_by = executor.shutdown_reason if executor.shutdown_requested else None
        with finishing():  # no stop signal (nor Ctrl-C) may cut the recording's finish short
            executor.shutdown()
            if recorder is not None:
                recorder.finish()
    return RunResult(
        graph=graph, realtime=realtime, nodes=nodes, delivered=dict(executor.bus.delivered),
        callback_errors=executor.callback_errors, start_ns=start_ns, end_ns=end_ns,
        wall_s=time.monotonic() - wall_start, interrupted=interrupted, ended_by=ended_by, player=player,
        recorder=recorder,
    )


def _spin(executor: Executor, config: RunConfig, player: Player | None) -> None:
    # a step of the system clock moves the end with it (see Executor.now_and_clock_steps_ns)
    begin, steps = executor.now_and_clock_steps_ns()
    if config.duration_s is not None:
        end: int | None = begin + int(config.duration_s * 1e9)
    elif player is not None:
        end = player.end_ns + int(_STEP_S * 1e9) if not executor.realtime else None
    else:
        end = None  # real time without a bag: until Ctrl-C
    total = None if end is None else (end - begin) / 1e9
    with tqdm(total=total, unit='s', desc='graph', disable=None if config.progress else True,
              bar_format='{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]') as bar:
        while not executor.shutdown_requested:
            now, stepped = executor.now_and_clock_steps_ns()
            if end is not None:
                end, steps = end + stepped - steps, stepped
                if now >= end:
                    break
            if end is None and player is not None and player.done:
                break
            step = _STEP_S if end is None else min(_STEP_S, (end - now) / 1e9)
            executor.spin_for(step)
            after, stepped_after = executor.now_and_clock_steps_ns()
            bar.update((after - now - (stepped_after - stepped)) / 1e9)  # time run, steps left out
