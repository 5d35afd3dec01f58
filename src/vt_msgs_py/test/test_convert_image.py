"""sensor_msgs/Image <-> numpy for every supported encoding, with padding, big-endian data and rclpy-like input."""

from __future__ import annotations

import array
import struct
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vt_msgs_py.convert import (
    IMAGE_ENCODINGS,
    image_encoding_info,
    image_to_numpy,
    numpy_to_image,
    stamp_to_ns,
)
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import deserialize, msg_class, serialize

ENCODINGS = list(IMAGE_ENCODINGS)


def _pixels(encoding: str, height: int, width: int, seed: int = 0) -> np.ndarray:
    """Random pixels of an encoding's shape and dtype (32FC1 includes negative and large values)."""
    channels, dtype = IMAGE_ENCODINGS[encoding]
    shape = (height, width) if channels == 1 else (height, width, channels)
    rng = np.random.default_rng(seed)
    if dtype.kind == 'f':
        return (rng.standard_normal(shape) * 1e3).astype(dtype)
    return rng.integers(0, np.iinfo(dtype).max, size=shape, endpoint=True, dtype=dtype)


def _wire_message(
    pixels: np.ndarray, encoding: str, *, padding: int = 0, bigendian: bool = False, data_type=None
):
    """Build an Image by hand from raw bytes, the way a camera driver lays rows out (not via numpy_to_image)."""
    channels, dtype = IMAGE_ENCODINGS[encoding]
    height, width = pixels.shape[:2]
    order = '>' if bigendian else '<'
    row_bytes = width * channels * dtype.itemsize
    rows = [pixels[r].astype(dtype.newbyteorder(order)).tobytes() + b'\xee' * padding for r in range(height)]
    raw = b''.join(rows)
    data = np.frombuffer(raw, dtype=np.uint8).copy() if data_type is None else data_type(raw)
    return msg_class('sensor_msgs/msg/Image')(
        header=msg_class('std_msgs/msg/Header')(
            stamp=msg_class('builtin_interfaces/msg/Time')(sec=3, nanosec=4), frame_id='cam'
        ),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=int(bigendian),
        step=row_bytes + padding,
        data=data,
    )


def _rclpy_like(msg, data) -> SimpleNamespace:
    """Stand-in for an rclpy Image: same attributes, ``data`` as rclpy holds it (array.array('B') or bytes)."""
    return SimpleNamespace(
        header=SimpleNamespace(stamp=SimpleNamespace(sec=3, nanosec=4), frame_id='cam'),
        height=msg.height,
        width=msg.width,
        encoding=msg.encoding,
        is_bigendian=msg.is_bigendian,
        step=msg.step,
        data=data,
    )


@pytest.mark.parametrize('encoding', ENCODINGS)
def test_numpy_to_image_writes_little_endian_rows_without_padding(encoding: str) -> None:
    pixels = _pixels(encoding, 5, 7)
    msg = numpy_to_image(pixels, encoding, stamp_ns=1_500_000_000, frame_id='cam_optical')
    channels, dtype = IMAGE_ENCODINGS[encoding]
    assert (msg.height, msg.width, msg.encoding, msg.is_bigendian) == (5, 7, encoding, 0)
    assert msg.step == 7 * channels * dtype.itemsize
    assert bytes(msg.data) == pixels.astype(dtype.newbyteorder('<')).tobytes()
    assert msg.header.frame_id == 'cam_optical'
    assert stamp_to_ns(msg.header.stamp) == 1_500_000_000


@pytest.mark.parametrize('encoding', ENCODINGS)
def test_round_trip_through_cdr_for_every_encoding(encoding: str) -> None:
    pixels = _pixels(encoding, 4, 6, seed=1)
    back = deserialize(serialize(numpy_to_image(pixels, encoding)), 'sensor_msgs/msg/Image')
    out = image_to_numpy(back)
    assert out.dtype == IMAGE_ENCODINGS[encoding][1]
    assert out.shape == pixels.shape
    assert np.array_equal(out, pixels)


@pytest.mark.parametrize('encoding', ENCODINGS)
def test_step_padding_is_skipped_and_the_result_is_a_read_only_view(encoding: str) -> None:
    pixels = _pixels(encoding, 3, 5, seed=2)
    msg = _wire_message(pixels, encoding, padding=3)
    out = image_to_numpy(msg)
    assert np.array_equal(out, pixels)
    assert np.shares_memory(out, msg.data)
    assert not out.flags.writeable
    with pytest.raises(ValueError, match='read-only'):
        out[0, 0] = 0


@pytest.mark.parametrize('encoding', ['mono16', '16UC1', '32FC1'])
def test_big_endian_data_is_returned_native_endian(encoding: str) -> None:
    pixels = _pixels(encoding, 4, 3, seed=3)
    msg = _wire_message(pixels, encoding, padding=2, bigendian=True)
    out = image_to_numpy(msg)
    assert out.dtype.isnative
    assert np.array_equal(out, pixels)
    assert not out.flags.writeable


