"""One policy episode: chunks in, safe commands out, one tick per control period.

:class:`Episode` ties the pieces together without owning any thread or timer: the bridge node
calls :meth:`Episode.tick` from its control timer, the benchmark from its own loop. Per tick:

1. collect a finished inference (chunk or error) from the worker;
2. read the measured robot (stale joint states -> hold);
3. ask the :class:`~vt_policy_bridge.chunking.ChunkExecutor` what to do;
4. if it wants a chunk, build the observation now (stale -> hold) and submit it;
5. decode the step against the reference pose, pass it through the safety layer, or hold
   (``server_lost`` when the server is down or failing; a plain wait otherwise);
6. end at the step budget, when the arm has held longer than ``max_hold_s``, or (aborted) when
   ``max_backend_failures`` robot commands failed with none gone through between them (see
   :meth:`~vt_policy_bridge.safety.SafetyLayer.check_backend`; the safety layer counts each
   one as ``backend_error`` and holds; a gripper fault or a disabled service must not leave the
   episode ``running`` while nothing reaches the arm). A command fails when the backend raises, or,
   for setpoints streamed from the backend's timer or thread, when its ``health()`` failure count
   grew since the last tick (checked first each tick; that tick then holds).

The reference of delta actions is the last commanded target, re-anchored to the measured pose
after every hold (``delta_reference: commanded``), or always the measured pose and joints
(``measured``); the node resolves its default ``auto`` per action kind
(:func:`vt_policy_bridge.node_setup.delta_reference`).
"""

from __future__ import annotations

import dataclasses
import enum
import logging
from typing import Any

import numpy as np

from vt_policy_bridge.actions import ActionDecoder, Pose
from vt_policy_bridge.chunking import ChunkExecutor
from vt_policy_bridge.errors import PolicyServerError, StaleObservationError
from vt_policy_bridge.observation import ObservationBuilder, RobotSnapshot
from vt_policy_bridge.safety import SafetyLayer, SentCommand
from vt_policy_bridge.schemas import ObservationSchema
from vt_policy_bridge.tasks import TaskPreset
from vt_policy_bridge.worker import InferenceOutcome, InferenceWorker, WorkerPool

_LOG = logging.getLogger('vt.policy.episode')


class EpisodeState(enum.Enum):
    ZEROING = 'zeroing'
    RUNNING = 'running'
    FINISHED = 'finished'      # step budget reached
    STOPPED = 'stopped'        # stop service
    ESTOPPED = 'estopped'
    FAILED = 'failed'          # collision reported by the operator, or zeroing failed
    ABORTED = 'aborted'        # held too long, or the robot refused its commands

    @property
    def ended(self) -> bool:
        return self not in (EpisodeState.ZEROING, EpisodeState.RUNNING)


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """Everything that identifies and shapes one episode.

    :param delta_reference: ``commanded`` or ``measured`` (see the module docstring).
    :param max_hold_s: end the episode after holding this long without a break, seconds (0: never).
    :param max_backend_failures: abort after this many robot commands in a row failed.
    """

    episode_id: str
    prompt: str
    task: TaskPreset
    condition: str = ''
    trial: int = -1
    delta_reference: str = 'commanded'
    max_hold_s: float = 0.0
    max_backend_failures: int = 3


class EpisodeListener:
    """Hooks the node implements to publish and record; the defaults do nothing."""

    def on_chunk(self, actions: np.ndarray, outcome: InferenceOutcome, used: bool) -> None: ...

    def on_step(self, step: int, raw: np.ndarray, sent: SentCommand) -> None: ...

    def on_server_error(self, error: str, stamp_ns: int) -> None: ...

    def on_end(self, state: EpisodeState, reason: str, stamp_ns: int) -> None: ...


