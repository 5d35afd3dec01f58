"""Where an episode's streams are in a recording, and how to read their stamps cheaply.

A :class:`StreamConfig` names the topics (from the rig file and the command line), the
interpretation of the gripper and the rule choosing a recording's taxel source;
:func:`header_stamp_ns` reads a message's ``header.stamp`` straight from its CDR bytes (every
sensor message starts with a Header), so the first pass over a recording learns every camera
frame's stamp without decoding a single image.
"""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from vt_dataset.gripper import GripperConfig
from vt_msgs_py.convert import stamp_to_ns
from vt_overlay.replay_source import TaxelSource

#: Types whose first field is ``std_msgs/Header``.
HEADER_TYPES = frozenset({
    'sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage', 'sensor_msgs/msg/CameraInfo',
    'sensor_msgs/msg/JointState', 'vt_msgs/msg/TaxelArray', 'geometry_msgs/msg/PoseStamped',
    'geometry_msgs/msg/WrenchStamped',
})


@dataclasses.dataclass(frozen=True)
class StreamConfig:
    """Topics and conventions of the recordings (defaults: DESIGN.md's topic table, the xArm gripper).

    :param joint_state_topic: sensor_msgs/JointState topic (arm and gripper, merged by name).
    :param joint_names: JointState name -> URDF joint name renames (the rig's ``joint_names``).
    :param taxel_source: ``(topics of a recording, its name) -> TaxelSource``: which taxel topic
        is read and how it is normalized (:func:`vt_overlay.replay_source.taxel_source` bound to
        the rig, ``--scale`` and ``--baseline-samples``); ``None``: taxels are not read.
    :param ee_pose_topic: geometry_msgs/PoseStamped of the end effector in the base frame, used
        instead of forward kinematics when set.
    :param contact_threshold: a normalized taxel reading of norm above this is contact.
    :param max_gap_s: the nearest sample of a required stream may be at most this far from a tick.
    """

    joint_state_topic: str = '/joint_states'
    joint_names: Mapping[str, str] = dataclasses.field(default_factory=dict)
    taxel_source: Callable[[Sequence[str], str], TaxelSource] | None = None
    ee_pose_topic: str | None = None
    gripper: GripperConfig = dataclasses.field(default_factory=GripperConfig)
    contact_threshold: float = 0.05
    max_gap_s: float = 0.2


def header_stamp_ns(msgtype: str, data: bytes, fallback_ns: int) -> int:
    """``header.stamp`` of a CDR message whose first field is a Header; ``fallback_ns`` when zero.

    CDR: 4 bytes of encapsulation (byte 1: 0 big-, 1 little-endian), then int32 sec, uint32 nanosec.
    """
    if msgtype not in HEADER_TYPES or len(data) < 12:
        return fallback_ns
    endian = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(f'{endian}iI', data, 4)
    stamp = sec * 1_000_000_000 + nanosec
    return stamp if stamp > 0 else fallback_ns


def msg_stamp_ns(msg: Any, fallback_ns: int) -> int:
    """The decoded message's header stamp, or ``fallback_ns`` when it has none or it is zero."""
    header = getattr(msg, 'header', None)
    if header is None:
        return fallback_ns
    stamp = stamp_to_ns(header.stamp)
    return stamp if stamp > 0 else fallback_ns