def test_big_endian_flag_is_meaningless_for_byte_encodings() -> None:
    pixels = _pixels('bgr8', 2, 2)
    msg = _wire_message(pixels, 'bgr8', bigendian=True)
    assert np.array_equal(image_to_numpy(msg), pixels)


def test_known_bytes_decode_to_known_pixels() -> None:
    # one 2x2 rgb8 row-padded image and one big-endian mono16 pixel, written out byte by byte
    rgb = _wire_message(np.zeros((2, 2, 3), np.uint8), 'rgb8', padding=2)
    rgb.data = np.frombuffer(bytes([1, 2, 3, 4, 5, 6, 0xEE, 0xEE, 7, 8, 9, 10, 11, 12, 0xEE, 0xEE]), np.uint8)
    assert image_to_numpy(rgb).tolist() == [[[1, 2, 3], [4, 5, 6]], [[7, 8, 9], [10, 11, 12]]]
    mono = _wire_message(np.zeros((1, 1), np.uint16), 'mono16', bigendian=True)
    mono.data = np.frombuffer(b'\x01\x02', np.uint8)
    assert image_to_numpy(mono)[0, 0] == 0x0102
    depth = _wire_message(np.zeros((1, 1), np.float32), '32FC1')
    depth.data = np.frombuffer(struct.pack('<f', 1.25), np.uint8)
    assert image_to_numpy(depth)[0, 0] == np.float32(1.25)


@pytest.mark.parametrize('holder', ['array', 'bytes'])
def test_rclpy_like_message_with_array_or_bytes_data(holder: str) -> None:
    pixels = _pixels('bgra8', 3, 4, seed=4)
    msg = _wire_message(pixels, 'bgra8', padding=4)
    raw = bytes(msg.data)
    data = array.array('B', raw) if holder == 'array' else raw
    out = image_to_numpy(_rclpy_like(msg, data))
    assert np.array_equal(out, pixels)
    assert not out.flags.writeable
    if holder == 'array':
        assert np.shares_memory(out, np.frombuffer(data, np.uint8))


def test_strided_data_array_is_read_correctly() -> None:
    pixels = _pixels('mono8', 3, 4, seed=5)
    msg = _wire_message(pixels, 'mono8')
    spread = np.zeros(2 * msg.data.size, np.uint8)
    spread[::2] = msg.data
    msg.data = spread[::2]
    assert np.array_equal(image_to_numpy(msg), pixels)


def test_single_channel_accepts_trailing_unit_axis() -> None:
    pixels = _pixels('mono8', 3, 3)
    msg = numpy_to_image(pixels[:, :, None], 'mono8')
    assert np.array_equal(image_to_numpy(msg), pixels)


def test_message_owns_a_copy_of_the_pixels() -> None:
    pixels = _pixels('rgb8', 2, 2)
    msg = numpy_to_image(pixels, 'rgb8')
    pixels[:] = 0
    assert bytes(msg.data) != bytes(pixels.tobytes())


def test_big_endian_input_array_is_written_little_endian() -> None:
    pixels = np.array([[1, 256]], dtype='>u2')
    assert bytes(numpy_to_image(pixels, '16UC1').data) == b'\x01\x00\x00\x01'


def test_non_contiguous_input_array() -> None:
    base = _pixels('bgr8', 6, 8)
    view = base[::2, ::2]
    assert np.array_equal(image_to_numpy(numpy_to_image(view, 'bgr8')), view)


def test_empty_image() -> None:
    msg = numpy_to_image(np.zeros((0, 4, 3), np.uint8), 'rgb8')
    assert (msg.height, msg.width, msg.step, len(msg.data)) == (0, 4, 12, 0)
    assert image_to_numpy(msg).shape == (0, 4, 3)


def test_depth_nan_and_inf_pass_by_default_per_rep_118() -> None:
    depth = np.array([[np.nan, 0.5], [np.inf, -np.inf]], dtype=np.float32)
    out = image_to_numpy(numpy_to_image(depth, '32FC1'))
    assert np.array_equal(out, depth, equal_nan=True)


def test_depth_non_finite_refused_when_required() -> None:
    depth = np.array([[0.5, 0.7], [0.9, np.nan]], dtype=np.float32)
    with pytest.raises(
        ConversionError, match=r'array: 1 non-finite pixel\(s\), first at \(row, col\) \(1, 1\)'
    ):
        numpy_to_image(depth, '32FC1', require_finite=True)
    msg = numpy_to_image(depth, '32FC1')
    with pytest.raises(ConversionError, match=r'Image\.data: 1 non-finite pixel'):
        image_to_numpy(msg, require_finite=True)


def test_image_encoding_info() -> None:
    assert image_encoding_info('bgra8') == (4, np.dtype(np.uint8))
    assert image_encoding_info('16UC1') == (1, np.dtype(np.uint16))
    assert image_encoding_info('32FC1') == (1, np.dtype(np.float32))


