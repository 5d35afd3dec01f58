"""sensor_msgs/CompressedImage (jpeg, png) <-> numpy, with compressed_image_transport's format strings."""

from __future__ import annotations

import array
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from vt_msgs_py.convert import (
    CompressedFormat,
    compressed_to_numpy,
    numpy_to_compressed,
    parse_compressed_format,
    stamp_to_ns,
)
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import deserialize, msg_class, serialize


def _scene(height: int = 48, width: int = 64) -> np.ndarray:
    """A smooth BGR test picture with distinct channels (JPEG keeps smooth content within a few levels)."""
    y, x = np.mgrid[0:height, 0:width]
    return np.stack(
        [x * 255 // (width - 1), y * 255 // (height - 1), (x + y) * 255 // (width + height - 2)], -1
    ).astype(np.uint8)


def _message(payload: np.ndarray | bytes, fmt: str):
    """A CompressedImage built by hand around an encoder's output (not via numpy_to_compressed)."""
    data = (
        np.frombuffer(bytes(payload), np.uint8)
        if not isinstance(payload, np.ndarray)
        else payload.reshape(-1)
    )
    return msg_class('sensor_msgs/msg/CompressedImage')(
        header=msg_class('std_msgs/msg/Header')(
            stamp=msg_class('builtin_interfaces/msg/Time')(sec=0, nanosec=0), frame_id=''
        ),
        format=fmt,
        data=data,
    )


def _encoded(img: np.ndarray, ext: str) -> np.ndarray:
    ok, buf = cv2.imencode(ext, img)
    assert ok
    return buf.reshape(-1)


@pytest.mark.parametrize(
    ('encoding', 'to_input'),
    [
        ('bgr8', lambda bgr: bgr),
        ('rgb8', lambda bgr: bgr[..., ::-1]),
        ('bgra8', lambda bgr: np.dstack([bgr, np.full(bgr.shape[:2], 77, np.uint8)])),
        ('rgba8', lambda bgr: np.dstack([bgr[..., ::-1], np.full(bgr.shape[:2], 77, np.uint8)])),
    ],
)
@pytest.mark.parametrize('codec', ['jpeg', 'png'])
def test_colour_round_trip_decodes_to_bgr(encoding: str, to_input, codec: str) -> None:
    bgr = _scene()
    msg = numpy_to_compressed(
        to_input(bgr), codec, stamp_ns=2_000_000_001, frame_id='wrist', encoding=encoding
    )
    assert msg.format == f'{encoding}; {codec} compressed bgr8'
    assert msg.header.frame_id == 'wrist'
    assert stamp_to_ns(msg.header.stamp) == 2_000_000_001
    out = compressed_to_numpy(deserialize(serialize(msg), 'sensor_msgs/msg/CompressedImage'))
    assert out.shape == bgr.shape
    assert out.dtype == np.uint8
    if codec == 'png':
        assert np.array_equal(out, bgr)
    else:
        assert np.abs(out.astype(int) - bgr).mean() < 3.0


@pytest.mark.parametrize(
    ('encoding', 'dtype', 'codec'),
    [
        ('mono8', np.uint8, 'jpeg'),
        ('mono8', np.uint8, 'png'),
        ('mono16', np.uint16, 'png'),
        ('16UC1', np.uint16, 'png'),
    ],
)
def test_mono_round_trip_is_two_dimensional(encoding: str, dtype: type, codec: str) -> None:
    gray = (_scene()[..., 0].astype(np.uint32) * (257 if dtype is np.uint16 else 1)).astype(dtype)
    msg = numpy_to_compressed(gray, codec, encoding=encoding)
    assert msg.format == f'{encoding}; {codec} compressed '
    out = compressed_to_numpy(msg)
    assert out.shape == gray.shape
    assert out.dtype == dtype
    if codec == 'png':
        assert np.array_equal(out, gray)
    else:
        assert np.abs(out.astype(int) - gray).mean() < 3.0


def test_payload_bytes_are_the_codec_the_format_names() -> None:
    jpeg = numpy_to_compressed(_scene(), 'jpg')
    assert jpeg.format == 'bgr8; jpeg compressed bgr8'
    assert bytes(jpeg.data[:3]) == b'\xff\xd8\xff'
    png = numpy_to_compressed(_scene(), 'png')
    assert bytes(png.data[:8]) == b'\x89PNG\r\n\x1a\n'


def test_jpeg_quality_is_applied() -> None:
    noisy = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    low = numpy_to_compressed(noisy, 'jpeg', quality=10)
    high = numpy_to_compressed(noisy, 'jpeg', quality=95)
    assert len(low.data) < len(high.data) / 2


@pytest.mark.parametrize('fmt', ['jpeg', 'png', ''])
def test_bare_format_from_other_publishers_is_bgr(fmt: str) -> None:
    bgr = _scene()
    out = compressed_to_numpy(_message(_encoded(bgr, '.png'), fmt))
    assert np.array_equal(out, bgr)


def test_payload_compressed_in_rgb_order_is_swapped_to_bgr() -> None:
    bgr = _scene()
    # an RGB array handed to an encoder that assumes BGR: what 'rgb8; png compressed rgb8' carries
    payload = _encoded(bgr[..., ::-1].copy(), '.png')
    assert np.array_equal(compressed_to_numpy(_message(payload, 'rgb8; png compressed rgb8')), bgr)
    assert np.array_equal(
        compressed_to_numpy(_message(_encoded(bgr, '.png'), 'rgb8; png compressed bgr8')), bgr
    )


def test_png_with_alpha_drops_alpha() -> None:
    bgra = np.dstack([_scene(), np.full((48, 64), 10, np.uint8)])
    out = compressed_to_numpy(_message(_encoded(bgra, '.png'), 'png'))
    assert np.array_equal(out, bgra[..., :3])


def test_rclpy_like_message_with_array_and_bytes_data() -> None:
    payload = bytes(_encoded(_scene(), '.png'))
    for data in (array.array('B', payload), payload):
        msg = SimpleNamespace(
            header=SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=2), frame_id=''),
            format='bgr8; png compressed bgr8',
            data=data,
        )
        assert np.array_equal(compressed_to_numpy(msg), _scene())