class Episode:
    """State machine of one episode (see the module docstring)."""

    def __init__(self, config: EpisodeConfig, schema: ObservationSchema, builder: ObservationBuilder,
                 decoder: ActionDecoder, executor: ChunkExecutor, safety: SafetyLayer,
                 worker: InferenceWorker | WorkerPool, listener: EpisodeListener | None = None) -> None:
        self.config = config
        self.schema = schema
        self.builder = builder
        self.decoder = decoder
        self.executor = executor
        self.safety = safety
        self.worker = worker
        self.listener = listener or EpisodeListener()
        self.state = EpisodeState.ZEROING
        self.reason = ''
        self.steps_executed = 0
        self.server_errors = 0
        self.observation_errors = 0
        self.last_server_error = ''
        self.last_hold = ''
        self.started_ns: int | None = None
        self.ended_ns: int | None = None
        self._reference: Pose | None = None
        self._reference_joints: dict[str, float] | None = None
        self._reanchor = True
        self._held_since: int | None = None
        self._server_failing = False
        self._horizon_warned = False

    # --- lifecycle ------------------------------------------------------------------------------------
    def begin(self, now_ns: int) -> None:
        """Zeroing is done: start executing at the next tick."""
        self.executor.reset()
        self.worker.drain()
        self.state = EpisodeState.RUNNING
        self.started_ns = now_ns
        self.safety.reset_failures()
        self._reanchor = True

    def end(self, state: EpisodeState, reason: str, now_ns: int) -> None:
        """Finish with ``state`` (idempotent: the first end wins); the arm holds."""
        if self.state.ended:
            return
        self.state, self.reason, self.ended_ns = state, reason, now_ns
        if state is not EpisodeState.ESTOPPED and not self.safety.estopped:
            self.safety.backend.hold()
        _LOG.info('episode %s %s: %s', self.config.episode_id, state.value, reason)
        self.listener.on_end(state, reason, now_ns)

    # --- the tick -----------------------------------------------------------------------------------------
    def tick(self, now_ns: int) -> None:
        if self.state is not EpisodeState.RUNNING:
            return
        while (outcome := self.worker.poll()) is not None:
            self._on_outcome(outcome)
        if self.safety.check_backend(now_ns):
            self._command_failed(now_ns)
            return
        try:
            robot = self.builder.robot(now_ns)
        except StaleObservationError as exc:
            self._hold('stale_observation', str(exc), now_ns)
            return
        decision = self.executor.tick(now_ns)
        if decision.request and not self._request(now_ns):
            return
        if decision.action is None:
            if self._server_failing or not self.worker.connected:
                detail = self.last_server_error or 'policy server not connected'
                self._hold('server_lost', detail, now_ns)
            else:
                self._wait(now_ns)
        else:
            self._execute(decision.action, robot, now_ns)
        if self.steps_executed >= self.config.task.step_budget:
            self.end(EpisodeState.FINISHED, f'step budget of {self.config.task.step_budget} reached', now_ns)

    def _request(self, now_ns: int) -> bool:
        """Build and submit an observation; False when a stale input made the arm hold instead."""
        try:
            observation = self.builder.build(now_ns, self.config.prompt)
        except StaleObservationError as exc:
            self._hold('stale_observation', str(exc), now_ns)
            return False
        if self.worker.submit(observation, now_ns):
            self.executor.request_sent(now_ns)
        return True

    def _on_outcome(self, outcome: InferenceOutcome) -> None:
        if outcome.error is not None and not isinstance(outcome.error, PolicyServerError):
            self.executor.request_failed(outcome.request_ns)  # the observation was unusable (a bad image): retry
            self.observation_errors += 1
            self.last_hold = str(outcome.error)
            self.listener.on_server_error(f'observation not usable: {outcome.error}', outcome.arrival_ns)
            return
        if outcome.error is not None or outcome.result is None:
            self.server_errors += 1
            self._server_failing = True
            self.last_server_error = str(outcome.error)
            self.executor.request_failed(outcome.request_ns)
            self.listener.on_server_error(self.last_server_error, outcome.arrival_ns)
            return
        actions = outcome.result.outputs.get(self.schema.action.key)
        spec = self.schema.action
        problem = None
        if not isinstance(actions, np.ndarray):
            problem = f'reply has no array under {spec.key!r} (keys: {", ".join(outcome.result.outputs)})'
        elif actions.ndim != 2 or actions.shape[1] != spec.dim or actions.shape[0] < 1:
            problem = f'{spec.key!r} has shape {actions.shape}, expected (horizon, {spec.dim})'
        if problem is not None:
            self.server_errors += 1
            self._server_failing = True
            self.last_server_error = problem
            self.executor.request_failed(outcome.request_ns)
            self.listener.on_server_error(problem, outcome.arrival_ns)
            return
        if actions.shape[0] != spec.horizon and not self._horizon_warned:
            self._horizon_warned = True
            _LOG.warning('chunks have %d steps, the schema says %d', actions.shape[0], spec.horizon)
        self._server_failing = False
        chunk = np.asarray(actions, dtype=np.float64)
        used = self.executor.on_chunk(chunk, outcome.request_ns, outcome.arrival_ns)
        self.listener.on_chunk(chunk, outcome, used)

    def _hold(self, reason: str, detail: str, now_ns: int) -> None:
        self.safety.hold(reason, detail, now_ns)
        self.last_hold = detail
        self._held(now_ns)

    def _wait(self, now_ns: int) -> None:
        if not self.safety.estopped:
            self.safety.backend.hold()
        self._held(now_ns)

    def _held(self, now_ns: int) -> None:
        self._reanchor = True
        if self._held_since is None:
            self._held_since = now_ns
        elif self.config.max_hold_s > 0 and (now_ns - self._held_since) / 1e9 > self.config.max_hold_s:
            self.end(EpisodeState.ABORTED, f'held for more than {self.config.max_hold_s:g} s ({self.last_hold})',
                     now_ns)

    def _command_failed(self, now_ns: int) -> None:
        """A robot command failed (counted, the arm held by the safety layer): abort after too many in a row."""
        failures = self.safety.consecutive_failures
        self.last_hold = self.safety.last_backend_error
        if failures >= self.config.max_backend_failures:
            self.end(EpisodeState.ABORTED, f'{failures} robot commands in a row failed: '
                     f'{self.safety.last_backend_error}', now_ns)
            return
        self._held(now_ns)

    def _execute(self, step: np.ndarray, robot: RobotSnapshot, now_ns: int) -> None:
        arm = {n: robot.joints[n] for n in self.builder.arm_joints if n in robot.joints}
        if self._reanchor or self.config.delta_reference == 'measured':
            self._reference = Pose.from_matrix(robot.ee_pose)
            self._reference_joints = arm
            first = self.steps_executed == 0
            self.safety.anchor(self._reference, arm, new_episode=first)
            if first:
                self.decoder.reset(robot.gripper_closure > 0.5)
            self._reanchor = False
        command = self.decoder.decode(step, self._reference, self._reference_joints)
        sent = self.safety.send(command, arm, now_ns)
        if sent is None:
            if self.safety.consecutive_failures:
                self._command_failed(now_ns)
            else:
                self._held(now_ns)
            return
        self._held_since = None
        if sent.pose is not None:
            self._reference = sent.pose
        if sent.joints is not None:
            self._reference_joints = dict(sent.joints)
        self.steps_executed += 1
        self.listener.on_step(self.steps_executed, command.raw, sent)

    def summary(self) -> dict[str, Any]:
        """Counters for the status topic and the trial record."""
        stats = self.executor.stats
        return {
            'episode_id': self.config.episode_id, 'state': self.state.value, 'reason': self.reason,
            'task': self.config.task.name, 'prompt': self.config.prompt, 'condition': self.config.condition,
            'trial': self.config.trial, 'step': self.steps_executed, 'step_budget': self.config.task.step_budget,
            'steps_waited': stats.steps_waited, 'steps_skipped': stats.steps_skipped,
            'chunks': stats.chunks_received, 'chunks_discarded': stats.chunks_discarded,
            'server_errors': self.server_errors, 'observation_errors': self.observation_errors,
            'latency_estimate_ms': round(self.executor.latency_s * 1000.0, 1),
            'interventions': dict(self.safety.counts), 'last_hold': self.last_hold,
        }