# ---- errors: each names the field and the value -------------------------------------------------


@pytest.mark.parametrize('encoding', ['yuv422', 'BGR8', 'bayer_rggb8', '', '8UC3'])
def test_unsupported_encoding_is_named(encoding: str) -> None:
    msg = _wire_message(_pixels('bgr8', 1, 1), 'bgr8')
    msg.encoding = encoding
    with pytest.raises(ConversionError, match=rf"Image\.encoding: '{encoding}' is not a supported encoding"):
        image_to_numpy(msg)
    with pytest.raises(ConversionError, match=rf"encoding: '{encoding}' is not a supported"):
        numpy_to_image(np.zeros((1, 1, 3), np.uint8), encoding)


def test_step_shorter_than_a_row() -> None:
    msg = _wire_message(_pixels('mono16', 2, 4), 'mono16')
    msg.step = 7
    with pytest.raises(
        ConversionError, match=r'Image\.step: 7 bytes is shorter than a row of width 4 x 2 bytes = 8'
    ):
        image_to_numpy(msg)


@pytest.mark.parametrize('delta', [-1, 1, -12])
def test_data_length_not_height_times_step(delta: int) -> None:
    msg = _wire_message(_pixels('rgb8', 2, 2), 'rgb8', padding=2)
    raw = bytes(msg.data)
    msg.data = np.frombuffer(raw[:delta] if delta < 0 else raw + b'\x00' * delta, np.uint8)
    with pytest.raises(
        ConversionError, match=rf'Image\.data: {16 + delta} bytes, expected height x step = 2 x 8 = 16'
    ):
        image_to_numpy(msg)


def test_data_that_is_not_a_byte_buffer() -> None:
    msg = _wire_message(_pixels('mono8', 2, 2), 'mono8')
    msg.data = np.zeros(4, dtype=np.int64)
    with pytest.raises(ConversionError, match=r'Image\.data: array of dtype int64, expected uint8'):
        image_to_numpy(msg)
    msg.data = array.array('d', [0.0] * 4)
    with pytest.raises(ConversionError, match=r'Image\.data: buffer items are 8 bytes wide'):
        image_to_numpy(msg)
    msg.data = [0, 0, 0, 0]
    with pytest.raises(ConversionError, match=r'Image\.data: list is not a byte buffer'):
        image_to_numpy(msg)


@pytest.mark.parametrize(
    ('shape', 'encoding', 'needs'),
    [
        ((4, 4), 'rgb8', r'\(H, W, 3\)'),
        ((4, 4, 4), 'bgr8', r'\(H, W, 3\)'),
        ((4, 4, 3), 'mono8', r'\(H, W\)'),
        ((4,), 'mono16', r'\(H, W\)'),
        ((2, 2, 3), 'rgba8', r'\(H, W, 4\)'),
    ],
)
def test_shape_that_does_not_fit_the_encoding(shape: tuple[int, ...], encoding: str, needs: str) -> None:
    dtype = IMAGE_ENCODINGS[encoding][1]
    with pytest.raises(
        ConversionError,
        match=rf"array: shape {re_tuple(shape)} does not fit '{encoding}', which needs {needs}",
    ):
        numpy_to_image(np.zeros(shape, dtype), encoding)


def re_tuple(shape: tuple[int, ...]) -> str:
    return str(shape).replace('(', r'\(').replace(')', r'\)')


@pytest.mark.parametrize(
    ('dtype', 'encoding'),
    [(np.float64, 'mono16'), (np.uint16, 'mono8'), (np.float64, '32FC1'), (np.int8, 'bgr8')],
)
def test_dtype_that_does_not_fit_the_encoding(dtype: type, encoding: str) -> None:
    channels = IMAGE_ENCODINGS[encoding][0]
    shape = (2, 2) if channels == 1 else (2, 2, channels)
    with pytest.raises(ConversionError, match=rf"array: dtype {np.dtype(dtype)} does not fit '{encoding}'"):
        numpy_to_image(np.zeros(shape, dtype), encoding)


# ---- property: any supported image survives a hand-laid message with arbitrary padding/endianness ----


@settings(max_examples=60, deadline=None)
@given(
    encoding=st.sampled_from(ENCODINGS),
    height=st.integers(0, 6),
    width=st.integers(1, 6),
    padding=st.integers(0, 9),
    bigendian=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_property_wire_layouts_decode_to_the_pixels(
    encoding: str, height: int, width: int, padding: int, bigendian: bool, seed: int
) -> None:
    pixels = _pixels(encoding, height, width, seed)
    out = image_to_numpy(_wire_message(pixels, encoding, padding=padding, bigendian=bigendian))
    assert np.array_equal(out, pixels)
    assert np.array_equal(image_to_numpy(numpy_to_image(out, encoding)), pixels)
