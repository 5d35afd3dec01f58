"""An evaluation session at the keyboard: N trials of one condition, scored per sub-stage.

For each trial the operator resets the scene and presses Enter; the session starts the episode
through the bridge (``/vt/policy/start_episode`` with this condition and the trial number),
takes ``c`` + Enter during the run as a collision (the trial ends at once, failed, via
``/vt/policy/collision``), and when the episode ends asks ``<stage>? [y/n]`` for each sub-stage
of the task and sends the answers to ``/vt/policy/score_trial``. ``q`` + Enter ends the session.
Keys are read line by line from ``input`` (the terminal by default, or a file/FIFO) on a
thread; everything else runs on the node's executor.

Subscribes: ``/vt/policy/status``. Calls: the three bridge services above.

Example::

    ros2 run vt_policy_bridge eval_session --ros-args -p condition:=multi_arrows -p task:=transfer_tube -p trials:=30
"""

from __future__ import annotations

import dataclasses
import enum
import sys
import threading
from typing import Any, TextIO

import numpy as np

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.messages import BRIDGE_STATUS
from vt_policy_bridge.tasks import load_tasks
from vt_runtime.context import RELIABLE, NodeContext
from vt_runtime.params import declare_params, param


@dataclasses.dataclass(frozen=True)
class Params:
    condition: str = param('baseline', 'evaluation condition recorded with every trial', read_only=True)
    task: str = param('lift', 'task preset (its sub-stages are scored)', read_only=True)
    trials: int = param(30, 'trials in this session', read_only=True, range=(1, 1000))
    first_trial: int = param(0, 'number of the first trial (resume a session)', read_only=True, range=(0, 100000))
    prompt: str = param('', "language instruction (empty: the task's default)", read_only=True)
    input: str = param('', 'read keys from this file or FIFO (empty: the terminal)', read_only=True)
    tasks_file: str = param('', "task presets YAML (empty: the paper's table), as the bridge's", read_only=True)


class Phase(enum.Enum):
    READY = 'ready'          # waiting for Enter to start the next trial
    STARTING = 'starting'
    RUNNING = 'running'
    SCORING = 'scoring'
    DONE = 'done'


