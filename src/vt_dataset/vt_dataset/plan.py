"""From an observation schema (vt_policy_bridge) and a rig file to what each exported frame holds.

The schema is the single definition of what the policy sees and emits, on the robot and in the
dataset: its image slots name overlay topics, which the rig maps back to cameras (a slot's topic
is a camera's ``overlay_topic``, or its raw ``image_topic`` for plain images, either possibly with
image_transport's ``/compressed`` suffix); its state vector
is composed from the same components (``ee_position`` metres, ``ee_axis_angle`` radians, both in
the base frame; ``gripper`` as -1..1 or 0..1 closure); its ``ee_delta`` action is
``[dxyz, drotvec, grasp]`` in the units its fields declare. LeRobot feature names drop the
``observation/`` prefix, as openpi's LIBERO conversion names them (``image``, ``wrist_image``,
``state``, ``actions``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from vt_dataset.episode import EpisodeScan
from vt_dataset.errors import DatasetError
from vt_dataset.gripper import closed_states
from vt_dataset.lerobot.layout import DatasetLayout, VectorFeature, VideoFeature
from vt_dataset.sources import StreamConfig
from vt_dataset.trajectory import rotvecs, step_deltas
from vt_overlay.rig import Rig
from vt_policy_bridge.schemas import ObservationSchema

_UNITS = {'m': 1.0, 'mm': 1000.0, 'rad': 1.0, 'deg': float(np.degrees(1.0)), '1': 1.0}
_STATE_NAMES = {'ee_position': ('ee_x', 'ee_y', 'ee_z'), 'ee_axis_angle': ('ee_rx', 'ee_ry', 'ee_rz')}


def feature_name(key: str) -> str:
    """``observation/wrist_image`` -> ``wrist_image`` (LeRobot keys may not contain '/')."""
    return key.removeprefix('observation/').replace('/', '.')


@dataclasses.dataclass(frozen=True)
class SlotPlan:
    """One image slot: which camera feeds it and the size it is letterboxed to."""

    feature: str
    camera: str
    topic: str
    height: int
    width: int
    transform: str
    overlay: bool


@dataclasses.dataclass(frozen=True)
class ExportPlan:
    schema: ObservationSchema
    slots: tuple[SlotPlan, ...]
    state_feature: VectorFeature
    action_feature: VectorFeature
    action_scale: np.ndarray

    @property
    def fps(self) -> float:
        return float(self.schema.control_rate_hz)

    def layout(self, robot_type: str = 'xarm7') -> DatasetLayout:
        fps = self.fps
        if abs(fps - round(fps)) > 1e-9:
            raise DatasetError(f'LeRobot needs an integer fps, the schema says {fps}')
        videos = tuple(VideoFeature(s.feature, s.height, s.width) for s in self.slots)
        return DatasetLayout(int(round(fps)), videos, (self.state_feature, self.action_feature), robot_type)


def make_plan(schema: ObservationSchema, rig: Rig) -> ExportPlan:
    """Match the schema's image slots to rig cameras and name every vector component."""
    if schema.action.kind != 'ee_delta':
        raise DatasetError(f'schema {schema.name}: only ee_delta actions can be derived from end-effector poses '
                           f'(this one is {schema.action.kind})')
    if len(schema.vectors) != 1:
        raise DatasetError(f'schema {schema.name}: exactly one state vector is supported, it has {len(schema.vectors)}')
    slots = []
    for slot in schema.images:
        names = (slot.topic, slot.topic.rstrip('/') + '/compressed')  # image_transport's compressed twin
        match = [(c, True) for c in rig.cameras if c.overlay_topic in names]
        match += [(c, False) for c in rig.cameras if c.image_topic in names]
        if not match:
            raise DatasetError(f'schema {schema.name}: image slot {slot.key} reads {slot.topic}, '
                               f'which is no camera of {rig.source.name} (overlay or image topic)')
        camera, overlay = match[0]
        slots.append(SlotPlan(feature_name(slot.key), camera.name, camera.image_topic, slot.height, slot.width,
                              slot.transform, overlay))
    vector = schema.vectors[0]
    names: list[str] = []
    for k, comp in enumerate(vector.components):
        if comp.kind in _STATE_NAMES:
            names += _STATE_NAMES[comp.kind]
        elif comp.kind == 'gripper':
            names.append(f'grasp_{k}' if sum(c.kind == 'gripper' for c in vector.components) > 1 else 'grasp')
        else:
            raise DatasetError(f'schema {schema.name}: state component {comp.kind!r} is not derivable from the '
                               'end-effector trajectory (supported: ee_position, ee_axis_angle, gripper)')
    scale = []
    for field in schema.action.fields:
        if field.unit not in _UNITS:
            raise DatasetError(f'schema {schema.name}: action field {field.name} has unit {field.unit!r} '
                               f'(supported: {", ".join(_UNITS)})')
        scale.append(_UNITS[field.unit])
    return ExportPlan(schema, tuple(slots), VectorFeature(feature_name(vector.key), tuple(names)),
                      VectorFeature(schema.action.key, tuple(f.name for f in schema.action.fields)),
                      np.asarray(scale))


def episode_vectors(scan: EpisodeScan, plan: ExportPlan, streams: StreamConfig) -> tuple[np.ndarray, np.ndarray]:
    """(L, d_state) states and (L, 7) actions of the kept steps, float32.

    State at tick k as the schema composes it; action k moves tick k to tick k + 1:
    ``dxyz = p_{k+1} - p_k``, ``drotvec = log(R_{k+1} R_k^T)``, grasp from the gripper's
    (hysteresis) state at k + 1, in the schema's gripper encoding.
    """
    kept = scan.kept
    lo, hi = kept.start, kept.stop
    traj = scan.trajectory
    closure = traj.gripper[lo:hi]
    parts = []
    for comp in plan.schema.vectors[0].components:
        if comp.kind == 'ee_position':
            parts.append(traj.positions[lo:hi])
        elif comp.kind == 'ee_axis_angle':
            parts.append(rotvecs(traj.rotations[lo:hi]))
        else:
            parts.append((closure if comp.encoding == 'closure' else 2.0 * closure - 1.0).reshape(-1, 1))
    state = np.concatenate(parts, axis=1)
    dxyz, drot = step_deltas(traj.positions[lo:hi + 1], traj.rotations[lo:hi + 1])
    closed = closed_states(traj.gripper, streams.gripper)[lo + 1:hi + 1]
    grip = plan.schema.action.gripper
    grasp = np.where(closed, 1.0, -1.0 if grip.encoding == 'pm1' else 0.0).reshape(-1, 1)
    actions = np.concatenate([dxyz, drot, grasp], axis=1) * plan.action_scale
    return state.astype(np.float32), actions.astype(np.float32)
