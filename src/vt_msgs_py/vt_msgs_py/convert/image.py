"""``sensor_msgs/Image`` <-> numpy, honouring ``step`` padding and ``is_bigendian``.

Reading is zero-copy whenever the data is little-endian (or single-byte): the array is a
strided view of the message's buffer, so a 640x480 frame costs microseconds at camera rate.
The view is always **read-only**, whether the buffer is writable (rosbags arrays,
``array.array``) or not (``bytes``), so code behaves the same on ROS and off it; draw on
``arr.copy()``. Big-endian multi-byte data is byte-swapped into a new native-endian array.

32FC1 follows REP 118 for depth images: NaN means "no reading", -Inf "too close" and +Inf
"too far", so non-finite values are legal and pass through unchanged by default. Callers for
which a non-finite pixel is a bug pass ``require_finite=True`` to get a :class:`ConversionError`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vt_msgs_py.convert._buffers import byte_array
from vt_msgs_py.convert.stamps import make_header
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class

# encoding -> (channels, native dtype); names exactly as sensor_msgs/image_encodings.hpp spells them.
IMAGE_ENCODINGS: dict[str, tuple[int, np.dtype]] = {
    'mono8': (1, np.dtype(np.uint8)),
    'mono16': (1, np.dtype(np.uint16)),
    '16UC1': (1, np.dtype(np.uint16)),
    '32FC1': (1, np.dtype(np.float32)),
    'rgb8': (3, np.dtype(np.uint8)),
    'bgr8': (3, np.dtype(np.uint8)),
    'rgba8': (4, np.dtype(np.uint8)),
    'bgra8': (4, np.dtype(np.uint8)),
}


def image_encoding_info(encoding: str, field: str = 'encoding') -> tuple[int, np.dtype]:
    """Return ``(channels, dtype)`` of a supported encoding (dtype in native byte order).

    :param encoding: a ``sensor_msgs/Image.encoding`` value such as ``'bgr8'`` (case-sensitive).
    :param field: the name used in the error text.
    :raises ConversionError: for an encoding this package does not convert.
    """
    try:
        return IMAGE_ENCODINGS[encoding]
    except (KeyError, TypeError):
        supported = ', '.join(IMAGE_ENCODINGS)
        raise ConversionError(f'{field}: {encoding!r} is not a supported encoding ({supported})') from None


def image_to_numpy(msg: Any, *, require_finite: bool = False) -> np.ndarray:
    """View an Image's pixels as an array: (H, W) for mono8/mono16/16UC1/32FC1, (H, W, C) otherwise.

    Channel order is the encoding's (``rgb8`` gives RGB). The result is read-only; it is a view of
    ``msg.data`` unless the data is big-endian, in which case it is a native-endian copy.

    :param msg: a ``sensor_msgs/Image`` (typestore dataclass or rclpy object; attributes only).
    :param require_finite: refuse NaN/Inf in 32FC1 images (by default they are legal, REP 118).
    :raises ConversionError: for an unsupported encoding, ``step`` shorter than a row, ``data``
        whose length is not ``height * step``, or (with ``require_finite``) non-finite pixels.
    """
    encoding = msg.encoding
    channels, dtype = image_encoding_info(encoding, 'Image.encoding')
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    pixel = channels * dtype.itemsize
    row = width * pixel
    if step < row:
        raise ConversionError(
            f'Image.step: {step} bytes is shorter than a row of width {width} x {pixel} bytes = {row} ({encoding})'
        )
    buf = byte_array(msg.data, 'Image.data')
    if buf.size != height * step:
        raise ConversionError(
            f'Image.data: {buf.size} bytes, expected height x step = {height} x {step} = {height * step} ({encoding})'
        )
    big = bool(msg.is_bigendian) and dtype.itemsize > 1
    wire = dtype.newbyteorder('>' if big else '<') if dtype.itemsize > 1 else dtype
    arr = np.ndarray(
        shape=(height, width, channels), dtype=wire, buffer=buf, strides=(step, pixel, dtype.itemsize)
    )
    if channels == 1:
        arr = arr[:, :, 0]
    if not arr.dtype.isnative:
        arr = arr.astype(dtype)
    arr.flags.writeable = False
    if require_finite and dtype.kind == 'f':
        _check_finite(arr, 'Image.data')
    return arr


def check_image_array(array: Any, encoding: str, field: str = 'array') -> np.ndarray:
    """Check that ``array`` holds pixels of ``encoding`` and return it as an ndarray.

    (H, W, 1) is accepted for single-channel encodings and returned as (H, W). The dtype must
    match the encoding's in kind and size (either byte order); nothing is cast silently.

    :raises ConversionError: naming the shape or dtype that does not fit the encoding.
    """
    channels, dtype = image_encoding_info(encoding)
    arr = np.asarray(array)
    if channels == 1 and arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if channels == 1 and arr.ndim != 2:
        raise ConversionError(f'{field}: shape {arr.shape} does not fit {encoding!r}, which needs (H, W)')
    if channels > 1 and (arr.ndim != 3 or arr.shape[2] != channels):
        raise ConversionError(
            f'{field}: shape {arr.shape} does not fit {encoding!r}, which needs (H, W, {channels})'
        )
    if arr.dtype.kind != dtype.kind or arr.dtype.itemsize != dtype.itemsize:
        raise ConversionError(f'{field}: dtype {arr.dtype} does not fit {encoding!r}, which needs {dtype}')
    return arr


def numpy_to_image(
    array: Any,
    encoding: str,
    stamp_ns: int = 0,
    frame_id: str = '',
    *,
    require_finite: bool = False,
) -> Any:
    """Build a ``sensor_msgs/msg/Image`` from pixels; the message owns a little-endian copy.

    The copy is deliberate: a node that reuses its drawing buffer must not change a message
    that is still queued for publication or recording.

    :param array: (H, W) or (H, W, C) pixels in the channel order ``encoding`` names.
    :param encoding: one of :data:`IMAGE_ENCODINGS`.
    :param stamp_ns: acquisition time, integer ns.
    :param frame_id: the camera's optical frame.
    :param require_finite: refuse NaN/Inf in a 32FC1 array (legal depth values by default).
    :return: an Image with ``step = width * bytes per pixel`` and ``is_bigendian = 0``.
    :raises ConversionError: for an unsupported encoding, a shape or dtype that does not fit it,
        or (with ``require_finite``) non-finite pixels.
    """
    arr = check_image_array(array, encoding)
    channels, dtype = IMAGE_ENCODINGS[encoding]
    if require_finite and dtype.kind == 'f':
        _check_finite(arr, 'array')
    height, width = int(arr.shape[0]), int(arr.shape[1])
    wire = np.array(arr, dtype=dtype.newbyteorder('<'), order='C', copy=True)
    return msg_class('sensor_msgs/msg/Image')(
        header=make_header(stamp_ns, frame_id),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=width * channels * dtype.itemsize,
        data=wire.reshape(-1).view(np.uint8),
    )


def _check_finite(arr: np.ndarray, field: str) -> None:
    """Raise naming how many pixels are non-finite and where the first one is."""
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ConversionError(
            f'{field}: {int(bad.sum())} non-finite pixel(s), first at (row, col) {first} = {arr[first]}'
        )
