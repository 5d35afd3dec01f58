"""Nanosecond stamps <-> builtin_interfaces/Time and std_msgs/Header."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vt_msgs_py.convert import make_header, ns_to_stamp, stamp_to_ns
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import deserialize, serialize

INT32_NS = st.integers(min_value=-(2**31) * 10**9, max_value=(2**31) * 10**9 - 1)


@given(INT32_NS)
def test_round_trip_every_representable_time(ns: int) -> None:
    stamp = ns_to_stamp(ns)
    assert 0 <= stamp.nanosec < 10**9
    assert stamp_to_ns(stamp) == ns


def test_known_split_and_floor_for_negative_times() -> None:
    stamp = ns_to_stamp(1_757_502_239_709_764_991)
    assert (stamp.sec, stamp.nanosec) == (1_757_502_239, 709_764_991)
    assert stamp.__msgtype__ == 'builtin_interfaces/msg/Time'
    negative = ns_to_stamp(-1)
    assert (negative.sec, negative.nanosec) == (-1, 999_999_999)


def test_numpy_integers_are_accepted() -> None:
    assert stamp_to_ns(ns_to_stamp(np.int64(5_000_000_001))) == 5_000_000_001


def test_rclpy_like_stamp_is_read_by_attribute() -> None:
    # stand-in for rclpy's builtin_interfaces.msg.Time: attributes only
    assert stamp_to_ns(SimpleNamespace(sec=12, nanosec=34)) == 12_000_000_034


def test_header_serializes_and_keeps_stamp_and_frame() -> None:
    header = make_header(1_700_000_000_123_456_789, 'camera_color_optical_frame')
    back = deserialize(serialize(header), 'std_msgs/msg/Header')
    assert back.frame_id == 'camera_color_optical_frame'
    assert stamp_to_ns(back.stamp) == 1_700_000_000_123_456_789


@pytest.mark.parametrize('bad', [1.5e9, '10', None, True])
def test_non_integer_nanoseconds_are_refused(bad: object) -> None:
    with pytest.raises(ConversionError, match='stamp_ns'):
        ns_to_stamp(bad)  # type: ignore[arg-type]


def test_sec_outside_int32_is_refused() -> None:
    with pytest.raises(ConversionError, match=r'stamp_ns: .*sec=2147483648'):
        ns_to_stamp(2**31 * 10**9)


@pytest.mark.parametrize('nanosec', [10**9, -1])
def test_stamp_with_nanosec_out_of_range_is_refused(nanosec: int) -> None:
    with pytest.raises(ConversionError, match=rf'stamp\.nanosec: {nanosec}'):
        stamp_to_ns(SimpleNamespace(sec=1, nanosec=nanosec))


def test_header_frame_id_must_be_str() -> None:
    with pytest.raises(ConversionError, match=r"frame_id: b'cam'"):
        make_header(0, b'cam')  # type: ignore[arg-type]
