"""A recording session: a graph file run by vt_runtime, its raw streams recorded per episode.

The graph is loaded, validated, given its executor and spawned by the function ``vt-graph run``
uses, :func:`vt_runtime.graph_start.prepare_graph` (the per-episode recorder attaches between
building the executor and spawning the nodes, as ``vt-graph run``'s whole-graph recorder does),
optionally with a bag played into it by vt_runtime's :class:`~vt_runtime.player.Player`;
episodes are written by vt_runtime's recorder through :class:`~vt_dataset.recorder.EpisodeRecorder`.
The clock is the graph's (``realtime: true``, or ``--realtime``): the wall clock on the robot,
the bag's as fast as possible when replaying. The spinning is this module's own: a session also
ends after ``--episodes`` episodes.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vt_dataset.recorder import EpisodeRecorder
from vt_msgs_py.errors import ConfigError
from vt_runtime.callback_failures import CallbackFailures
from vt_runtime.graph import Graph
from vt_runtime.graph_start import prepare_graph
from vt_runtime.player import Player
from vt_runtime.stop_signals import finishing

_LOG = logging.getLogger('vt.dataset.session')
_STEP_S = 0.1


@dataclasses.dataclass(frozen=True)
class SessionConfig:
    """What ``vt-dataset record`` was asked to do.

    :param bag: a recording played into the graph (replaying a session, or tests).
    :param params: ``NODE.PARAMETER:=VALUE`` overrides, as ``vt-graph run --param``.
    :param realtime: force the clock; ``None``: what the graph file asks for.
    :param start: open the first episode at once.
    :param duration_s: end the session after this long on the session's clock, seconds.
    :param episodes: end the session once this many episodes are closed.
    :param name: node name of the start/stop services.
    """

    graph: Path
    output: Path
    task: str
    operator: str = ''
    topics: tuple[str, ...] | None = None
    bag: Path | None = None
    params: tuple[str, ...] = ()
    realtime: bool | None = None
    start: bool = False
    duration_s: float | None = None
    episodes: int | None = None
    name: str = 'vt_dataset_recorder'


@dataclasses.dataclass
class SessionResult:
    graph: Graph
    realtime: bool
    episodes: list[Path]
    counts: list[int]
    #: every callback failure of the session, counted (the first few kept whole)
    callback_errors: CallbackFailures
    interrupted: bool = False
    #: the reason a node gave when it ended the session (``NodeContext.request_shutdown``)
    ended_by: str | None = None
    #: per episode, messages lost plus recording errors (0: the episode holds everything)
    losses: list[int] = dataclasses.field(default_factory=list)
    #: corrupt chunks of the played bag (``--bag``) skipped: the episodes lack what they held
    skipped_chunks: int = 0


class Session:
    """Builds the graph and the recorder; :meth:`run` spins until the session ends.

    :raises ConfigError: a bad graph, parameter override or argument (before anything runs).
    """

    def __init__(self, config: SessionConfig) -> None:
        if config.duration_s is not None and not config.duration_s > 0:
            raise ConfigError('--duration', '', f'{config.duration_s!r} s is not positive')
        if config.episodes is not None and config.episodes < 1:
            raise ConfigError('--episodes', '', f'{config.episodes!r} is not >= 1')
        self.config = config
        prepared = prepare_graph(config.graph, config.params, config.realtime, config.bag, config.duration_s)
        self.graph, self.realtime, self.executor = prepared.graph, prepared.realtime, prepared.executor
        self.recorder = EpisodeRecorder(config.output, config.task, config.operator, config.topics,
                                        {'graph': self.graph.path.name, 'recorded_by': 'vt-dataset record'})
        self.ctx = self.recorder.attach(self.executor, config.name)
        self.nodes: dict[str, Any] = {}
        self.player: Player | None = None
        try:
            self.nodes = prepared.spawn()
            if config.bag is not None:
                self.player = Player(self.executor, config.bag, recorder=self.recorder)  # type: ignore[arg-type]
        except BaseException:
            self.executor.shutdown()
            raise

    def request_stop(self, reason: str = 'stop requested') -> None:
        """End the session at the next step (thread-safe), as a node's ``request_shutdown`` does."""
        self.executor.request_shutdown(reason)

    def _done(self, end_ns: int | None, now_ns: int) -> bool:
        config = self.config
        if self.executor.shutdown_requested:  # a node (NodeContext.request_shutdown) or request_stop
            return True
        if config.episodes is not None and len(self.recorder.episodes) >= config.episodes:
            return True
        if end_ns is not None and now_ns >= end_ns:
            return True
        return end_ns is None and self.player is not None and self.player.done

    def run(self, on_start: Callable[[Session], None] | None = None) -> SessionResult:
        """Spin until ``--duration``, ``--episodes``, the bag's end, a node ending the run, or Ctrl-C; close all.

        :param on_start: called once the graph is built, before the first spin (a test probe).
        """
        config, executor = self.config, self.executor
        interrupted = False
        try:
            if self.player is not None:
                self.player.start()
            if config.start:
                self.recorder.start(self.ctx.now_ns())
            if on_start is not None:
                on_start(self)
            # a step of the system clock moves the end with it (see Executor.now_and_clock_steps_ns)
            begin, steps = executor.now_and_clock_steps_ns()
            end_ns: int | None = None
            if config.duration_s is not None:
                end_ns = begin + int(config.duration_s * 1e9)
            elif self.player is not None and not self.realtime:
                end_ns = self.player.end_ns + int(_STEP_S * 1e9)
            wall_start = time.monotonic()
            while True:
                now, stepped = executor.now_and_clock_steps_ns()
                if end_ns is not None:
                    end_ns, steps = end_ns + stepped - steps, stepped
                if self._done(end_ns, now):
                    break
                step = _STEP_S if end_ns is None else max(min(_STEP_S, (end_ns - now) / 1e9), 1e-9)
                executor.spin_for(step)
            _LOG.debug('session ran %.2f s of wall time', time.monotonic() - wall_start)
        except KeyboardInterrupt:
            interrupted = True
            _LOG.info('interrupted: closing the open episode')
        finally:
            ended_by = executor.shutdown_reason if executor.shutdown_requested else None
            if ended_by:
                _LOG.info('the graph ended the session: %s', ended_by)
            with finishing():  # no stop signal may cut the open episode's bag short
                if self.recorder.recording:
                    self.recorder.stop()
                executor.shutdown()
        skipped = self.player.read_stats.skipped_chunks if self.player is not None else 0
        return SessionResult(self.graph, self.realtime, list(self.recorder.episodes), list(self.recorder.counts),
                             executor.callback_errors, interrupted, ended_by, list(self.recorder.losses), skipped)
