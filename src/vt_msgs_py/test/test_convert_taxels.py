"""vt_msgs/TaxelArray <-> TaxelFrame, against the contract in DESIGN.md."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from mcap_ros2._dynamic import generate_dynamic

from vt_msgs_py.convert import NORMALIZED_TOLERANCE, TaxelFrame, numpy_to_taxels, stamp_to_ns, taxels_to_numpy
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import TAXEL_ARRAY, deserialize, serialize, typestore

STAMP = 1_757_502_239_709_764_991


def _readings(pads: int = 2, n: int = 9, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (pads, n, 3))


def _rclpy_like(
    readings: np.ndarray, pads: list[str], frames: list[str], normalized: bool = True
) -> SimpleNamespace:
    """Stand-in for an rclpy TaxelArray: nested attribute-only objects."""

    def ns(**kw):
        return SimpleNamespace(**kw)

    stamp = ns(sec=STAMP // 10**9, nanosec=STAMP % 10**9)
    taxels = [
        ns(
            header=ns(stamp=stamp, frame_id=frames[p]),
            wrench=ns(force=ns(x=x, y=y, z=z), torque=ns(x=0.0, y=0.0, z=0.0)),
        )
        for p in range(len(pads))
        for x, y, z in readings[p].tolist()
    ]
    return ns(
        header=ns(stamp=stamp, frame_id=''),
        pads=pads,
        taxels_per_pad=readings.shape[1],
        normalized=normalized,
        taxels=taxels,
    )


def test_message_follows_the_contract() -> None:
    readings = _readings()
    msg = numpy_to_taxels(readings, ['left', 'right'], True, STAMP)
    assert msg.__msgtype__ == TAXEL_ARRAY
    assert msg.pads == ['left', 'right']
    assert msg.taxels_per_pad == 9
    assert msg.normalized is True
    assert len(msg.taxels) == 18
    assert stamp_to_ns(msg.header.stamp) == STAMP
    for k, taxel in enumerate(msg.taxels):
        p, i = divmod(k, 9)
        assert taxel.header.frame_id == ('left_pad', 'right_pad')[p]
        assert stamp_to_ns(taxel.header.stamp) == STAMP
        force, torque = taxel.wrench.force, taxel.wrench.torque
        assert (force.x, force.y, force.z) == tuple(readings[p, i])
        assert (torque.x, torque.y, torque.z) == (0.0, 0.0, 0.0)
    # every taxel owns its objects: editing one header must not change another
    msg.taxels[0].header.frame_id = 'edited'
    assert msg.taxels[1].header.frame_id == 'left_pad'


def test_round_trip_through_cdr() -> None:
    readings = _readings(seed=1) * 250.0  # raw microtesla, not limited to [-1, 1]
    msg = numpy_to_taxels(readings, ['left', 'right'], False, STAMP, frame_ids=['l_tip', 'r_tip'])
    frame = taxels_to_numpy(deserialize(serialize(msg), TAXEL_ARRAY))
    assert frame.stamp_ns == STAMP
    assert frame.pads == ('left', 'right')
    assert frame.frame_ids == ('l_tip', 'r_tip')
    assert frame.normalized is False
    assert frame.taxels_per_pad == 9
    assert frame.readings.dtype == np.float64
    assert np.array_equal(frame.readings, readings)
    assert not frame.readings.flags.writeable
    assert np.array_equal(frame.pad('right'), readings[1])


def test_independent_decoder_sees_the_same_values() -> None:
    readings = _readings(seed=2)
    text, _ = typestore().generate_msgdef(TAXEL_ARRAY, ros_version=2)
    decoded = generate_dynamic(TAXEL_ARRAY, text)[TAXEL_ARRAY](
        serialize(numpy_to_taxels(readings, ['a', 'b'], True, STAMP))
    )
    got = np.array([(t.wrench.force.x, t.wrench.force.y, t.wrench.force.z) for t in decoded.taxels]).reshape(
        2, 9, 3
    )
    assert np.array_equal(got, readings)
    assert [t.header.frame_id for t in decoded.taxels] == ['a_pad'] * 9 + ['b_pad'] * 9


def test_rclpy_like_message() -> None:
    readings = _readings(pads=1, n=4, seed=3)
    frame = taxels_to_numpy(_rclpy_like(readings, ['left'], ['left_pad']))
    assert frame == TaxelFrame(STAMP, ('left',), readings, True, ('left_pad',))


def test_single_pad_and_zero_taxels() -> None:
    frame = taxels_to_numpy(numpy_to_taxels(np.zeros((2, 0, 3)), ['left', 'right'], True, 0))
    assert frame.readings.shape == (2, 0, 3)


def test_tolerance_at_the_normalized_limit() -> None:
    readings = np.full((1, 1, 3), 1.0 + NORMALIZED_TOLERANCE / 2)
    assert (
        taxels_to_numpy(numpy_to_taxels(readings, ['left'], True, 0)).readings[0, 0, 0] == readings[0, 0, 0]
    )


@settings(max_examples=40, deadline=None)
@given(
    readings=hnp.arrays(
        np.float64,
        st.tuples(st.integers(1, 3), st.integers(1, 10), st.just(3)),
        elements=st.floats(-1.0, 1.0),
    ),
    stamp=st.integers(0, 2**31 * 10**9 - 1),
)
def test_property_round_trip(readings: np.ndarray, stamp: int) -> None:
    pads = [f'pad{i}' for i in range(readings.shape[0])]
    frame = taxels_to_numpy(deserialize(serialize(numpy_to_taxels(readings, pads, True, stamp)), TAXEL_ARRAY))
    assert np.array_equal(frame.readings, readings)
    assert frame.stamp_ns == stamp


# ---- errors -------------------------------------------------------------------------------------------


def test_taxel_count_does_not_match_pads_times_n() -> None:
    msg = numpy_to_taxels(_readings(), ['left', 'right'], True, 0)
    msg.taxels.pop()
    with pytest.raises(
        ConversionError,
        match=r'TaxelArray\.taxels: 17 entries, expected len\(pads\) x taxels_per_pad = 2 x 9 = 18',
    ):
        taxels_to_numpy(msg)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_reading_names_pad_and_taxel(bad: float) -> None:
    readings = _readings()
    readings[1, 4, 2] = bad
    with pytest.raises(
        ConversionError, match=rf"readings: pad 'right' taxel 4 force\.z is {bad} \(non-finite\)"
    ):
        numpy_to_taxels(readings, ['left', 'right'], True, 0)
    with pytest.raises(ConversionError, match=rf"TaxelArray\.taxels: pad 'right' taxel 4 force\.z is {bad}"):
        taxels_to_numpy(_rclpy_like(readings, ['left', 'right'], ['left_pad', 'right_pad']))


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_raw_reading_is_refused_too(bad: float) -> None:
    readings = _readings() * 300.0
    readings[0, 8, 1] = bad
    with pytest.raises(
        ConversionError, match=rf"readings: pad 'left' taxel 8 force\.y is {bad} \(non-finite\)"
    ):
        numpy_to_taxels(readings, ['left', 'right'], False, 0)
    with pytest.raises(ConversionError, match=rf"TaxelArray\.taxels: pad 'left' taxel 8 force\.y is {bad}"):
        taxels_to_numpy(_rclpy_like(readings, ['left', 'right'], ['left_pad', 'right_pad'], normalized=False))


def test_normalized_reading_outside_unit_range() -> None:
    readings = _readings()
    readings[0, 2, 0] = -1.01
    with pytest.raises(
        ConversionError, match=r"readings: pad 'left' taxel 2 force\.x is -1\.01, outside \[-1, 1\]"
    ):
        numpy_to_taxels(readings, ['left', 'right'], True, 0)
    with pytest.raises(ConversionError, match=r"TaxelArray\.taxels: pad 'left' taxel 2 force\.x is -1\.01"):
        taxels_to_numpy(_rclpy_like(readings, ['left', 'right'], ['left_pad', 'right_pad'], normalized=True))
    # the same values are fine as raw readings
    assert taxels_to_numpy(numpy_to_taxels(readings, ['left', 'right'], False, 0)).readings[0, 2, 0] == -1.01


def test_frame_ids_that_differ_within_a_pad() -> None:
    msg = numpy_to_taxels(_readings(), ['left', 'right'], True, 0)
    msg.taxels[11].header.frame_id = 'left_pad'
    with pytest.raises(
        ConversionError,
        match=r"TaxelArray\.taxels\[9:18\]\.header\.frame_id: pad 'right' mixes frames \['left_pad', 'right_pad'\]",
    ):
        taxels_to_numpy(msg)


def test_duplicate_or_empty_pad_names() -> None:
    with pytest.raises(ConversionError, match=r"pads: pad 'left' appears more than once"):
        numpy_to_taxels(_readings(), ['left', 'left'], True, 0)
    with pytest.raises(ConversionError, match=r"pads: pad name '' is not a non-empty str"):
        numpy_to_taxels(_readings(), ['left', ''], True, 0)
    msg = numpy_to_taxels(_readings(), ['left', 'right'], True, 0)
    msg.pads = ['left', 'left']
    with pytest.raises(ConversionError, match=r"TaxelArray\.pads: pad 'left' appears more than once"):
        taxels_to_numpy(msg)


@pytest.mark.parametrize('shape', [(2, 9), (2, 9, 2), (3, 9, 3), (18, 3)])
def test_shape_that_does_not_match_pads(shape: tuple[int, ...]) -> None:
    with pytest.raises(
        ConversionError, match=r'readings: shape .* expected \(len\(pads\), N, 3\) = \(2, N, 3\)'
    ):
        numpy_to_taxels(np.zeros(shape), ['left', 'right'], True, 0)


def test_non_numeric_readings() -> None:
    with pytest.raises(ConversionError, match=r'readings: not an array of numbers'):
        numpy_to_taxels([[['a', 'b', 'c']]], ['left'], True, 0)


def test_frame_ids_not_one_per_pad() -> None:
    with pytest.raises(
        ConversionError, match=r"frame_ids: \['left_pad'\] is not one str per pad \['left', 'right'\]"
    ):
        numpy_to_taxels(_readings(), ['left', 'right'], True, 0, frame_ids=['left_pad'])


def test_normalized_must_be_a_bool() -> None:
    # catches a swapped argument order such as numpy_to_taxels(readings, pads, stamp_ns, True)
    with pytest.raises(ConversionError, match=r'normalized: 1757502239709764991 is not a bool'):
        numpy_to_taxels(_readings(), ['left', 'right'], STAMP, True)  # type: ignore[arg-type]


def test_unknown_pad_lookup() -> None:
    frame = taxels_to_numpy(numpy_to_taxels(_readings(), ['left', 'right'], True, 0))
    with pytest.raises(ConversionError, match=r"pad: 'middle' is not in this frame"):
        frame.pad('middle')
