"""JointState and TaxelArray read from CDR bytes agree with rosbags' deserializer, and refuse bad bytes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vt_msgs_py.bag import BagMessage
from vt_msgs_py.convert import dict_to_joint_state, numpy_to_taxels, stamp_to_ns, taxels_to_numpy
from vt_msgs_py.errors import BagError, ConversionError
from vt_msgs_py.typestore import deserialize, serialize, typestore
from vt_overlay.fast_cdr import joint_positions, recorded_joints, recorded_taxels, taxel_frame

names = st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF), min_size=1, max_size=9)


@settings(max_examples=60, deadline=None)
@given(pads=st.lists(names, min_size=1, max_size=3, unique=True), n=st.integers(0, 5),
       frame=st.text(st.characters(min_codepoint=33, max_codepoint=126), max_size=11),
       stamp=st.integers(0, 2**31 * 10**9 - 1), seed=st.integers(0, 2**31), normalized=st.booleans())
def test_taxel_frames_equal_the_deserialized_ones(pads, n, frame, stamp, seed, normalized) -> None:
    readings = np.random.default_rng(seed).uniform(-1, 1, (len(pads), n, 3)) * (1 if normalized else 300)
    frame_ids = [f'{frame}{k}' for k in range(len(pads))]  # different lengths shift the 8-byte alignment
    data = serialize(numpy_to_taxels(readings, pads, normalized, stamp, frame_ids=frame_ids))
    assert taxel_frame(data) == taxels_to_numpy(deserialize(data, 'vt_msgs/msg/TaxelArray'))


@settings(max_examples=60, deadline=None)
@given(joints=st.lists(names, min_size=0, max_size=9, unique=True), stamp=st.integers(0, 2**31 * 10**9 - 1), seed=st.integers(0, 2**31))
def test_joint_positions_equal_the_deserialized_ones(joints, stamp, seed) -> None:
    values = np.random.default_rng(seed).uniform(-3, 3, len(joints))
    msg = dict_to_joint_state(dict(zip(joints, values.tolist(), strict=True)), stamp, velocities=dict.fromkeys(joints, 0.5))
    got = joint_positions(serialize(msg))
    ref = deserialize(serialize(msg), 'sensor_msgs/msg/JointState')
    assert got.names == list(ref.name) and got.stamp_ns == stamp_to_ns(ref.header.stamp)
    assert np.array_equal(got.positions, np.asarray(ref.position))


def test_truncated_or_inconsistent_bytes_name_the_offset() -> None:
    data = serialize(numpy_to_taxels(np.zeros((2, 9, 3)), ['left', 'right'], True, 5))
    for cut in (8, 30, 100, len(data) - 8):
        with pytest.raises(ConversionError, match=r'TaxelArray CDR: .*byte \d+'):
            taxel_frame(data[:cut])
    with pytest.raises(ConversionError, match='bytes, but the taxels end at byte'):
        taxel_frame(data + bytes(8))
    joints = serialize(dict_to_joint_state({'a': 1.0, 'b': 2.0}, 5))
    with pytest.raises(ConversionError, match=r'JointState CDR: .* at byte \d+'):
        joint_positions(joints[:-20])


def test_values_are_checked_as_for_a_decoded_message() -> None:
    """The bytes path hands the values to taxels_to_numpy: a normalized reading of 1.5 is refused."""
    msg = numpy_to_taxels(np.zeros((1, 2, 3)), ['left'], False, 5)
    msg.taxels[1].wrench.force.x = 1.5
    msg.normalized = True
    with pytest.raises(ConversionError, match=r"pad 'left' taxel 1 force.x is 1.5, outside \[-1, 1\]"):
        taxel_frame(serialize(msg))


def test_big_endian_payloads_fall_back_to_the_deserializer() -> None:
    store = typestore()
    msg = numpy_to_taxels(np.full((1, 3, 3), 0.25), ['left'], True, 7)
    big = store.serialize_cdr(msg, 'vt_msgs/msg/TaxelArray', little_endian=False)
    assert taxel_frame(big) is None
    recorded = BagMessage('/vt/taxels', 'vt_msgs/msg/TaxelArray', 0, 0, bytes(big))
    assert recorded_taxels(recorded) == taxels_to_numpy(msg)
    state = dict_to_joint_state({'j': 0.5}, 9)
    big = store.serialize_cdr(state, 'sensor_msgs/msg/JointState', little_endian=False)
    assert joint_positions(big) is None
    got = recorded_joints(BagMessage('/joint_states', 'sensor_msgs/msg/JointState', 0, 0, bytes(big)))
    assert got.names == ['j'] and got.positions.tolist() == [0.5] and got.stamp_ns == 9


@pytest.mark.parametrize('other', ['left_pad', 'left_pax', 'l', 'left_pad_2'])
def test_a_pad_whose_taxels_name_different_frames_is_refused_as_decoded_ones_are(other: str) -> None:
    """The reader takes a pad's taxels as one strided run only when they all name the pad's frame
    (same length, same bytes); otherwise the message goes through taxels_to_numpy's own check."""
    msg = numpy_to_taxels(np.zeros((2, 4, 3)), ['left', 'right'], True, 5)
    msg.taxels[2].header.frame_id = other
    data = serialize(msg)
    if other == 'left_pad':
        assert taxel_frame(data) == taxels_to_numpy(deserialize(data, 'vt_msgs/msg/TaxelArray'))
        return
    with pytest.raises(ConversionError, match=r"TaxelArray.taxels\[0:4\].header.frame_id: pad 'left' mixes frames"):
        taxels_to_numpy(deserialize(data, 'vt_msgs/msg/TaxelArray'))
    with pytest.raises(ConversionError, match=r"TaxelArray.taxels\[0:4\].header.frame_id: pad 'left' mixes frames"):
        taxel_frame(data)


