"""``sensor_msgs/CompressedImage`` (jpeg, png) <-> numpy, with image_transport's ``format`` rules.

Jazzy's compressed_image_transport writes ``format`` as ``'<ORIG_PIXFMT>; <codec> compressed
[<COMPRESSED_PIXFMT>]'``, e.g. ``'bgr8; jpeg compressed bgr8'`` for colour and ``'mono8; png
compressed '`` for mono; other publishers write a bare ``'jpeg'`` or ``'png'``. We write the
first form (it tells subscribers the original encoding) and read both. Reading follows the
plugin's subscriber: a colour payload whose format lacks ``'compressed bgr'`` after the ``;``
holds RGB-ordered channels, and a bare format means a BGR (or mono) payload.

Decoding always returns OpenCV's layout: (H, W, 3) BGR uint8 for colour (alpha dropped) and
(H, W) for mono (uint8, or uint16 for a 16-bit png). To publish back in the input's original
encoding, read it with :func:`parse_compressed_format`, convert the BGR array to that channel
order and pass it as ``encoding``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import cv2
import numpy as np

from vt_msgs_py.convert._buffers import byte_array
from vt_msgs_py.convert.image import check_image_array
from vt_msgs_py.convert.stamps import make_header
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class

# sensor_msgs::image_encodings::isColor
_COLOUR = frozenset({'rgb8', 'bgr8', 'rgba8', 'bgra8', 'rgb16', 'bgr16', 'rgba16', 'bgra16'})
# encoding -> conversion of an array in that encoding to the BGR payload (None: encode as is)
_TO_BGR: dict[str, int | None] = {
    'bgr8': None,
    'rgb8': cv2.COLOR_RGB2BGR,
    'bgra8': cv2.COLOR_BGRA2BGR,
    'rgba8': cv2.COLOR_RGBA2BGR,
    'mono8': None,
}
_ENCODABLE = {'jpeg': frozenset(_TO_BGR), 'png': frozenset(_TO_BGR) | {'mono16', '16UC1'}}
_EXTENSION = {'jpeg': '.jpg', 'png': '.png'}


class CompressedFormat(NamedTuple):
    """What a ``CompressedImage.format`` string says about its payload."""

    # ORIG_PIXFMT: the encoding of the raw image before compression; None for a bare 'jpeg'/'png'
    source_encoding: str | None
    # 'jpeg' or 'png'; None when the string names neither (the payload is then sniffed)
    codec: str | None
    # True when the payload's colour channels are BGR-ordered (always True for mono)
    payload_bgr: bool


def parse_compressed_format(fmt: str) -> CompressedFormat:
    """Interpret a ``format`` field the way Jazzy's compressed_image_transport subscriber does.

    :param fmt: e.g. ``'jpeg'``, ``'png'``, ``'rgb8; jpeg compressed bgr8'``.
    :raises ConversionError: for compressed_depth_image_transport's ``compressedDepth`` format,
        whose payload carries a depth-quantization header this module does not decode.
    """
    text = str(fmt).strip()
    head, sep, tail = text.partition(';')
    described = (tail if sep else text).lower()
    if 'compresseddepth' in described:
        raise ConversionError(
            f'CompressedImage.format: {fmt!r} is compressed_depth_image_transport output, which is not supported'
        )
    codec = 'png' if 'png' in described else 'jpeg' if ('jpeg' in described or 'jpg' in described) else None
    if not sep:
        return CompressedFormat(None, codec, True)
    source = head.strip()
    payload_bgr = source not in _COLOUR or 'compressed bgr' in described
    return CompressedFormat(source, codec, payload_bgr)


def compressed_to_numpy(msg: Any) -> np.ndarray:
    """Decode a CompressedImage: (H, W, 3) BGR uint8 for colour, (H, W) for mono.

    :param msg: a ``sensor_msgs/CompressedImage`` (typestore dataclass or rclpy object).
    :return: a new, writable array (decoding always allocates).
    :raises ConversionError: for an empty or corrupt payload, a compressedDepth format, or a
        16-bit colour image (no supported Image encoding holds it).
    """
    fmt = parse_compressed_format(msg.format)
    buf = byte_array(msg.data, 'CompressedImage.data')
    if buf.size == 0:
        raise ConversionError(f'CompressedImage.data: empty payload (format {msg.format!r})')
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        head = buf[:8].tobytes().hex(' ')
        raise ConversionError(
            f'CompressedImage.data: {buf.size} bytes (starting {head}) do not decode as an image'
            f' (format {msg.format!r}); the payload is corrupt or truncated'
        )
    if img.ndim == 2:
        return img
    if img.dtype != np.uint8:
        raise ConversionError(
            f'CompressedImage.data: decodes to {img.dtype} colour (format {msg.format!r}); only 8-bit colour is supported'
        )
    channels = img.shape[2]
    if channels == 1:
        return img[:, :, 0]
    if channels == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    if not fmt.payload_bgr:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    return img


def numpy_to_compressed(
    array: Any,
    fmt: str = 'jpeg',
    stamp_ns: int = 0,
    frame_id: str = '',
    encoding: str = 'bgr8',
    quality: int = 90,
    *,
    png_level: int = 3,
) -> Any:
    """Compress pixels into a ``sensor_msgs/msg/CompressedImage`` as compressed_image_transport would.

    Colour is stored as a BGR payload (alpha dropped, as the plugin does), and ``format`` becomes
    ``f'{encoding}; {fmt} compressed bgr8'`` (colour) or ``f'{encoding}; {fmt} compressed '`` (mono).

    :param array: pixels in the channel order ``encoding`` names, (H, W) or (H, W, C).
    :param fmt: ``'jpeg'`` (alias ``'jpg'``) or ``'png'``.
    :param stamp_ns: acquisition time, integer ns.
    :param frame_id: the camera's optical frame.
    :param encoding: the array's encoding: mono8, rgb8, bgr8, rgba8, bgra8; png also mono16/16UC1.
    :param quality: JPEG quality, 1..100 (ignored for png, which is lossless).
    :param png_level: zlib level for png, 0..9 (3 is a fraction of the plugin's level-9 cost).
    :raises ConversionError: for an unknown codec, an encoding the codec cannot hold, an array
        that does not fit ``encoding``, an out-of-range ``quality``/``png_level``, or an empty image.
    """
    codec = {'jpg': 'jpeg'}.get(str(fmt).lower(), str(fmt).lower())
    if codec not in _ENCODABLE:
        raise ConversionError(f"fmt: {fmt!r} is not a supported codec ('jpeg' or 'png')")
    if encoding not in _ENCODABLE[codec]:
        allowed = ', '.join(sorted(_ENCODABLE[codec]))
        raise ConversionError(
            f'encoding: {encoding!r} cannot be compressed as {codec} (supported: {allowed})'
        )
    arr = check_image_array(array, encoding)
    if arr.size == 0:
        raise ConversionError(f'array: shape {arr.shape} is empty; an empty image cannot be compressed')
    if codec == 'jpeg':
        _check_range('quality', quality, 1, 100)
        params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)]
    else:
        _check_range('png_level', png_level, 0, 9)
        params = [cv2.IMWRITE_PNG_COMPRESSION, int(png_level)]
    pixels = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder('='))
    conversion = _TO_BGR.get(encoding)
    if conversion is not None:
        pixels = cv2.cvtColor(pixels, conversion)
    ok, encoded = cv2.imencode(_EXTENSION[codec], pixels, params)
    if not ok:
        raise ConversionError(f'array: OpenCV could not encode shape {arr.shape} {arr.dtype} as {codec}')
    suffix = 'bgr8' if encoding in _COLOUR else ''
    return msg_class('sensor_msgs/msg/CompressedImage')(
        header=make_header(stamp_ns, frame_id),
        format=f'{encoding}; {codec} compressed {suffix}',
        data=np.asarray(encoded, dtype=np.uint8).reshape(-1),
    )


def _check_range(field: str, value: Any, low: int, high: int) -> None:
    """Refuse a non-integer or out-of-range codec parameter, naming it."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not low <= value <= high:
        raise ConversionError(f'{field}: {value!r} is not an integer in [{low}, {high}]')
