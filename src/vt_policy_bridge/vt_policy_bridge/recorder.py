"""Every episode to MCAP: its prompt and settings, the chunks, the executed and sent actions,
the interventions, the joint states, and (for evaluation trials) the operator's scores.

One rosbag2 folder per episode (``<record_dir>/<episode_id>/``) written with
:class:`vt_msgs_py.bag.BagWriter`, so ``ros2 bag``, Foxglove and ``vt-policy eval-report`` read
it. Topics (all also published live by the bridge, except ``/vt/policy/chunk``):

=========================  ===============================  ======================================
topic                      type                             content
=========================  ===============================  ======================================
/vt/policy/episode         vt_msgs/EpisodeInfo              prompt, task, preset, condition, trial
/vt/policy/chunk           vt_msgs/PolicyChunk              each chunk received and its timing
/vt/policy/action          std_msgs/Float64MultiArray       each executed step as received
/vt/policy/commanded_pose  geometry_msgs/PoseStamped        each pose target sent (after clamping)
/vt/policy/intervention    vt_msgs/SafetyIntervention       reason, detail, step
/vt/policy/status          vt_msgs/BridgeStatus             the status topic
/joint_states              sensor_msgs/JointState           the states the backend read
/vt/eval/trial             vt_msgs/TrialResult              outcome, stage scores, collision
=========================  ===============================  ======================================

The prompt, task, schema and condition are also the recording's custom data (``bag_info``).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from vt_msgs_py.errors import BagError
from vt_policy_bridge.failure_log import FailureStreak
from vt_policy_bridge.messages import EPISODE_INFO, FLOAT64_ARRAY, POLICY_CHUNK, POSE_STAMPED, float_array

_LOG = logging.getLogger('vt.policy.recorder')

EPISODE_TOPIC = '/vt/policy/episode'
CHUNK_TOPIC = '/vt/policy/chunk'
ACTION_TOPIC = '/vt/policy/action'
COMMANDED_POSE_TOPIC = '/vt/policy/commanded_pose'
INTERVENTION_TOPIC = '/vt/policy/intervention'
STATUS_TOPIC = '/vt/policy/status'
JOINT_STATES_TOPIC = '/joint_states'
TRIAL_TOPIC = '/vt/eval/trial'


class EpisodeRecorder:
    """Writes one episode's folder; a failed write is counted and logged, never raised into the loop.

    :param folder: the rosbag2 folder to create (must not exist).
    """

    def __init__(self, folder: str | Path) -> None:
        from vt_msgs_py.bag import BagWriter

        self.folder = Path(folder)
        self._writer: Any = BagWriter(self.folder)
        self._writer.__enter__()
        self.write_errors = 0
        self.messages = 0
        self._failing = FailureStreak(_LOG, f'recording to {self.folder}', logging.ERROR)

    def _write(self, topic: str, msgtype: str, msg: Any, stamp_ns: int) -> None:
        if self._writer is None:
            return
        try:
            self._writer.write(topic, msg, int(stamp_ns), msgtype=msgtype)
            self.messages += 1
            self._failing.succeeded(time.monotonic())
        except (BagError, OSError, ValueError) as exc:
            self.write_errors += 1
            # a bag the disk refused fails every later write: logged once a second, not per message
            self._failing.failed(time.monotonic(), f'{topic}: {exc} ({self.write_errors} so far)', str(exc))

    def episode(self, info: Any, stamp_ns: int) -> None:
        """The ``vt_msgs/EpisodeInfo`` header; its prompt, task, schema, condition also as custom data."""
        self._write(EPISODE_TOPIC, EPISODE_INFO, info, stamp_ns)
        for key in ('prompt', 'task', 'schema', 'condition'):
            try:
                self._writer.set_custom_data(key, str(getattr(info, key)))
            except (BagError, AttributeError, ValueError) as exc:
                _LOG.warning('custom data %s not recorded: %s', key, exc)

    def chunk(self, msg: Any, stamp_ns: int) -> None:
        """A ``vt_msgs/PolicyChunk`` (the actions as received, the request's timing)."""
        self._write(CHUNK_TOPIC, POLICY_CHUNK, msg, stamp_ns)

    def action(self, raw: np.ndarray, stamp_ns: int) -> None:
        self._write(ACTION_TOPIC, FLOAT64_ARRAY, float_array(raw, ('value',)), stamp_ns)

    def commanded_pose(self, msg: Any, stamp_ns: int) -> None:
        self._write(COMMANDED_POSE_TOPIC, POSE_STAMPED, msg, stamp_ns)

    def message(self, topic: str, msgtype: str, msg: Any, stamp_ns: int) -> None:
        self._write(topic, msgtype, msg, stamp_ns)

    def close(self) -> None:
        """Finish the file (idempotent); what was written stays readable even after errors."""
        writer, self._writer = self._writer, None
        self._failing.close()
        if writer is not None:
            try:
                writer.finish()
            except (BagError, OSError) as exc:
                self.write_errors += 1
                _LOG.error('finishing %s failed: %s', self.folder, exc)
