"""Builders for the messages the bridge publishes and records (typestore dataclasses).

Status, interventions, chunks, episode headers and trial scores have their own ``vt_msgs`` types
(``BridgeStatus``, ``SafetyIntervention``, ``PolicyChunk``, ``EpisodeInfo``, ``TrialResult``; the ``.msg`` files
live in ``vt_msgs/msg`` and, byte-identical, in ``vt_msgs_py/msg``, whose typestore registers
every packaged ``.msg``), so ``ros2 topic echo``, Foxglove and plots see typed fields.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vt_msgs_py.convert import make_header
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.actions import Pose
from vt_policy_bridge.rotations import matrix_to_quaternion

STRING = 'std_msgs/msg/String'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
FLOAT32_ARRAY = 'std_msgs/msg/Float32MultiArray'
FLOAT64_ARRAY = 'std_msgs/msg/Float64MultiArray'
JOINT_STATE = 'sensor_msgs/msg/JointState'
BRIDGE_STATUS = 'vt_msgs/msg/BridgeStatus'
SAFETY_INTERVENTION = 'vt_msgs/msg/SafetyIntervention'
EPISODE_INFO = 'vt_msgs/msg/EpisodeInfo'
TRIAL_RESULT = 'vt_msgs/msg/TrialResult'
POLICY_CHUNK = 'vt_msgs/msg/PolicyChunk'
BRIDGE_TYPES = (BRIDGE_STATUS, SAFETY_INTERVENTION, EPISODE_INFO, TRIAL_RESULT, POLICY_CHUNK)


def counts_fields(reasons: Sequence[str], *counts: Mapping[str, int]) -> tuple[list[str], ...]:
    """Parallel arrays for a message: the reasons, then one ``uint32`` array per counter."""
    return (list(reasons), *(np.array([int(c.get(r, 0)) for r in reasons], dtype=np.uint32) for c in counts))


def nan_if_none(value: float | None) -> float:
    """Message floats have no None: NaN stands for 'no value yet'."""
    return math.nan if value is None else float(value)


def trial_result(*, episode_id: str, task: str, condition: str, trial: int, stages: Sequence[str],
                 stage_success: Sequence[bool], collision: bool = False, scored: bool = True, prompt: str = '',
                 note: str = '', outcome: str = '', end_reason: str = '', steps: int = 0,
                 interventions: Mapping[str, int] | None = None, stamp_ns: int = 0) -> Any:
    """``vt_msgs/TrialResult`` of one trial (``interventions``: reason -> count, every known reason listed)."""
    from vt_policy_bridge.safety import REASONS

    if len(stage_success) != len(stages):
        raise ValueError(f'{len(stage_success)} stage results for {len(stages)} stages')
    reasons, counts = counts_fields(REASONS, interventions or {})
    return new_message(
        TRIAL_RESULT, header=make_header(stamp_ns, ''), episode_id=episode_id, task=task, condition=condition,
        trial=int(trial), prompt=prompt, stages=list(stages), stage_success=np.array(stage_success, dtype=bool),
        collision=bool(collision), scored=bool(scored), note=note, outcome=outcome, end_reason=end_reason,
        steps=int(steps), intervention_reasons=reasons, interventions=counts)


def policy_chunk(actions: np.ndarray, *, episode_id: str, observation_ns: int, arrival_ns: int, request_index: int,
                 connection: int, round_trip_s: float, infer_ms: float | None, prev_total_ms: float | None,
                 used: bool) -> Any:
    """``vt_msgs/PolicyChunk`` of one received (horizon, dim) chunk and its timing."""
    chunk = np.ascontiguousarray(actions, dtype=np.float32)
    if chunk.ndim != 2:
        raise ValueError(f'a chunk is (horizon, dim), got shape {chunk.shape}')
    return new_message(POLICY_CHUNK, header=make_header(arrival_ns, ''), episode_id=episode_id,
                       observation_ns=int(observation_ns), request_index=int(request_index),
                       connection=int(connection), round_trip_ms=float(round_trip_s) * 1000.0,
                       infer_ms=nan_if_none(infer_ms), prev_total_ms=nan_if_none(prev_total_ms), used=bool(used),
                       horizon=chunk.shape[0], dim=chunk.shape[1], actions=chunk.reshape(-1))


def safety_intervention(reason: str, detail: str, step: int, episode_id: str, stamp_ns: int) -> Any:
    """``vt_msgs/SafetyIntervention`` of one occurrence."""
    return new_message(SAFETY_INTERVENTION, header=make_header(stamp_ns, ''), episode_id=episode_id, reason=reason,
                       detail=detail, step=int(step))


def pose_stamped(pose: Pose, stamp_ns: int, frame_id: str) -> Any:
    """``geometry_msgs/PoseStamped`` of a base-frame pose (metres)."""
    x, y, z, w = (float(v) for v in matrix_to_quaternion(pose.rotation))
    point = new_message('geometry_msgs/msg/Point', x=float(pose.position[0]), y=float(pose.position[1]),
                        z=float(pose.position[2]))
    orientation = new_message('geometry_msgs/msg/Quaternion', x=x, y=y, z=z, w=w)
    return new_message(POSE_STAMPED, header=make_header(stamp_ns, frame_id),
                       pose=new_message('geometry_msgs/msg/Pose', position=point, orientation=orientation))


def float_array(values: np.ndarray, labels: tuple[str, ...] = (), dtype: str = 'float64') -> Any:
    """``Float32MultiArray``/``Float64MultiArray`` with a row-major layout of ``values``' shape."""
    array = np.ascontiguousarray(values, dtype=dtype)
    dims = []
    stride = int(array.size)
    for axis, size in enumerate(array.shape):
        label = labels[axis] if axis < len(labels) else f'dim{axis}'
        dims.append(new_message('std_msgs/msg/MultiArrayDimension', label=label, size=int(size), stride=stride))
        stride = stride // int(size) if size else 0
    layout = new_message('std_msgs/msg/MultiArrayLayout', dim=dims, data_offset=0)
    msgtype = FLOAT32_ARRAY if dtype == 'float32' else FLOAT64_ARRAY
    return new_message(msgtype, layout=layout, data=array.reshape(-1))
