"""Byte buffers of received messages, whichever side of the ROS boundary they come from.

A rosbags dataclass holds ``uint8[]`` as a numpy array, rclpy holds it as ``array.array('B')``
and hand-built messages often use ``bytes``. :func:`byte_array` turns all three into a flat
uint8 numpy view without copying, and refuses buffers whose items are not bytes (an int64
array would otherwise be read as eight bytes per pixel).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vt_msgs_py.errors import ConversionError


def byte_array(data: Any, field: str) -> np.ndarray:
    """Return ``data`` as a 1-D uint8 array: a view when the buffer is contiguous, else a copy.

    :param data: ``bytes``, ``bytearray``, ``memoryview``, ``array.array('B')`` or a uint8 ndarray.
    :param field: the message field, for the error text (e.g. ``'Image.data'``).
    :raises ConversionError: when ``data`` is not a buffer of single bytes.
    """
    if isinstance(data, np.ndarray):
        if data.dtype != np.uint8:
            raise ConversionError(f'{field}: array of dtype {data.dtype}, expected uint8 bytes')
        return np.ascontiguousarray(data).reshape(-1)
    try:
        view = memoryview(data)
    except TypeError:
        raise ConversionError(f'{field}: {type(data).__name__} is not a byte buffer') from None
    if view.itemsize != 1:
        raise ConversionError(f'{field}: buffer items are {view.itemsize} bytes wide, expected single bytes')
    return np.frombuffer(view if view.c_contiguous else view.tobytes(), dtype=np.uint8)
