"""The sim robot backend of vt_policy_bridge: the bridge's commands become the sim node's command topics.

Registered as ``sim`` in the entry-point group ``vt_policy_bridge.backends`` (setup.py), so the
bridge runs with ``backend: sim`` without importing MuJoCo. It talks to :class:`vt_sim.sim_node.SimNode`
over topics on the bridge's own context, the same way on ROS (two processes) and in-process:

* ``send_pose_target`` -> ``/vt_sim/pose_target`` (PoseStamped of the bridge's ``ee_frame`` in
  ``link_base``; the sim node's ``tool_frame`` must be the same link);
* ``send_joint_target`` -> ``/vt_sim/joint_target`` (JointState, radians);
* ``send_gripper`` -> ``/vt_sim/gripper_target`` (Float64, closure 0 open .. 1 closed);
* ``hold``/``stop`` -> ``/vt_sim/hold`` (Empty); after ``stop`` targets are refused until
  ``clear_stop``, as on the real arm.

The sim node publishes ``/joint_states`` itself, so :attr:`publishes_joint_states` is false and
:meth:`read_state` returns the latest message it received (a :class:`BackendError` naming the age
when none arrived or it is older than ``max_state_age_s``, 0.5 s).
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from typing import Any

import numpy as np

from vt_msgs_py.convert import dict_to_joint_state, joint_state_to_dict, stamp_to_ns
from vt_msgs_py.typestore import msg_class
from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends.base import (
    GRIPPER_CLOSED_RAD,
    GRIPPER_JOINT,
    BackendOptions,
    RobotBackend,
    RobotState,
)
from vt_policy_bridge.errors import BackendError
from vt_runtime.context import RELIABLE, SENSOR_DATA
from vt_sim.sim_node import GRIPPER_TARGET, HOLD, JOINT_TARGET, POSE_TARGET
from vt_sim.sim_outputs import pose_stamped

MAX_STATE_AGE_S = 0.5


class SimBackend(RobotBackend):
    """See the module docstring. Settings: ``base_frame`` (default ``link_base``), ``max_state_age_s``."""

    name = 'sim'
    publishes_joint_states = False
    supports_joint_targets = True

    def __init__(self, options: BackendOptions) -> None:
        super().__init__(options)
        self._base_frame = str(options.settings.get('base_frame', 'link_base'))
        self._max_age_ns = int(float(options.settings.get('max_state_age_s', MAX_STATE_AGE_S)) * 1e9)
        self._lock = threading.Lock()
        self._positions: dict[str, float] = {}
        self._stamp_ns: int | None = None
        self._stopped = False
        self._pubs: dict[str, Any] = {}
        self._subscribed = False

    def connect(self) -> None:
        ctx = self.options.ctx
        if ctx is None:
            raise BackendError('sim backend: needs the bridge node context (BackendOptions.ctx)')
        if not self._pubs:
            self._pubs = {
                'pose': ctx.create_publisher('geometry_msgs/msg/PoseStamped', POSE_TARGET, RELIABLE),
                'joints': ctx.create_publisher('sensor_msgs/msg/JointState', JOINT_TARGET, RELIABLE),
                'gripper': ctx.create_publisher('std_msgs/msg/Float64', GRIPPER_TARGET, RELIABLE),
                'hold': ctx.create_publisher('std_msgs/msg/Empty', HOLD, RELIABLE),
            }
        if not self._subscribed:
            ctx.create_subscription('sensor_msgs/msg/JointState', '/joint_states', self._on_joint_state, SENSOR_DATA)
            self._subscribed = True
        self._stopped = False
        self._connected = True

    def disconnect(self) -> None:
        self._connected = False

    def _on_joint_state(self, msg: Any) -> None:
        positions = joint_state_to_dict(msg)
        with self._lock:
            self._positions.update(positions)
            self._stamp_ns = stamp_to_ns(msg.header.stamp)

    def read_state(self) -> RobotState:
        self._require_connected()
        now = int(self.options.clock_ns())
        with self._lock:
            stamp, positions = self._stamp_ns, dict(self._positions)
        if stamp is None:
            raise BackendError('sim backend: no /joint_states from the sim node yet')
        if now - stamp > self._max_age_ns:
            raise BackendError(f'sim backend: /joint_states {(now - stamp) / 1e6:.0f} ms old, '
                               f'limit {self._max_age_ns / 1e6:.0f} ms')
        names = tuple(n for n in (*self.options.arm_joints, GRIPPER_JOINT) if n in positions)
        closure = positions.get(GRIPPER_JOINT)
        return RobotState(stamp, names, np.array([positions[n] for n in names]),
                          None if closure is None else float(np.clip(closure / GRIPPER_CLOSED_RAD, 0.0, 1.0)))

    def _refuse_when_stopped(self, what: str) -> None:
        self._require_connected()
        if self._stopped:
            raise BackendError(f'sim backend: {what} refused, the arm is e-stopped (clear_stop() first)')

    def send_pose_target(self, pose: Pose) -> None:
        self._refuse_when_stopped('pose target')
        self._pubs['pose'].publish(pose_stamped(pose.matrix(), int(self.options.clock_ns()), self._base_frame))

    def send_joint_target(self, positions: Mapping[str, float]) -> None:
        self._refuse_when_stopped('joint target')
        self._pubs['joints'].publish(dict_to_joint_state({n: float(v) for n, v in positions.items()},
                                                         int(self.options.clock_ns())))

    def send_gripper(self, closure: float) -> None:
        self._refuse_when_stopped('gripper command')
        self._pubs['gripper'].publish(msg_class('std_msgs/msg/Float64')(data=float(np.clip(closure, 0.0, 1.0))))

    def hold(self) -> None:
        self._require_connected()
        self._pubs['hold'].publish(msg_class('std_msgs/msg/Empty')())

    def stop(self) -> None:
        self._stopped = True
        if self._connected:
            self._pubs['hold'].publish(msg_class('std_msgs/msg/Empty')())

    def clear_stop(self) -> None:
        self._require_connected()
        self._stopped = False