def test_messages_of_one_size_laid_out_differently_each_read_their_own_values() -> None:
    """Layouts are kept by where the taxels start and the message size: a message of the same
    size whose pads name frames of other lengths must not be read through the other's layout."""
    rng = np.random.default_rng(4)
    first = numpy_to_taxels(rng.uniform(-1, 1, (2, 3, 3)), ['left', 'right'], True, 5, frame_ids=['abcdefghij', 'a'])
    second = numpy_to_taxels(rng.uniform(-1, 1, (2, 3, 3)), ['left', 'right'], True, 6, frame_ids=['a', 'abcdefghij'])
    a, b = serialize(first), serialize(second)
    assert len(a) == len(b)  # and the same pads: the taxels start at the same byte
    for _ in range(2):
        assert taxel_frame(a) == taxels_to_numpy(first) and taxel_frame(b) == taxels_to_numpy(second)


def test_joint_states_of_a_known_layout_read_their_own_positions_and_stamp() -> None:
    """After the first message of a publisher, its names are taken from the layout kept for the
    bytes up to the last name: the positions and stamp must still be each message's own, and a
    message whose names or frame differ must not be read through that layout."""
    arm = [f'joint{i}' for i in range(1, 8)]
    rng = np.random.default_rng(8)
    for k in range(3):
        values = rng.uniform(-3, 3, 7)
        got = joint_positions(serialize(dict_to_joint_state(dict(zip(arm, values.tolist(), strict=True)), 100 + k)))
        assert got.names == arm and got.stamp_ns == 100 + k and np.array_equal(got.positions, values)
    renamed = joint_positions(serialize(dict_to_joint_state(dict(zip(arm[::-1], range(7), strict=True)), 7)))
    assert renamed.names == arm[::-1] and renamed.positions.tolist() == list(range(7))
    other_frame = dict_to_joint_state(dict(zip(arm, range(7), strict=True)), 7)
    other_frame.header.frame_id = 'base'
    got = joint_positions(serialize(other_frame))
    assert got.names == arm and got.positions.tolist() == list(range(7))
    got.names.append('mine')  # the caller's list, not the layout's
    assert joint_positions(serialize(other_frame)).names == arm
    with pytest.raises(ConversionError, match=r'JointState CDR: sequence of 7 doubles runs past the end at byte \d+'):
        joint_positions(serialize(other_frame)[:-20])  # the names whole, the positions cut


