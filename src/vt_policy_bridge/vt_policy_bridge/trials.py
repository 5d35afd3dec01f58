"""Recording and scoring of episodes: one MCAP per episode, with the trial's score when it is one.

:class:`TrialKeeper` is the bridge's :class:`~vt_policy_bridge.episode.EpisodeListener`: it
publishes the commanded pose, records chunks, actions, interventions and status into the
episode's folder, and, for evaluation trials (an episode started with a condition), keeps the
recording open after the episode ends until the operator's score arrives (``score_trial``
service, ``collision`` service, or ``vt-policy eval`` keypresses), writes the
``/vt/eval/trial`` record, then closes it. A collision scores every stage as failed.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vt_msgs_py.convert import make_header
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.episode import Episode, EpisodeListener, EpisodeState
from vt_policy_bridge.messages import (
    EPISODE_INFO,
    POSE_STAMPED,
    TRIAL_RESULT,
    policy_chunk,
    pose_stamped,
    trial_result,
)
from vt_policy_bridge.recorder import COMMANDED_POSE_TOPIC, TRIAL_TOPIC, EpisodeRecorder
from vt_policy_bridge.safety import SentCommand
from vt_policy_bridge.worker import InferenceOutcome
from vt_runtime.log_throttle import KeyedThrottle

if TYPE_CHECKING:
    from vt_policy_bridge.bridge_node import BridgeNode

_LOG = logging.getLogger('vt.policy.trials')


class TrialKeeper(EpisodeListener):
    """Per-episode recording and trial scoring for one bridge node.

    :param record_dir: parent folder of the episode recordings ('' records nothing).
    :param node: the bridge (publishers, clock, current episode).
    """

    def __init__(self, record_dir: str, node: BridgeNode) -> None:
        self.record_dir = Path(record_dir) if record_dir else None
        self.node = node
        self.recorder: EpisodeRecorder | None = None
        self.episode: Episode | None = None
        self.awaiting_score = False
        self.last_trial: dict[str, Any] | None = None
        self._throttle = KeyedThrottle(node.ctx.now_ns)

    # --- recording ---------------------------------------------------------------------------------
    def unique_id(self, base: str) -> str:
        """``base``, or ``base_2``, ``base_3``... when a recording of that name exists already."""
        if self.record_dir is None:
            return base
        candidate, n = base, 1
        while (self.record_dir / candidate).exists():
            n += 1
            candidate = f'{base}_{n}'
        return candidate

    def open(self, episode: Episode) -> None:
        """Start recording ``episode`` (an unscored previous trial is closed as 'unscored')."""
        self.close()
        if self.record_dir is not None:
            self.recorder = EpisodeRecorder(self.record_dir / episode.config.episode_id)  # BagError: not started
        self.episode = episode
        self.awaiting_score = False
        if self.recorder is not None:
            c = episode.config
            now = self.node.ctx.now_ns()
            self.recorder.episode(new_message(
                EPISODE_INFO, header=make_header(now, ''), episode_id=c.episode_id, prompt=c.prompt, task=c.task.name,
                stages=list(c.task.stages), step_budget=c.task.step_budget, action_scale=c.task.action_scale,
                condition=c.condition, trial=c.trial, schema=episode.schema.name,
                execution_mode=episode.executor.mode.value, delta_reference=c.delta_reference,
                policy_connections=episode.executor.max_in_flight), now)

    def record(self, topic: str, msgtype: str, msg: Any, stamp_ns: int) -> None:
        if self.recorder is not None:
            self.recorder.message(topic, msgtype, msg, stamp_ns)

    def close(self) -> None:
        """Finish the current recording; a trial never scored is recorded as such."""
        if self.awaiting_score and self.episode is not None:
            self._write_trial([], collision=False, note='not scored', scored=False)
        self.awaiting_score = False
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None

    # --- episode events ----------------------------------------------------------------------------
    def on_chunk(self, actions: np.ndarray, outcome: InferenceOutcome, used: bool) -> None:
        if self.recorder is None or outcome.result is None or self.episode is None:
            return
        result = outcome.result
        self.recorder.chunk(policy_chunk(
            actions, episode_id=self.episode.config.episode_id, observation_ns=outcome.request_ns,
            arrival_ns=outcome.arrival_ns, request_index=result.request_index, connection=outcome.connection,
            round_trip_s=result.round_trip_s, infer_ms=result.server_timing.infer_ms,
            prev_total_ms=result.server_timing.prev_total_ms, used=used), outcome.arrival_ns)

    def on_step(self, step: int, raw: np.ndarray, sent: SentCommand) -> None:
        if self.recorder is not None:
            self.recorder.action(raw, sent.stamp_ns)
        if sent.pose is not None:
            msg = pose_stamped(sent.pose, sent.stamp_ns, self.node.p.base_frame)
            self.node.pose_pub.publish(msg)
            self.record(COMMANDED_POSE_TOPIC, POSE_STAMPED, msg, sent.stamp_ns)

    def on_server_error(self, error: str, stamp_ns: int) -> None:
        # per kind of problem (the text before its first colon): one rclpy throttle for all of them
        # let observations unusable over and over hide a reply without actions
        if self._throttle.due(error.split(':', 1)[0], 2.0):
            self.node.log.warning(f'policy server: {error}')

    def on_end(self, state: EpisodeState, reason: str, stamp_ns: int) -> None:
        self.node.publish_status()
        episode = self.episode
        if episode is None:
            return
        if episode.config.condition:  # an evaluation trial: keep recording until it is scored
            self.awaiting_score = True
            self.node.log.info(f'trial {episode.config.episode_id} ended ({state.value}: {reason}); score it with '
                               f'/vt/policy/score_trial, stages {list(episode.config.task.stages)}')
        else:
            self.close()

    # --- scoring -----------------------------------------------------------------------------------
    def on_score(self, request: Any, response: Any) -> Any:
        """``/vt/policy/score_trial``."""
        ok, message = self.score([bool(s) for s in request.stages], bool(request.collision), str(request.note))
        response.success, response.message = ok, message
        return response

    def score(self, stages: list[bool], collision: bool, note: str = '') -> tuple[bool, str]:
        """Score the current or last trial; a collision ends a running one as failed first."""
        episode = self.episode
        if episode is None or not episode.config.condition:
            return False, 'no evaluation trial to score (start the episode with a condition)'
        now = self.node.ctx.now_ns()
        if collision and not episode.state.ended:
            episode.end(EpisodeState.FAILED, 'collision reported by the operator', now)
        if not episode.state.ended:
            return False, f'trial {episode.config.episode_id} is still running'
        if not self.awaiting_score:
            return False, f'trial {episode.config.episode_id} is already scored'
        expected = episode.config.task.stages
        if not collision and len(stages) != len(expected):
            return False, f'{len(stages)} stage scores for {len(expected)} stages {list(expected)}'
        self._write_trial(stages, collision, note, scored=True)
        self.awaiting_score = False
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None
        passed = [s for s, ok in zip(expected, self.last_trial['stage_success'].values(), strict=True) if ok]
        return True, f'trial {episode.config.episode_id} scored: {", ".join(passed) or "no stage"} passed'

    def _write_trial(self, stages: list[bool], collision: bool, note: str, scored: bool) -> None:
        episode = self.episode
        assert episode is not None
        c = episode.config
        success = dict.fromkeys(c.task.stages, False)
        if scored and not collision:
            success = dict(zip(c.task.stages, stages, strict=True))
        record = {
            'episode_id': c.episode_id, 'task': c.task.name, 'condition': c.condition, 'trial': c.trial,
            'prompt': c.prompt, 'stages': list(c.task.stages), 'stage_success': success, 'collision': collision,
            'scored': scored, 'note': note, 'outcome': episode.state.value, 'reason': episode.reason,
            'steps': episode.steps_executed, 'interventions': dict(episode.safety.counts),
        }
        self.last_trial = record
        now = self.node.ctx.now_ns()
        msg = trial_result(episode_id=c.episode_id, task=c.task.name, condition=c.condition, trial=c.trial,
                           stages=c.task.stages, stage_success=[success[s] for s in c.task.stages],
                           collision=collision, scored=scored, prompt=c.prompt, note=note,
                           outcome=episode.state.value, end_reason=episode.reason, steps=episode.steps_executed,
                           interventions=episode.safety.counts, stamp_ns=now)
        self.record(TRIAL_TOPIC, TRIAL_RESULT, msg, now)
        _LOG.info('trial %s: %s', c.episode_id, record['stage_success'])
