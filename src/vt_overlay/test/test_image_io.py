"""Frames in and out: the input's kind, encoding and header come back; the raw-CDR fast path."""

from __future__ import annotations

import numpy as np
import pytest

from vt_msgs_py.convert import compressed_to_numpy, image_to_numpy, numpy_to_compressed, numpy_to_image
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import deserialize, serialize
from vt_overlay.image_io import RawImageCdr, decode_frame, encode_frame


@pytest.mark.parametrize(('encoding', 'shape', 'dtype'), [
    ('rgb8', (6, 5, 3), np.uint8), ('mono16', (4, 3), np.uint16), ('bgra8', (2, 7, 4), np.uint8), ('mono8', (3, 3), np.uint8),
])
def test_raw_cdr_layout_matches_the_serializer(encoding: str, shape, dtype) -> None:
    for frame_id in ('', 'a', 'abc', 'camera_optical'):
        pixels = (np.arange(np.prod(shape)) % 250).astype(dtype).reshape(shape)
        data = serialize(numpy_to_image(pixels, encoding, 1_735_689_600_123_456_789, frame_id))
        layout = RawImageCdr.parse(data)
        assert (layout.stamp_ns, layout.frame_id, layout.encoding) == (1_735_689_600_123_456_789, frame_id, encoding)
        buffer = bytearray(data)
        view = layout.pixels(buffer)
        assert (view == pixels).all()
        view[...] = 7
        assert (image_to_numpy(deserialize(bytes(buffer), 'sensor_msgs/msg/Image')) == 7).all()


def test_raw_cdr_rejects_truncation_and_skips_undrawable() -> None:
    data = serialize(numpy_to_image(np.zeros((4, 4, 3), np.uint8), 'rgb8'))
    with pytest.raises(ConversionError, match='Image CDR'):
        RawImageCdr.parse(data[:-5])
    depth = serialize(numpy_to_image(np.zeros((4, 4), np.float32), '32FC1'))
    assert RawImageCdr.parse(depth) is None


def test_image_round_trip_keeps_encoding_and_header() -> None:
    pixels = np.random.default_rng(0).integers(0, 255, (8, 9, 3), dtype=np.uint8)
    msg = numpy_to_image(pixels, 'bgr8', 42, 'cam')
    frame = decode_frame(msg, compressed=False)
    assert frame.encoding == 'bgr8' and frame.pixels.flags.writeable and frame.drawable
    frame.pixels[0, 0] = 1
    assert (image_to_numpy(msg)[0, 0] == pixels[0, 0]).all()  # the input is not changed
    out = encode_frame(frame)
    assert (out.encoding, out.width, out.height, out.header.stamp.nanosec, out.header.frame_id) == ('bgr8', 9, 8, 42, 'cam')


def test_compressed_round_trip_keeps_codec_and_source_encoding() -> None:
    rgb = np.zeros((16, 16, 3), np.uint8)
    rgb[..., 0] = 200  # red in RGB
    msg = numpy_to_compressed(rgb, 'png', 5, 'wrist', encoding='rgb8')
    frame = decode_frame(msg, compressed=True)
    assert frame.encoding == 'bgr8' and frame.codec == 'png' and frame.source_encoding == 'rgb8'
    out = encode_frame(frame)
    assert out.format == msg.format == 'rgb8; png compressed bgr8'
    assert (compressed_to_numpy(out)[..., 2] == 200).all()  # still red after the round trip


def test_raw_cdr_refuses_what_the_other_cdr_readers_refuse() -> None:
    """A nanosecond field of 1e9 or more, a string without its NUL or of length 0: refused with the
    byte offset, as the JointState and TaxelArray readers do (fast_cdr), not read as a frame."""
    data = serialize(numpy_to_image(np.zeros((2, 2, 3), np.uint8), 'rgb8', 5, 'cam'))
    with pytest.raises(ConversionError, match=r'Image CDR: header.stamp.nanosec 1000000000 is outside \[0, 999999999\] at byte 8'):
        RawImageCdr.parse(data[:8] + (10**9).to_bytes(4, 'little') + data[12:])
    # frame_id 'cam': length 4 at byte 12, then b'cam\0'; replace the NUL
    assert data[12:20] == b'\x04\x00\x00\x00cam\x00'
    with pytest.raises(ConversionError, match=r'Image CDR: header.frame_id: string of length 4 does not end in NUL at byte 16'):
        RawImageCdr.parse(data[:19] + b'x' + data[20:])
    with pytest.raises(ConversionError, match=r'Image CDR: header.frame_id: bad string length 0 at byte 12'):
        RawImageCdr.parse(data[:12] + b'\x00\x00\x00\x00' + data[16:])
    # the encoding 'rgb8' (length 5) follows height and width at byte 20
    assert data[28:37] == b'\x05\x00\x00\x00rgb8\x00'
    with pytest.raises(ConversionError, match=r'Image CDR: encoding: string of length 5 does not end in NUL at byte 32'):
        RawImageCdr.parse(data[:36] + b'!' + data[37:])


def test_raw_cdr_takes_up_to_three_bytes_of_padding_as_the_deserializer_does() -> None:
    """Some DDS implementations pad a serialized message to 4 bytes: an odd-sized mono8 frame then
    ends in 1-3 more bytes, which rosbags accepts; 4 are a size mismatch for both. A first header
    byte other than 0 is an encapsulation rosbags refuses: left to it."""
    data = serialize(numpy_to_image(np.arange(9, dtype=np.uint8).reshape(3, 3), 'mono8', 5, 'cam'))
    for padding in (1, 3):
        layout = RawImageCdr.parse(data + bytes(padding))
        assert (layout.pixels(data + bytes(padding)) == np.arange(9).reshape(3, 3)).all()
        deserialize(data + bytes(padding), 'sensor_msgs/msg/Image')
    with pytest.raises(ConversionError, match=rf'Image CDR: {len(data) + 4} bytes, but the 9 bytes of data from offset \d+ end at byte {len(data)}'):
        RawImageCdr.parse(data + bytes(4))
    assert RawImageCdr.parse(b'\x01' + data[1:]) is None