def test_corrupt_bytes_the_deserializer_refuses_are_refused_here_too() -> None:
    """A string without its NUL, a nanosecond field of 1e9 or more: rosbags and stamp_to_ns refuse
    them, and so do the CDR readers (every path, cached layouts included), naming the byte."""
    taxels = serialize(numpy_to_taxels(np.zeros((2, 3, 3)), ['left', 'right'], True, 5))
    assert taxel_frame(taxels) is not None  # its layout is kept now
    at = taxels.index(b'right_pad') + len('right_pad')  # the NUL of the first right taxel's frame id
    for bad, error in (
        (taxels[:at] + b'X' + taxels[at + 1 :], r'TaxelArray CDR: frame_id of length 10 does not end in NUL at byte \d+'),
        (taxels[:8] + (10**9).to_bytes(4, 'little') + taxels[12:], r'TaxelArray CDR: header.stamp.nanosec 1000000000 is outside \[0, 999999999\] at byte 8'),
    ):
        with pytest.raises(Exception, match='.'):
            taxels_to_numpy(deserialize(bad, 'vt_msgs/msg/TaxelArray'))
        with pytest.raises(ConversionError, match=error):
            taxel_frame(bad)
    joints = serialize(dict_to_joint_state({'joint1': 0.5}, 5))
    assert joint_positions(joints) is not None
    at = joints.index(b'joint1') + len('joint1')
    with pytest.raises(ConversionError, match=r'JointState CDR: string of length 7 does not end in NUL at byte \d+'):
        joint_positions(joints[:at] + b'X' + joints[at + 1 :])
    with pytest.raises(ConversionError, match=r'JointState CDR: header.stamp.nanosec 1000000000 is outside \[0, 999999999\] at byte 8'):
        joint_positions(joints[:8] + (10**9).to_bytes(4, 'little') + joints[12:])


def test_a_message_of_a_kept_layouts_size_with_another_taxel_count_is_read_as_its_own() -> None:
    """Layouts are kept by taxel count too: the same bytes declaring fewer taxels (the rest then
    trailing) must fail as trailing bytes, not be read through the longer layout."""
    six = numpy_to_taxels(np.zeros((1, 6, 3)), ['left'], True, 5)
    data = serialize(six)
    assert taxel_frame(data) == taxels_to_numpy(six)
    four = bytearray(data)
    per_pad = 4 + ((data.index(b'left\x00') + 5 - 4 + 3) & ~3)  # after the pad name, aligned: taxels_per_pad
    count = 4 + ((per_pad + 5 - 4 + 3) & ~3)  # then normalized (1 byte), then the taxel count, aligned
    assert [int.from_bytes(data[at : at + 4], 'little') for at in (per_pad, count)] == [6, 6]
    four[per_pad : per_pad + 4] = four[count : count + 4] = (4).to_bytes(4, 'little')
    with pytest.raises(ConversionError, match=r'TaxelArray CDR: \d+ bytes, but the taxels end at byte \d+'):
        taxel_frame(bytes(four))


def test_no_pads_and_trailing_bytes_is_refused() -> None:
    empty = serialize(numpy_to_taxels(np.zeros((0, 2, 3)), [], True, 5))
    with pytest.raises(ConversionError, match='bytes, but the taxels end at byte'):
        taxel_frame(empty + bytes(24))


def test_taxel_arrays_of_a_known_header_read_their_own_fields() -> None:
    """After a driver's first message its header (frame, pads, taxels per pad, normalized, count)
    is taken from the header kept for those bytes: stamps and readings must still be each message's
    own, and a header differing in one byte (the normalized flag, the pad order) read as its own."""
    rng = np.random.default_rng(12)
    for k in range(3):
        msg = numpy_to_taxels(rng.uniform(-1, 1, (2, 9, 3)), ['left', 'right'], True, 1_000 + k)
        assert taxel_frame(serialize(msg)) == taxels_to_numpy(msg)
    raw = numpy_to_taxels(rng.uniform(-300, 300, (2, 9, 3)), ['left', 'right'], False, 7)
    swapped = numpy_to_taxels(rng.uniform(-1, 1, (2, 9, 3)), ['right', 'left'], True, 8)
    for msg in (raw, swapped, raw):
        got = taxel_frame(serialize(msg))
        assert got == taxels_to_numpy(msg) and (got.normalized, got.pads) == (msg.normalized, tuple(msg.pads))
    lying = deserialize(serialize(raw), 'vt_msgs/msg/TaxelArray')
    lying.normalized = True  # raw microtesla under a header that says normalized: one byte differs
    assert sum(a != b for a, b in zip(serialize(lying), serialize(raw), strict=True)) == 1
    with pytest.raises(ConversionError, match=r'outside \[-1, 1\] although normalized is true'):
        taxel_frame(serialize(lying))


