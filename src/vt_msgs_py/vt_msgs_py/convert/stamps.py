"""Stamps and headers: integer nanoseconds on our side, ``builtin_interfaces/Time`` on the wire.

Every stamp in the workspace is an ``int`` of nanoseconds (as in the mcap library), because a
float of seconds cannot hold a 2020s epoch time to the nanosecond. These helpers are the only
place that splits or joins ``sec``/``nanosec``.
"""

from __future__ import annotations

import operator
from typing import Any

from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class

NS_PER_S = 1_000_000_000
_INT32_MIN = -(2**31)
_INT32_MAX = 2**31 - 1


def stamp_to_ns(stamp: Any) -> int:
    """Join a ``builtin_interfaces/Time`` (typestore dataclass or rclpy object) into nanoseconds.

    :param stamp: anything with integer ``sec`` (s) and ``nanosec`` (ns, in [0, 1e9)).
    :return: ``sec * 1e9 + nanosec``, in ns.
    :raises ConversionError: when ``nanosec`` is outside [0, 1e9), which no ROS clock produces.
    """
    sec = int(stamp.sec)
    nanosec = int(stamp.nanosec)
    if not 0 <= nanosec < NS_PER_S:
        raise ConversionError(f'stamp.nanosec: {nanosec} is outside [0, 999999999] (sec={sec})')
    return sec * NS_PER_S + nanosec


def ns_to_stamp(ns: int) -> Any:
    """Split nanoseconds into a ``builtin_interfaces/msg/Time`` dataclass.

    Negative times floor towards the past (-1 ns is ``sec=-1, nanosec=999999999``), which is how
    rclpy's ``Duration``/``Time`` arithmetic represents them.

    :param ns: time in integer nanoseconds (Python or numpy integer; floats are refused because
        they silently lose nanoseconds beyond 2**53).
    :raises ConversionError: for a non-integer or a time whose ``sec`` does not fit int32.
    """
    if isinstance(ns, bool):
        raise ConversionError(f'stamp_ns: {ns!r} is a bool, not integer nanoseconds')
    try:
        value = operator.index(ns)
    except TypeError:
        raise ConversionError(f'stamp_ns: {ns!r} ({type(ns).__name__}) is not integer nanoseconds') from None
    sec, nanosec = divmod(value, NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise ConversionError(
            f'stamp_ns: {value} gives sec={sec}, outside int32 (builtin_interfaces/Time.sec)'
        )
    return msg_class('builtin_interfaces/msg/Time')(sec=sec, nanosec=nanosec)


def make_header(stamp_ns: int, frame_id: str) -> Any:
    """Build a ``std_msgs/msg/Header``.

    :param stamp_ns: sample time, integer ns.
    :param frame_id: the TF frame the data is expressed in (``''`` when there is none).
    :raises ConversionError: for a bad stamp or a ``frame_id`` that is not a ``str``.
    """
    if not isinstance(frame_id, str):
        raise ConversionError(f'frame_id: {frame_id!r} ({type(frame_id).__name__}) is not a str')
    return msg_class('std_msgs/msg/Header')(stamp=ns_to_stamp(stamp_ns), frame_id=frame_id)