class EvalSessionNode:
    """See the module docstring.

    :param ctx: the node's context.
    :param keys: a line source overriding the ``input`` parameter (tests pass a pipe).
    :param out: where prompts go (default the terminal).
    """

    def __init__(self, ctx: NodeContext, keys: TextIO | None = None, out: TextIO | None = None) -> None:
        self.ctx = ctx
        self.p = declare_params(ctx, Params)
        tasks = load_tasks(self.p.tasks_file or None)
        if self.p.task not in tasks:
            raise ConfigError('eval_session parameters', 'task', f'{self.p.task!r} is not one of {", ".join(tasks)}')
        self.task = tasks[self.p.task]
        self.out = out or sys.stdout
        self.phase = Phase.READY
        self.trial = self.p.first_trial
        self.episode_id = ''
        self.answers: list[bool] = []
        self.scored: list[dict[str, Any]] = []
        self._start = ctx.create_client('vt_msgs/srv/StartEpisode', '/vt/policy/start_episode')
        self._score = ctx.create_client('vt_msgs/srv/ScoreTrial', '/vt/policy/score_trial')
        self._collision = ctx.create_client('std_srvs/srv/Trigger', '/vt/policy/collision')
        ctx.create_subscription(BRIDGE_STATUS, '/vt/policy/status', self._on_status, RELIABLE)
        self._keys = keys if keys is not None else (open(self.p.input) if self.p.input else sys.stdin)  # noqa: SIM115
        self._reader = threading.Thread(target=self._read_keys, name='vt-eval-keys', daemon=True)
        self._reader.start()
        self._say(f'evaluation of {self.p.condition!r} on {self.task.title}: {self.p.trials} trials, stages '
                  f'{", ".join(self.task.stages)}')
        self._prompt_ready()

    # --- terminal ------------------------------------------------------------------------------------
    def _say(self, text: str) -> None:
        self.out.write(text + '\n')
        self.out.flush()

    def _prompt_ready(self) -> None:
        self._say(f'trial {self.trial} ({self.trial - self.p.first_trial + 1}/{self.p.trials}): reset the scene, '
                  'press Enter to start (q quits)')

    def _read_keys(self) -> None:
        for line in self._keys:
            key = line.strip().lower()
            self.ctx.call_soon_threadsafe(lambda key=key: self._on_key(key))

    def _on_key(self, key: str) -> None:
        if key == 'q':
            self._say('session ended by the operator')
            self.phase = Phase.DONE
        elif self.phase is Phase.READY:
            self._start_trial()
        elif self.phase is Phase.RUNNING and key == 'c':
            self._collision.call_async(new_message('std_srvs/srv/Trigger_Request')).add_done_callback(
                lambda f: self.ctx.call_soon_threadsafe(lambda: self._after_score(f, collision=True)))
            self.phase = Phase.STARTING
        elif self.phase is Phase.SCORING and key in ('y', 'n'):
            self.answers.append(key == 'y')
            if len(self.answers) < len(self.task.stages):
                self._ask_stage()
            else:
                request = new_message('vt_msgs/srv/ScoreTrial_Request', stages=np.array(self.answers, dtype=bool),
                                      collision=False, note='keypress')
                self._score.call_async(request).add_done_callback(
                    lambda f: self.ctx.call_soon_threadsafe(lambda: self._after_score(f, collision=False)))
        elif self.phase is Phase.SCORING:
            self._say('answer y or n')

    # --- the bridge ----------------------------------------------------------------------------------
    def _start_trial(self) -> None:
        self.phase = Phase.STARTING
        request = new_message('vt_msgs/srv/StartEpisode_Request', prompt=self.p.prompt, task=self.task.name,
                              condition=self.p.condition, trial=self.trial)
        self._start.call_async(request).add_done_callback(lambda f: self.ctx.call_soon_threadsafe(
            lambda: self._after_start(f)))

    def _after_start(self, future: Any) -> None:
        error = future.exception()
        if error is not None or not future.result().success:
            self._say(f'could not start: {error or future.result().message}')
            self.phase = Phase.READY
            self._prompt_ready()
            return
        self.episode_id = future.result().episode_id
        self.phase = Phase.RUNNING
        self._say(f'{self.episode_id} running; c + Enter on a collision')

    def _on_status(self, msg: Any) -> None:
        if self.phase is not Phase.RUNNING:
            return
        if msg.episode_id == self.episode_id and msg.state not in ('zeroing', 'running'):
            self._say(f'{self.episode_id} ended: {msg.state} ({msg.end_reason})')
            self.phase = Phase.SCORING
            self.answers = []
            self._ask_stage()

    def _ask_stage(self) -> None:
        self._say(f'{self.task.stages[len(self.answers)]}? [y/n]')

    def _after_score(self, future: Any, collision: bool) -> None:
        error = future.exception()
        ok = error is None and future.result().success
        self._say(('collision: trial failed' if collision else 'scored') + ('' if ok else
                  f' (bridge: {error or future.result().message})'))
        if ok:
            self.scored.append({'trial': self.trial, 'episode_id': self.episode_id, 'collision': collision,
                                'stages': [] if collision else list(self.answers)})
        self.trial += 1
        if self.trial - self.p.first_trial >= self.p.trials:
            self._say(f'session complete: {len(self.scored)} trials scored')
            self.phase = Phase.DONE
            return
        self.phase = Phase.READY
        self._prompt_ready()

    def shutdown(self) -> None:
        self.phase = Phase.DONE


def main(args: list[str] | None = None) -> int:
    """``ros2 run vt_policy_bridge eval_session``."""
    from vt_runtime.ros_adapter import spin_node

    return spin_node(EvalSessionNode, 'eval_session', args)