def test_the_same_taxels_split_into_other_pads_are_read_as_their_own() -> None:
    """A layout keeps each pad's frame, so it is kept per split into pads: the same taxel bytes
    declared as one pad of 4 (mixing frames L and R, which the deserializer refuses) after two
    pads of 2 must not be read with the two pads' frames (found by a property test)."""
    two = numpy_to_taxels(np.zeros((2, 2, 3)), ['a', 'b'], True, 5, frame_ids=['L', 'R'])
    one = deserialize(serialize(two), 'vt_msgs/msg/TaxelArray')
    one.pads, one.taxels_per_pad, one.header.frame_id = ['ab'], 4, 'ffffffff'  # same size, taxels at the same byte
    assert len(serialize(one)) == len(serialize(two))
    assert taxel_frame(serialize(two)) == taxels_to_numpy(two)
    with pytest.raises(ConversionError, match=r"pad 'ab' mixes frames"):
        taxel_frame(serialize(one))
    same = numpy_to_taxels(np.zeros((1, 4, 3)), ['ab'], True, 5, frame_ids=['L'])
    again = deserialize(serialize(same), 'vt_msgs/msg/TaxelArray')
    again.pads, again.taxels_per_pad = ['a', 'b'], 2  # the other way round: both pads on frame L
    assert taxel_frame(serialize(same)).frame_ids == ('L',)
    assert taxel_frame(serialize(again)).frame_ids == ('L', 'L') == taxels_to_numpy(again).frame_ids


def test_an_encapsulation_other_than_cdr_little_endian_goes_to_the_deserializer() -> None:
    """Only the second header byte says the byte order; a first byte other than 0 is an
    encapsulation rosbags refuses, and the fast readers leave it to it (which raises)."""
    taxels = serialize(numpy_to_taxels(np.zeros((1, 2, 3)), ['left'], True, 5))
    joints = serialize(dict_to_joint_state({'joint1': 0.5}, 5))
    assert taxel_frame(b'\x01' + taxels[1:]) is None and joint_positions(b'\x01' + joints[1:]) is None
    with pytest.raises(BagError, match='malformed CDR: Invalid or unsupported CDR encapsulation'):
        recorded_taxels(BagMessage('/vt/taxels', 'vt_msgs/msg/TaxelArray', 0, 0, b'\x01' + taxels[1:]))


def test_joint_states_are_checked_to_their_end_as_the_deserializer_checks_them() -> None:
    """The velocities and efforts are not used, but a message cut or corrupted in them, or with more
    than 3 bytes after them, is refused as rosbags refuses it (on a kept layout too); 1-3 bytes of
    padding are taken, and an empty position sequence (a velocity-only publisher) is not aligned."""
    msg = dict_to_joint_state({'j1': 0.5, 'j2': -1.0}, 7, velocities={'j1': 0.1, 'j2': 0.2}, efforts={'j1': 3.0, 'j2': 4.0})
    data = serialize(msg)
    for _ in range(2):  # the second time through the kept layout
        assert joint_positions(data).positions.tolist() == [0.5, -1.0]
        assert joint_positions(data + bytes(3)).positions.tolist() == [0.5, -1.0]
        for bad in (data[:-8], data[:-16], data + bytes(4)):
            with pytest.raises(ConversionError, match='JointState CDR'):
                joint_positions(bad)
    # the velocity count follows the positions: where an empty velocity's count is without them
    velocity_count = len(serialize(dict_to_joint_state({'j1': 0.5, 'j2': -1.0}, 7))) - 8
    assert int.from_bytes(data[velocity_count : velocity_count + 4], 'little') == 2
    corrupt = data[:velocity_count] + (1000).to_bytes(4, 'little') + data[velocity_count + 4 :]
    with pytest.raises(ConversionError, match=r'sequence of 1000 doubles runs past the end'):
        joint_positions(corrupt)
    velocity_only = deserialize(data, 'sensor_msgs/msg/JointState')
    velocity_only.position = np.zeros(0)
    got = joint_positions(serialize(velocity_only))
    assert got.names == ['j1', 'j2'] and got.positions.size == 0


def test_taxel_arrays_take_up_to_three_bytes_of_padding_as_the_deserializer_does() -> None:
    """A TaxelArray without taxels ends on 4 bytes, not 8: a DDS that pads messages may add 1-3,
    which rosbags accepts; 4 more are a size mismatch for both."""
    empty = numpy_to_taxels(np.zeros((0, 4, 3)), [], True, 5)
    data = serialize(empty)
    for padding in (1, 3):
        assert taxel_frame(data + bytes(padding)) == taxels_to_numpy(deserialize(data + bytes(padding), 'vt_msgs/msg/TaxelArray'))
    with pytest.raises(ConversionError, match=r'TaxelArray CDR: \d+ bytes, but the taxels end at byte \d+'):
        taxel_frame(data + bytes(4))
