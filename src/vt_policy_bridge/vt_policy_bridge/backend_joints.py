"""The joints a backend reads itself (``xarm_sdk``, ``dry_run``): published and observed.

Such a backend is the only source of the arm's state, so the bridge publishes what it reads on
``joint_states_topic`` (for the overlay node and the recorder) and feeds the same readings to the
observation builder. The SDK reads the gripper less often than the arm: when its reading is older,
the arm and the gripper go out as two messages, each with its own stamp (consumers merge joint
states by name), and each gripper reading is published once, whether it went out with the arm or
alone.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vt_msgs_py.convert import dict_to_joint_state
from vt_policy_bridge.backends.base import RobotBackend
from vt_policy_bridge.messages import JOINT_STATE
from vt_policy_bridge.observation import ObservationBuilder


class BackendJoints:
    """Reads a backend's joints, publishes them and hands them to the observation builder.

    :param publisher: the ``sensor_msgs/JointState`` publisher of ``topic``.
    :param arm_joints: the arm's joint names (the rest of a reading is the gripper's).
    :param record: called with (topic, type, message, stamp_ns) for the episode recording.
    """

    def __init__(self, backend: RobotBackend, builder: ObservationBuilder, publisher: Any, topic: str,
                 arm_joints: list[str], record: Callable[[str, str, Any, int], None]) -> None:
        self.backend = backend
        self.builder = builder
        self.publisher = publisher
        self.topic = topic
        self.arm_joints = set(arm_joints)
        self._record = record
        self._gripper_published_ns: int | None = None

    def read(self) -> None:
        """Read the backend once and publish what it read.

        :raises VtError: the backend could not be read (the caller reports it).
        """
        state = self.backend.read_state()
        positions = state.positions()
        gripper_stamp = state.stamp_ns if state.gripper_stamp_ns is None else state.gripper_stamp_ns
        if gripper_stamp == state.stamp_ns:  # read together: one message
            self._gripper_published_ns = gripper_stamp
            self._publish(positions, state.stamp_ns)
            return
        arm = self.arm_joints
        self._publish({n: v for n, v in positions.items() if n in arm}, state.stamp_ns)
        if gripper_stamp != self._gripper_published_ns:
            self._gripper_published_ns = gripper_stamp
            self._publish({n: v for n, v in positions.items() if n not in arm}, gripper_stamp)

    def _publish(self, positions: dict[str, float], stamp_ns: int) -> None:
        if not positions:
            return
        self.builder.update_joints(list(positions), list(positions.values()), stamp_ns)
        msg = dict_to_joint_state(positions, stamp_ns)
        self.publisher.publish(msg)
        self._record(self.topic, JOINT_STATE, msg, stamp_ns)
