"""From an observation schema (vt_policy_bridge) and a rig file to what each exported frame holds.

The schema is the single definition of what the policy sees and emits, on the robot and in the
dataset (keys, component order and sizes come from ``vt_policy_bridge.schemas`` and its presets in
``vt_policy_bridge/config/schemas/``):

* image slots name topics, which the rig maps back to cameras: a camera's ``overlay_topic`` (drawn
  per variant) or its raw ``image_topic`` (plain), either possibly with image_transport's
  ``/compressed`` suffix, or ``/vt/tac_view`` (the Tac-View image, rendered from the taxels);
* each state vector concatenates components: ``ee_position`` (m) and ``ee_axis_angle`` (rad) in
  the base frame, ``gripper`` (-1..1 or 0..1 closure), ``joint_positions`` (rad, ``arm_joints``
  order) and ``contact_wrench`` (12-D, :func:`vt_policy_bridge.contact.contact_wrench` of the
  normalized taxels, the schema's ``contact`` layout);
* the action is ``ee_delta`` (``[dxyz, drotvec, grasp]`` in the units its fields declare) or
  ``joint_velocity`` (DROID: normalized joint velocities and the gripper position).

LeRobot feature names drop the ``observation/`` prefix, as openpi's LIBERO and DROID conversions
name them (``image``, ``wrist_image``, ``state``; ``exterior_image_1_left``, ``joint_position``,
``gripper_position``; ``actions``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from vt_dataset.episode import EpisodeScan, WrenchSpec
from vt_dataset.errors import DatasetError
from vt_dataset.gripper import closed_states
from vt_dataset.lerobot.layout import DatasetLayout, VectorFeature, VideoFeature
from vt_dataset.sources import StreamConfig
from vt_dataset.trajectory import rotvecs, step_deltas
from vt_overlay.replay import TAC_VIEW_TOPIC
from vt_overlay.rig import Rig
from vt_policy_bridge.contact import WRENCH_SIZE, grid_positions
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.schemas import COMPONENT_SIZES, Component, ObservationSchema

_UNITS = {'m': 1.0, 'mm': 1000.0, 'rad': 1.0, 'deg': float(np.degrees(1.0)), '1': 1.0}
_STATE_NAMES = {'ee_position': ('ee_x', 'ee_y', 'ee_z'), 'ee_axis_angle': ('ee_rx', 'ee_ry', 'ee_rz')}
_WRENCH_AXES = ('fx', 'fy', 'fz', 'tx', 'ty', 'tz')


def feature_name(key: str) -> str:
    """``observation/wrist_image`` -> ``wrist_image`` (LeRobot keys may not contain '/')."""
    return key.removeprefix('observation/').replace('/', '.')


@dataclasses.dataclass(frozen=True)
class SlotPlan:
    """One image slot: which camera feeds it and the size it is letterboxed to.

    :param topic: the camera's image topic (the Tac-View slot: the rig's first camera, whose
        frames the Tac-View image is rendered at, as the overlay node and replay publish it).
    :param overlay: the slot reads the camera's overlay topic (drawn per variant) or its raw one.
    :param tac_view: the slot is ``/vt/tac_view`` (rendered from the taxels, not a camera image).
    """

    feature: str
    camera: str
    topic: str
    height: int
    width: int
    transform: str
    overlay: bool
    tac_view: bool = False


@dataclasses.dataclass(frozen=True)
class VectorPlan:
    """One state vector key: its LeRobot feature and the schema components it concatenates."""

    feature: VectorFeature
    components: tuple[Component, ...]


@dataclasses.dataclass(frozen=True)
class ExportPlan:
    """What each exported frame holds, derived from one schema and one rig.

    :param arm_joints: joint order of ``joint_positions`` and ``joint_velocity`` actions.
    :param wrench: how the contact wrench is computed, when a vector has ``contact_wrench``.
    """

    schema: ObservationSchema
    slots: tuple[SlotPlan, ...]
    vectors: tuple[VectorPlan, ...]
    action_feature: VectorFeature
    action_scale: np.ndarray
    arm_joints: tuple[str, ...] = DEFAULT_ARM_JOINTS
    wrench: WrenchSpec | None = None

    @property
    def fps(self) -> float:
        return float(self.schema.control_rate_hz)

    @property
    def camera_topics(self) -> list[str]:
        """Image topics whose frame nearest each tick the first pass must find."""
        return list(dict.fromkeys(s.topic for s in self.slots))

    @property
    def needs_joints(self) -> bool:
        return self.schema.action.kind == 'joint_velocity' or self.schema.needs('joint_positions')

    @property
    def tac_view(self) -> bool:
        return any(s.tac_view for s in self.slots)

    def layout(self, robot_type: str = 'xarm7') -> DatasetLayout:
        fps = self.fps
        if abs(fps - round(fps)) > 1e-9:
            raise DatasetError(f'LeRobot needs an integer fps, the schema says {fps}')
        videos = tuple(VideoFeature(s.feature, s.height, s.width) for s in self.slots)
        vectors = tuple(v.feature for v in self.vectors) + (self.action_feature,)
        return DatasetLayout(int(round(fps)), videos, vectors, robot_type)


def _slots(schema: ObservationSchema, rig: Rig) -> tuple[SlotPlan, ...]:
    slots = []
    for slot in schema.images:
        name = feature_name(slot.key)
        if slot.topic == TAC_VIEW_TOPIC:
            first = rig.cameras[0]
            slots.append(SlotPlan(name, first.name, first.image_topic, slot.height, slot.width, slot.transform,
                                  False, tac_view=True))
            continue
        # image_transport's twins: a slot naming either the raw or the compressed topic reads the
        # camera (the schema's default names the paper rig's compressed wrist overlay; the sim's is raw)
        plain = slot.topic.rstrip('/').removesuffix('/compressed')
        names = (slot.topic, plain, plain + '/compressed')
        match = [(c, True) for c in rig.cameras if c.overlay_topic in names]
        match += [(c, False) for c in rig.cameras if c.image_topic in names]
        if not match:
            raise DatasetError(f'schema {schema.name}: image slot {slot.key} reads {slot.topic}, which is no '
                               f'camera of {rig.source.name} (overlay or image topic) nor {TAC_VIEW_TOPIC}')
        camera, overlay = match[0]
        slots.append(SlotPlan(name, camera.name, camera.image_topic, slot.height, slot.width, slot.transform, overlay))
    return tuple(slots)


def _component_names(schema: ObservationSchema, comps: Sequence[Component], k: int, comp: Component,
                     arm_joints: Sequence[str], pads: Sequence[str]) -> list[str]:
    if comp.kind in _STATE_NAMES:
        return list(_STATE_NAMES[comp.kind])
    if comp.kind == 'gripper':
        base = 'grasp' if comp.encoding == 'pm1' else 'gripper'
        return [f'{base}_{k}' if sum(c.kind == 'gripper' for c in comps) > 1 else base]
    if comp.kind == 'joint_positions':
        return list(arm_joints)
    if comp.kind == 'contact_wrench':
        if len(pads) != 2:
            raise DatasetError(f'schema {schema.name}: contact_wrench needs a rig with two pads, it has {len(pads)}')
        return [f'{pad}_{axis}' for pad in pads for axis in _WRENCH_AXES]
    raise DatasetError(f'schema {schema.name}: state component {comp.kind!r} is not derivable from a recording')


def make_plan(schema: ObservationSchema, rig: Rig, arm_joints: Sequence[str] = DEFAULT_ARM_JOINTS) -> ExportPlan:
    """Match the schema's image slots to rig cameras (or the Tac-View) and name every vector component.

    :param arm_joints: the robot's arm joints (``joint_positions`` state, ``joint_velocity`` actions).
    :raises DatasetError: a slot no camera feeds, an action unit or kind that cannot be derived.
    """
    arm_joints = tuple(arm_joints)
    pads = [p.name for p in rig.sensor.pads]
    vectors = []
    for vector in schema.vectors:
        names: list[str] = []
        for k, comp in enumerate(vector.components):
            names += _component_names(schema, vector.components, k, comp, arm_joints, pads)
        size = vector.size(len(arm_joints))
        assert len(names) == size, (names, size)
        vectors.append(VectorPlan(VectorFeature(feature_name(vector.key), tuple(names)), vector.components))
    action = schema.action
    scale = []
    for field in action.fields:
        if field.unit not in _UNITS or (action.kind == 'joint_velocity' and field.unit != '1'):
            supported = "'1' (normalized)" if action.kind == 'joint_velocity' else ', '.join(_UNITS)
            raise DatasetError(f'schema {schema.name}: action field {field.name} has unit {field.unit!r} '
                               f'(supported for {action.kind}: {supported})')
        scale.append(_UNITS[field.unit])
    if action.kind == 'joint_velocity' and action.dim != len(arm_joints) + 1:
        raise DatasetError(f'schema {schema.name}: joint_velocity actions of dim {action.dim} need '
                           f'{action.dim - 1} arm joints, --arm-joints gives {len(arm_joints)}')
    wrench = None
    if schema.needs('contact_wrench'):
        c = schema.contact
        assert c is not None  # parse_schema refuses contact_wrench without a contact section
        wrench = WrenchSpec(grid_positions(c.rows, c.cols, c.pitch_m), int(c.max_age_ms * 1e6))
        assert COMPONENT_SIZES['contact_wrench'] == WRENCH_SIZE
    return ExportPlan(schema, _slots(schema, rig), tuple(vectors),
                      VectorFeature(action.key, tuple(f.name for f in action.fields)), np.asarray(scale),
                      arm_joints, wrench)


def _state(comp: Component, scan: EpisodeScan, lo: int, hi: int) -> np.ndarray:
    traj = scan.trajectory
    if comp.kind == 'ee_position':
        return traj.positions[lo:hi]
    if comp.kind == 'ee_axis_angle':
        return rotvecs(traj.rotations[lo:hi])
    if comp.kind == 'gripper':
        closure = traj.gripper[lo:hi]
        return (closure if comp.encoding == 'closure' else 2.0 * closure - 1.0).reshape(-1, 1)
    if comp.kind == 'joint_positions':
        if scan.joints is None:
            raise DatasetError(f'{scan.source}: joint_positions: the first pass read no arm joints')
        return scan.joints[lo:hi]
    if scan.wrench is None:
        raise DatasetError(f'{scan.source}: contact_wrench: the first pass computed no wrench')
    return scan.wrench[lo:hi]


def episode_vectors(scan: EpisodeScan, plan: ExportPlan, streams: StreamConfig) -> dict[str, np.ndarray]:
    """Per vector feature (states, then actions), the (L, d) float32 rows of the kept steps.

    State at tick k as the schema composes it (measured gripper closure, -1..1 or 0..1). Action k
    moves tick k to tick k + 1:

    * ``ee_delta``: ``dxyz = p_{k+1} - p_k``, ``drotvec = log(R_{k+1} R_k^T)`` (world frame), in
      the units the schema's fields declare;
    * ``joint_velocity`` (DROID): ``v = (q_{k+1} - q_k) / max_joint_delta_rad``, scaled down to
      ``max|v| <= 1`` when larger, the inverse of the bridge's ``q + v / max(1, max|v|) * max_delta``;

    the gripper channel at the schema's index: ``pm1``: +1 / -1 from the gripper's hysteresis state
    at k + 1; ``closure``: the measured closure at k + 1 (DROID's gripper position action).
    """
    kept = scan.kept
    lo, hi = kept.start, kept.stop
    out: dict[str, np.ndarray] = {}
    for vector in plan.vectors:
        out[vector.feature.key] = np.concatenate([_state(c, scan, lo, hi) for c in vector.components],
                                                 axis=1).astype(np.float32)
    traj = scan.trajectory
    spec = plan.schema.action
    if spec.gripper.encoding == 'pm1':
        grip = np.where(closed_states(traj.gripper, streams.gripper)[lo + 1:hi + 1], 1.0, -1.0)
    else:
        grip = traj.gripper[lo + 1:hi + 1]
    if spec.kind == 'ee_delta':
        dxyz, drot = step_deltas(traj.positions[lo:hi + 1], traj.rotations[lo:hi + 1])
        motion = np.concatenate([dxyz, drot], axis=1)
    else:
        if scan.joints is None:
            raise DatasetError(f'{scan.source}: joint_velocity actions: the first pass read no arm joints')
        velocity = np.diff(scan.joints[lo:hi + 1], axis=0) / spec.max_joint_delta_rad
        peak = np.maximum(np.abs(velocity).max(axis=1, initial=0.0), 1.0)
        motion = velocity / peak[:, None]
    actions = np.insert(motion, spec.gripper.index, grip, axis=1) * plan.action_scale
    out[plan.action_feature.key] = actions.astype(np.float32)
    return out
