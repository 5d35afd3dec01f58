"""Builders for the messages the bridge publishes and records (typestore dataclasses).

Status, interventions, episode headers and trial scores are ``std_msgs/String`` holding one JSON
object: readable in ``ros2 topic echo``, in Foxglove and by ``vt-policy eval-report`` without a
custom message type (``vt_msgs`` defines only TaxelArray); numbers are plain floats, keys stable.
"""

from __future__ import annotations

import json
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


def json_message(payload: dict[str, Any]) -> Any:
    """A ``std_msgs/String`` carrying ``payload`` as compact JSON (numpy values converted)."""
    return new_message(STRING, data=json.dumps(payload, separators=(',', ':'), sort_keys=True, default=_plain))


def read_json(msg: Any) -> dict[str, Any]:
    """The object of a :func:`json_message` (attribute access only, so rclpy objects work)."""
    return json.loads(msg.data)


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (set, tuple)):
        return list(value)
    raise TypeError(f'{type(value).__name__} is not JSON serializable')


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