@pytest.mark.parametrize(
    ('fmt', 'parsed'),
    [
        ('jpeg', CompressedFormat(None, 'jpeg', True)),
        ('png', CompressedFormat(None, 'png', True)),
        ('', CompressedFormat(None, None, True)),
        ('bgr8; jpeg compressed bgr8', CompressedFormat('bgr8', 'jpeg', True)),
        ('rgb8; jpeg compressed bgr8', CompressedFormat('rgb8', 'jpeg', True)),
        ('rgb8; png compressed rgb8', CompressedFormat('rgb8', 'png', False)),
        ('mono8; jpeg compressed ', CompressedFormat('mono8', 'jpeg', True)),
        ('16UC1; png compressed ', CompressedFormat('16UC1', 'png', True)),
        ('bgr8; jpeg compressed ', CompressedFormat('bgr8', 'jpeg', False)),
    ],
)
def test_parse_compressed_format(fmt: str, parsed: CompressedFormat) -> None:
    assert parse_compressed_format(fmt) == parsed


# ---- errors ---------------------------------------------------------------------------------------


def test_compressed_depth_is_refused_by_name() -> None:
    with pytest.raises(ConversionError, match=r"CompressedImage\.format: '16UC1; compressedDepth png'"):
        compressed_to_numpy(_message(b'\x00' * 16, '16UC1; compressedDepth png'))


@pytest.mark.parametrize(
    'payload',
    [
        b'garbage bytes that are no image',
        bytes(_encoded(_scene(), '.jpg'))[:400],
        bytes(_encoded(_scene(), '.jpg'))[:-2],
        bytes(_encoded(_scene(), '.png'))[:-12],
    ],
    ids=['garbage', 'jpeg-half', 'jpeg-no-eoi', 'png-truncated'],
)
def test_corrupt_payload(payload: bytes) -> None:
    with pytest.raises(
        ConversionError, match=rf'CompressedImage\.data: {len(payload)} bytes .* do not decode'
    ):
        compressed_to_numpy(_message(payload, 'jpeg'))


def test_empty_payload() -> None:
    with pytest.raises(ConversionError, match=r"CompressedImage\.data: empty payload \(format 'png'\)"):
        compressed_to_numpy(_message(b'', 'png'))


def test_sixteen_bit_colour_is_refused() -> None:
    bgr16 = _scene().astype(np.uint16) * 257
    with pytest.raises(ConversionError, match=r'CompressedImage\.data: decodes to uint16 colour'):
        compressed_to_numpy(_message(_encoded(bgr16, '.png'), 'bgr16; png compressed bgr16'))


def test_unknown_codec() -> None:
    with pytest.raises(ConversionError, match=r"fmt: 'webp' is not a supported codec"):
        numpy_to_compressed(_scene(), 'webp')


@pytest.mark.parametrize(
    ('encoding', 'codec'), [('32FC1', 'jpeg'), ('32FC1', 'png'), ('mono16', 'jpeg'), ('yuv422', 'png')]
)
def test_encoding_the_codec_cannot_hold(encoding: str, codec: str) -> None:
    with pytest.raises(ConversionError, match=rf"encoding: '{encoding}' cannot be compressed as {codec}"):
        numpy_to_compressed(np.zeros((4, 4), np.float32), codec, encoding=encoding)


def test_array_that_does_not_fit_the_encoding() -> None:
    with pytest.raises(ConversionError, match=r"array: shape \(4, 4\) does not fit 'bgr8'"):
        numpy_to_compressed(np.zeros((4, 4), np.uint8))
    with pytest.raises(ConversionError, match=r"array: dtype float32 does not fit 'bgr8'"):
        numpy_to_compressed(np.zeros((4, 4, 3), np.float32))


def test_empty_array() -> None:
    with pytest.raises(ConversionError, match=r'array: shape \(0, 4, 3\) is empty'):
        numpy_to_compressed(np.zeros((0, 4, 3), np.uint8))


@pytest.mark.parametrize('quality', [0, 101, True, 90.5, '90'])
def test_quality_out_of_range(quality: object) -> None:
    with pytest.raises(
        ConversionError, match=rf'quality: {quality!r} is not an integer in \[1, 100\]'.replace('.', r'\.')
    ):
        numpy_to_compressed(_scene(), 'jpeg', quality=quality)  # type: ignore[arg-type]


def test_png_level_out_of_range() -> None:
    with pytest.raises(ConversionError, match=r'png_level: 10 is not an integer in \[0, 9\]'):
        numpy_to_compressed(_scene(), 'png', png_level=10)
