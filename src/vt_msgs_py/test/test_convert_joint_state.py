"""sensor_msgs/JointState <-> {name: position}."""

from __future__ import annotations

import array
import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vt_msgs_py.convert import dict_to_joint_state, joint_state_to_dict, stamp_to_ns
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import deserialize, msg_class, serialize

XARM7 = {f'joint{i}': 0.1 * i - 0.3 for i in range(1, 8)}


def _message(names: list[str], positions: list[float]):
    """A JointState built by hand, as an arm driver publishes it."""
    return msg_class('sensor_msgs/msg/JointState')(
        header=msg_class('std_msgs/msg/Header')(
            stamp=msg_class('builtin_interfaces/msg/Time')(sec=1, nanosec=0), frame_id=''
        ),
        name=names,
        position=np.array(positions, dtype=np.float64),
        velocity=np.zeros(0),
        effort=np.zeros(0),
    )


def test_round_trip_through_cdr_keeps_names_order_and_values() -> None:
    msg = dict_to_joint_state(XARM7, stamp_ns=1_757_502_239_709_764_991)
    back = deserialize(serialize(msg), 'sensor_msgs/msg/JointState')
    result = joint_state_to_dict(back)
    assert list(result) == list(XARM7)
    assert result == XARM7
    assert all(type(v) is float for v in result.values())
    assert stamp_to_ns(back.header.stamp) == 1_757_502_239_709_764_991
    assert back.velocity.size == 0 and back.effort.size == 0


def test_velocities_and_efforts_follow_the_position_order() -> None:
    velocities = {name: -float(i) for i, name in enumerate(reversed(list(XARM7)))}
    efforts = dict.fromkeys(XARM7, 2.5)
    msg = dict_to_joint_state(XARM7, velocities=velocities, efforts=efforts, frame_id='link_base')
    assert msg.name == list(XARM7)
    assert msg.velocity.tolist() == [velocities[n] for n in XARM7]
    assert msg.effort.tolist() == [2.5] * 7
    assert msg.header.frame_id == 'link_base'


def test_rclpy_like_message_with_array_positions() -> None:
    # rclpy holds float64[] as array.array('d') and string[] as a list
    msg = SimpleNamespace(name=['drive_joint', 'left_finger_joint'], position=array.array('d', [0.42, 0.01]))
    assert joint_state_to_dict(msg) == {'drive_joint': 0.42, 'left_finger_joint': 0.01}


def test_empty_message() -> None:
    assert joint_state_to_dict(_message([], [])) == {}


@given(
    st.dictionaries(
        st.text(min_size=1, max_size=12), st.floats(allow_nan=False, allow_infinity=False), max_size=10
    )
)
def test_property_round_trip(positions: dict[str, float]) -> None:
    back = deserialize(serialize(dict_to_joint_state(positions)), 'sensor_msgs/msg/JointState')
    assert joint_state_to_dict(back) == positions


# ---- errors name the joint ---------------------------------------------------------------------------


def test_fewer_positions_than_names() -> None:
    with pytest.raises(
        ConversionError, match=r"JointState\.position: 2 values for 3 names; no position for \['joint3'\]"
    ):
        joint_state_to_dict(_message(['joint1', 'joint2', 'joint3'], [0.0, 0.1]))


def test_more_positions_than_names() -> None:
    with pytest.raises(ConversionError, match=r'JointState\.position: 3 values for 2 names'):
        joint_state_to_dict(_message(['joint1', 'joint2'], [0.0, 0.1, 0.2]))


def test_duplicated_name() -> None:
    with pytest.raises(ConversionError, match=r"JointState\.name: joint 'joint2' appears more than once"):
        joint_state_to_dict(_message(['joint1', 'joint2', 'joint2'], [0.0, 0.1, 0.2]))


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_position_names_the_joint(bad: float) -> None:
    with pytest.raises(
        ConversionError, match=rf"JointState\.position: joint 'joint3' has non-finite position {bad}"
    ):
        joint_state_to_dict(_message(['joint1', 'joint2', 'joint3'], [0.0, 0.1, bad]))


def test_building_refuses_non_finite_and_non_numeric() -> None:
    with pytest.raises(ConversionError, match=r"positions: joint 'joint2' has non-finite value nan"):
        dict_to_joint_state({'joint1': 0.0, 'joint2': math.nan})
    with pytest.raises(ConversionError, match=r"positions: joint 'joint1' has non-numeric value 'up'"):
        dict_to_joint_state({'joint1': 'up'})  # type: ignore[dict-item]
    with pytest.raises(ConversionError, match=r"velocities: joint 'joint1' has non-finite value inf"):
        dict_to_joint_state({'joint1': 0.0}, velocities={'joint1': math.inf})


@pytest.mark.parametrize('name', ['', 7])
def test_building_refuses_bad_names(name: object) -> None:
    with pytest.raises(ConversionError, match=rf'positions: joint name {name!r} is not a non-empty str'):
        dict_to_joint_state({name: 0.0})  # type: ignore[dict-item]


def test_velocities_for_other_joints() -> None:
    with pytest.raises(
        ConversionError,
        match=r"velocities: joints differ from positions \(missing \['joint2'\], extra \['joint9'\]\)",
    ):
        dict_to_joint_state({'joint1': 0.0, 'joint2': 0.0}, velocities={'joint1': 0.0, 'joint9': 0.0})
    with pytest.raises(
        ConversionError, match=r"efforts: joints differ from positions \(missing \['joint1'\]"
    ):
        dict_to_joint_state({'joint1': 0.0}, efforts={})
