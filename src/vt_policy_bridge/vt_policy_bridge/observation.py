"""Builds the openpi observation dict from the latest messages, refusing anything too old.

Messages are stored as they arrive (images undecoded: decoding and letterboxing happen only when
an observation is built, at the policy's rate, not the camera's); joint positions are merged by
name across JointState messages, each joint with its own stamp (xarm_ros2 publishes arm and
gripper separately). An input's age is ``now - header.stamp`` on the node's clock (the receipt
time when a publisher leaves the stamp at zero); building fails with
:class:`~vt_policy_bridge.errors.StaleObservationError` naming the first input over its limit,
e.g. ``joint_states 412 ms old, limit 200 ms``, and the arm holds. An input stamped further in
the future than its limit fails the same way: after the system clock is stepped back (chrony at
boot), every stamp from before the step lies in the future, and a clamped age of zero would
keep a camera that has since gone silent "fresh" for the length of the step.

The gripper has its own age (``gripper_state``, limit ``gripper_max_age_ms``): xarm_ros2 publishes
the arm joints at ``joint_states_rate`` but the gripper's ``drive_joint`` from a separate start-up
thread every 500 ms (and never anew for a ``set_gripper_position`` service call), so one 200 ms
limit over both would make half of all observations stale. With ``commanded_gripper`` (a backend
whose driver does not report the gripper it moves) the grasp state is the last gripper command
the bridge sent (before the first: the joint reading, else open), never stale.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vt_msgs_py.convert import stamp_to_ns, taxels_to_numpy
from vt_policy_bridge.contact import contact_wrench, grid_positions
from vt_policy_bridge.errors import StaleObservationError
from vt_policy_bridge.images import preprocess
from vt_policy_bridge.kinematics import EeKinematics
from vt_policy_bridge.rotations import matrix_to_rotvec
from vt_policy_bridge.schemas import ObservationSchema

JOINT_STATES = 'joint_states'
GRIPPER_STATE = 'gripper_state'


@dataclasses.dataclass(frozen=True)
class RobotSnapshot:
    """The measured robot at one instant: what actions are integrated from.

    :param joints: joint positions by name, radians (gripper drive joint included when known).
    :param ee_pose: ``base_M_ee`` 4x4, metres (FK of the joints).
    :param gripper_closure: 0 open .. 1 closed.
    :param stamp_ns: the oldest joint stamp used.
    """

    joints: dict[str, float]
    ee_pose: np.ndarray
    gripper_closure: float
    stamp_ns: int


@dataclasses.dataclass(frozen=True)
class Observation:
    """One request, captured: vectors and prompt computed, images still as messages.

    :meth:`materialize` decodes and letterboxes the images: the bridge calls it on the inference
    worker's thread, so the control tick that captured the observation stays short. Messages are
    never mutated by subscribers (ROS intra-process rule), so reading them later is safe.

    :param vectors: the non-image keys (state vectors, prompt), final.
    :param images: image key -> (message, (height, width), transform).
    :param stamp_ns: when its oldest input was sampled; :param ages_ms: every input's age.
    """

    vectors: dict[str, Any]
    images: dict[str, tuple[Any, tuple[int, int], str]]
    stamp_ns: int
    ages_ms: dict[str, float]
    robot: RobotSnapshot

    def materialize(self) -> dict[str, Any]:
        """The openpi observation dict, keys in schema order (images first, prompt last)."""
        data: dict[str, Any] = {key: preprocess(msg, size[0], size[1], transform)
                                for key, (msg, size, transform) in self.images.items()}
        data.update(self.vectors)
        return data

    @property
    def data(self) -> dict[str, Any]:
        return self.materialize()


class ObservationBuilder:
    """Latest-message cache + schema -> observation.

    :param schema: which inputs, how old they may be, how to compose them.
    :param kinematics: FK of the end effector (needed for ``ee_*`` components and pose actions).
    :param arm_joints: arm joint names in state order, radians.
    :param gripper_joint: the joint whose position measures the gripper (xArm: ``drive_joint``).
    :param gripper_closed_position: that joint's position when closed (xArm: 0.85 rad; 0 is open).
    :param gripper_max_age_ms: age limit of the gripper joint, ms (apart from the arm joints').
    :param commanded_gripper: take the grasp state from :meth:`gripper_commanded`, not the joint.
    """

    def __init__(self, schema: ObservationSchema, kinematics: EeKinematics | None, arm_joints: Sequence[str],
                 gripper_joint: str = 'drive_joint', gripper_closed_position: float = 0.85,
                 gripper_max_age_ms: float = 1000.0, commanded_gripper: bool = False) -> None:
        self.schema = schema
        self.kinematics = kinematics
        self.arm_joints = tuple(arm_joints)
        self.gripper_joint = gripper_joint
        self.gripper_closed_position = float(gripper_closed_position)
        self.gripper_max_age_ms = float(gripper_max_age_ms)
        self.commanded_gripper = bool(commanded_gripper)
        self._commanded: float | None = None
        #: smoothed interval between arm joint states, ms (``None`` before two arrived)
        self.joint_period_ms: float | None = None
        self._images: dict[str, tuple[Any, int]] = {}
        self._joints: dict[str, tuple[float, int]] = {}
        self._taxels: tuple[Any, int] | None = None
        contact = schema.contact
        self._taxel_positions = (grid_positions(contact.rows, contact.cols, contact.pitch_m)
                                 if contact is not None else None)
        self._needs_gripper = schema.needs('gripper') or schema.action.kind == 'ee_delta'

    # --- inputs ------------------------------------------------------------------------------------
    @staticmethod
    def _stamp(msg: Any, receipt_ns: int) -> int:
        stamp = stamp_to_ns(msg.header.stamp)
        return stamp if stamp > 0 else receipt_ns

    def on_image(self, topic: str, msg: Any, receipt_ns: int) -> None:
        """Store the latest ``Image``/``CompressedImage`` of ``topic`` (not decoded yet)."""
        self._images[topic] = (msg, self._stamp(msg, receipt_ns))

    def on_joint_state(self, msg: Any, receipt_ns: int) -> None:
        """Merge a ``JointState`` by name; a non-finite position is dropped (the joint ages out)."""
        stamp = self._stamp(msg, receipt_ns)
        positions = np.asarray(msg.position, dtype=np.float64)
        self.update_joints(list(msg.name), positions, stamp)

    def update_joints(self, names: Sequence[str], positions: Sequence[float], stamp_ns: int) -> None:
        """Merge positions (radians) sampled at ``stamp_ns``, e.g. straight from a backend read."""
        first = self.arm_joints[0] if self.arm_joints else None
        if first in names and first in self._joints and stamp_ns > self._joints[first][1]:
            interval = (int(stamp_ns) - self._joints[first][1]) / 1e6
            self.joint_period_ms = (interval if self.joint_period_ms is None
                                    else 0.8 * self.joint_period_ms + 0.2 * interval)
        for name, value in zip(names, positions, strict=False):
            value = float(value)
            if math.isfinite(value):
                self._joints[name] = (value, int(stamp_ns))

    def on_taxels(self, msg: Any, receipt_ns: int) -> None:
        """Store the latest normalized ``TaxelArray``."""
        self._taxels = (msg, self._stamp(msg, receipt_ns))

    def slow_joint_states(self) -> str:
        """Why the arm joints arrive too rarely for their age limit ('' when they do not): each
        observation would then be stale for part of every period."""
        period, limit = self.joint_period_ms, self.schema.joint_state_max_age_ms
        if period is None or period <= limit:
            return ''
        return (f'the arm joints arrive every {period:.0f} ms, over the {limit:g} ms age limit: observations will '
                'be stale (xarm_ros2: launch with report_type:=dev for 100 Hz)')

    def gripper_commanded(self, closure: float, stamp_ns: int) -> None:
        """The controller accepted this gripper closure (0 open .. 1 closed): the grasp state with ``commanded_gripper``."""
        self._commanded = float(closure)

    def reset(self) -> None:
        """Forget every input (a new episode must not act on the previous one's frames)."""
        self._images.clear()
        self._joints.clear()
        self._taxels = None

    # --- ages --------------------------------------------------------------------------------------
    def _required_joints(self) -> list[str]:
        return list(self.arm_joints)

    def _gripper_age(self, now_ns: int) -> float | None:
        if self.commanded_gripper:
            return 0.0  # the bridge's own command, or (before one) the joint reading / open
        entry = self._joints.get(self.gripper_joint)
        return None if entry is None else _age(now_ns, entry[1])

    def ages_ms(self, now_ns: int) -> dict[str, float | None]:
        """Age of every input the schema uses, ms (``None``: never received; negative: stamped in the future)."""
        ages: dict[str, float | None] = {}
        stamps = [self._joints[n][1] if n in self._joints else None for n in self._required_joints()]
        ages[JOINT_STATES] = None if None in stamps else _joint_age(now_ns, stamps)  # type: ignore[arg-type]
        if self._needs_gripper:
            ages[GRIPPER_STATE] = self._gripper_age(now_ns)
        for slot in self.schema.images:
            entry = self._images.get(slot.topic)
            ages[slot.topic] = None if entry is None else _age(now_ns, entry[1])
        if self.schema.contact is not None:
            ages[self.schema.contact.topic] = None if self._taxels is None else _age(now_ns, self._taxels[1])
        return ages

    def limits_ms(self) -> dict[str, float]:
        limits = {JOINT_STATES: self.schema.joint_state_max_age_ms}
        if self._needs_gripper:
            limits[GRIPPER_STATE] = self.gripper_max_age_ms
        for slot in self.schema.images:
            limits[slot.topic] = min(slot.max_age_ms, limits.get(slot.topic, math.inf))
        if self.schema.contact is not None:
            limits[self.schema.contact.topic] = self.schema.contact.max_age_ms
        return limits

    def check(self, now_ns: int, only: Sequence[str] | None = None) -> dict[str, float]:
        """Ages of all inputs (ms, a few ms in the future read as 0); raise for the first one missing or over its limit."""
        ages = self.ages_ms(now_ns)
        for source, limit in self.limits_ms().items():
            if only is not None and source not in only:
                continue
            age = ages[source]
            if age is None or age > limit or age < -limit:
                raise StaleObservationError(source, age, limit)
        return {k: max(0.0, v) for k, v in ages.items() if v is not None}

    # --- building ----------------------------------------------------------------------------------
    def robot(self, now_ns: int) -> RobotSnapshot:
        """The measured robot now; raises when the joint states (arm or gripper) are stale."""
        self.check(now_ns, only=[JOINT_STATES, GRIPPER_STATE])
        joints = {name: value for name, (value, _) in self._joints.items()}
        stamp = min(self._joints[n][1] for n in self._required_joints())
        pose = self.kinematics.pose(joints) if self.kinematics is not None else np.eye(4)
        closure = 0.0
        if self.commanded_gripper and self._commanded is not None:
            closure = self._commanded
        elif self.gripper_joint in joints and self.gripper_closed_position != 0:
            closure = float(np.clip(joints[self.gripper_joint] / self.gripper_closed_position, 0.0, 1.0))
        return RobotSnapshot(joints, pose, closure, stamp)

    def build(self, now_ns: int, prompt: str) -> Observation:
        """Capture the observation for ``prompt`` (cheap); raises :class:`StaleObservationError` first.

        Images are decoded when :meth:`Observation.materialize` (or ``.data``) is called.
        """
        ages = self.check(now_ns)
        robot = self.robot(now_ns)
        images: dict[str, tuple[Any, tuple[int, int], str]] = {}
        data: dict[str, Any] = {}
        stamps = [robot.stamp_ns]
        for slot in self.schema.images:
            msg, stamp = self._images[slot.topic]
            images[slot.key] = (msg, (slot.height, slot.width), slot.transform)
            stamps.append(stamp)
        wrench = None
        if self.schema.needs('contact_wrench'):
            msg, stamp = self._taxels  # type: ignore[misc]
            wrench = contact_wrench(taxels_to_numpy(msg).readings, self._taxel_positions)  # type: ignore[arg-type]
            stamps.append(stamp)
        for vector in self.schema.vectors:
            parts = [self._component(c.kind, c.encoding, robot, wrench) for c in vector.components]
            data[vector.key] = np.concatenate(parts).astype(vector.dtype)
        data[self.schema.prompt_key] = str(prompt)
        return Observation(data, images, min(stamps), ages, robot)

    def _component(self, kind: str, encoding: str, robot: RobotSnapshot, wrench: np.ndarray | None) -> np.ndarray:
        if kind == 'ee_position':
            return robot.ee_pose[:3, 3].copy()
        if kind == 'ee_axis_angle':
            return matrix_to_rotvec(robot.ee_pose[:3, :3])
        if kind == 'gripper':
            value = robot.gripper_closure if encoding == 'closure' else 2.0 * robot.gripper_closure - 1.0
            return np.array([value])
        if kind == 'joint_positions':
            return np.array([robot.joints[n] for n in self.arm_joints])
        if kind == 'contact_wrench':
            return np.asarray(wrench, dtype=np.float64)
        raise ValueError(f'unknown state component {kind!r}')


def _age(now_ns: int, stamp_ns: int) -> float:
    """Signed age, ms: negative for a stamp in the future."""
    return (now_ns - stamp_ns) / 1e6


def _joint_age(now_ns: int, stamps: Sequence[int]) -> float:
    """The age that decides for the joints: the oldest stamp's, or the newest's when that lies further in the future.

    After a step back, a joint that went silent keeps its pre-step stamp, in the future, while
    the others are stamped anew: the oldest stamp alone would call it fresh.
    """
    oldest, newest = _age(now_ns, min(stamps)), _age(now_ns, max(stamps))
    return newest if -newest > oldest else oldest


def expected_shapes(schema: ObservationSchema, n_arm_joints: int) -> Mapping[str, tuple[tuple[int, ...], str]]:
    """Key -> (shape, dtype) of every array the schema produces (the prompt is a str)."""
    shapes: dict[str, tuple[tuple[int, ...], str]] = {}
    for slot in schema.images:
        shapes[slot.key] = ((slot.height, slot.width, 3), 'uint8')
    for vector in schema.vectors:
        shapes[vector.key] = ((vector.size(n_arm_joints),), vector.dtype)
    return shapes
