"""``sensor_msgs/JointState`` <-> ``{joint name: position}``.

Joints are addressed by name, never by index: xarm_ros2 publishes arm and gripper in separate
messages, and a consumer merges them by name. So a message whose names cannot be paired
one-to-one with finite positions is refused outright rather than half-read.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from vt_msgs_py.convert.stamps import make_header
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class


def joint_state_to_dict(msg: Any) -> dict[str, float]:
    """Pair each joint name with its position.

    :param msg: a ``sensor_msgs/JointState`` (typestore dataclass or rclpy object).
    :return: name -> position (radians for revolute joints, metres for prismatic), in message order.
    :raises ConversionError: when ``position`` and ``name`` differ in length, a name repeats,
        or a position is non-finite; the message names the joint.
    """
    names = list(msg.name)
    positions = np.asarray(msg.position, dtype=np.float64).reshape(-1)
    if positions.size != len(names):
        missing = names[positions.size :]
        detail = f'; no position for {missing}' if missing else ''
        raise ConversionError(f'JointState.position: {positions.size} values for {len(names)} names{detail}')
    result = dict(zip(names, positions.tolist(), strict=True))
    if len(result) != len(names):
        dup = next(n for i, n in enumerate(names) if n in names[:i])
        raise ConversionError(f'JointState.name: joint {dup!r} appears more than once in {names}')
    if not np.isfinite(positions).all():
        i = int(np.flatnonzero(~np.isfinite(positions))[0])
        raise ConversionError(
            f'JointState.position: joint {names[i]!r} has non-finite position {positions[i]}'
        )
    return result


def dict_to_joint_state(
    positions: Mapping[str, float],
    stamp_ns: int = 0,
    velocities: Mapping[str, float] | None = None,
    efforts: Mapping[str, float] | None = None,
    frame_id: str = '',
) -> Any:
    """Build a ``sensor_msgs/msg/JointState`` with names in ``positions``' order.

    :param positions: joint name -> position, radians (revolute) or metres (prismatic).
    :param stamp_ns: sample time, integer ns.
    :param velocities: optional name -> velocity (rad/s or m/s); must cover exactly the same joints.
    :param efforts: optional name -> effort (N·m or N); must cover exactly the same joints.
    :param frame_id: header frame (JointState usually leaves it empty).
    :raises ConversionError: for a non-str name, a non-finite position, or velocities/efforts
        whose joints differ from ``positions``'.
    """
    names = list(positions)
    for name in names:
        if not isinstance(name, str) or not name:
            raise ConversionError(f'positions: joint name {name!r} is not a non-empty str')
    values = _finite(positions, names, 'positions')
    return msg_class('sensor_msgs/msg/JointState')(
        header=make_header(stamp_ns, frame_id),
        name=names,
        position=np.array(values, dtype=np.float64),
        velocity=np.array(_matching(velocities, names, 'velocities'), dtype=np.float64),
        effort=np.array(_matching(efforts, names, 'efforts'), dtype=np.float64),
    )


def _finite(values: Mapping[str, float], names: list[str], field: str) -> list[float]:
    """Values in ``names`` order, refusing non-numbers and non-finite numbers by joint."""
    out: list[float] = []
    for name in names:
        value = values[name]
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ConversionError(f'{field}: joint {name!r} has non-numeric value {value!r}') from None
        if not math.isfinite(number):
            raise ConversionError(f'{field}: joint {name!r} has non-finite value {number}')
        out.append(number)
    return out


def _matching(values: Mapping[str, float] | None, names: list[str], field: str) -> list[float]:
    """An optional per-joint array: empty when absent, else exactly the joints of ``positions``."""
    if values is None:
        return []
    known = set(names)
    missing = [n for n in names if n not in values]
    extra = [n for n in values if n not in known]
    if missing or extra:
        raise ConversionError(f'{field}: joints differ from positions (missing {missing}, extra {extra})')
    return _finite(values, names, field)
