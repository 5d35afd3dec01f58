"""Camera messages in and out of the overlay: pixels to draw on, and a message of the input's kind back.

``sensor_msgs/Image`` comes out with the input's encoding, size and header; ``CompressedImage``
with the input's codec and original pixel format (``'rgb8; jpeg compressed bgr8'`` stays that).
The replay tool also has a zero-deserialization path for raw Images: the overlay message is the
input's CDR bytes with only the pixel payload changed, so a 640x480 frame costs one memcpy
besides the drawing (:class:`RawImageCdr`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import cv2
import numpy as np

from vt_msgs_py.convert import (
    IMAGE_ENCODINGS,
    compressed_to_numpy,
    image_to_numpy,
    make_header,
    numpy_to_compressed,
    parse_compressed_format,
    stamp_to_ns,
)
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.typestore import msg_class
from vt_overlay.canvas import DRAWABLE
from vt_overlay.cdr_reader import MAX_PADDING, CdrReader

# decoded compressed payloads are BGR (or mono); these are re-encoded in their source encoding
_FROM_BGR = {'rgb8': cv2.COLOR_BGR2RGB, 'rgba8': cv2.COLOR_BGR2RGBA, 'bgra8': cv2.COLOR_BGR2BGRA}


@dataclasses.dataclass
class Frame:
    """One camera frame being drawn on.

    :ivar pixels: writable (H, W[, C]) array in ``encoding`` (a copy: the input is never changed).
    :ivar encoding: the encoding of ``pixels`` (for a compressed input: ``bgr8`` or ``mono8``/``mono16``).
    :ivar stamp_ns: the header stamp, integer ns.
    """

    pixels: np.ndarray
    encoding: str
    stamp_ns: int
    frame_id: str
    compressed: bool
    codec: str = 'jpeg'
    source_encoding: str | None = None

    @property
    def drawable(self) -> bool:
        return self.encoding in DRAWABLE


def decode_frame(msg: Any, compressed: bool) -> Frame:
    """Pixels to draw on from an Image or CompressedImage (read by attribute only).

    :raises ConversionError: bad encoding, size or payload.
    """
    stamp, frame_id = stamp_to_ns(msg.header.stamp), str(msg.header.frame_id)
    if not compressed:
        view = image_to_numpy(msg)
        return Frame(np.array(view, order='C'), str(msg.encoding), stamp, frame_id, False)
    fmt = parse_compressed_format(msg.format)
    pixels = compressed_to_numpy(msg)
    encoding = 'bgr8' if pixels.ndim == 3 else ('mono16' if pixels.dtype == np.uint16 else 'mono8')
    return Frame(pixels, encoding, stamp, frame_id, True, fmt.codec or 'jpeg', fmt.source_encoding)


def encode_frame(frame: Frame, jpeg_quality: int = 95) -> Any:
    """The output message for a drawn frame: the input's kind, encoding, size and header."""
    if not frame.compressed:
        return image_message(frame.pixels, frame.encoding, frame.stamp_ns, frame.frame_id)
    pixels, encoding = frame.pixels, frame.encoding
    if encoding == 'bgr8' and frame.source_encoding in _FROM_BGR:
        encoding = str(frame.source_encoding)
        pixels = cv2.cvtColor(pixels, _FROM_BGR[encoding])
    if encoding == 'mono16' and frame.codec == 'png':
        encoding = frame.source_encoding if frame.source_encoding in ('mono16', '16UC1') else 'mono16'
    return numpy_to_compressed(pixels, frame.codec, frame.stamp_ns, frame.frame_id, encoding, jpeg_quality)


def image_message(pixels: np.ndarray, encoding: str, stamp_ns: int, frame_id: str) -> Any:
    """An Image owning ``pixels`` (no second copy: the caller hands the buffer over)."""
    channels, dtype = IMAGE_ENCODINGS[encoding]
    height, width = int(pixels.shape[0]), int(pixels.shape[1])
    if pixels.dtype.byteorder == '>':
        pixels = pixels.astype(dtype.newbyteorder('<'))
    data = np.ascontiguousarray(pixels).reshape(-1).view(np.uint8)
    return msg_class('sensor_msgs/msg/Image')(
        header=make_header(stamp_ns, frame_id),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=0,
        step=width * channels * dtype.itemsize,
        data=data,
    )


@dataclasses.dataclass(frozen=True)
class RawImageCdr:
    """Where the pixels sit in a little-endian CDR ``sensor_msgs/Image`` (as rosbag2 stores it)."""

    stamp_ns: int
    frame_id: str
    height: int
    width: int
    encoding: str
    step: int
    offset: int  # byte offset of the first pixel

    @classmethod
    def parse(cls, data: bytes | bytearray | memoryview) -> RawImageCdr | None:
        """The layout, or ``None`` when the bytes are not a plain little-endian Image we can draw on.

        :raises ConversionError: the bytes are truncated or inconsistent (a string without its
            NUL, a nanosecond field of 1e9 or more: what the other CDR readers refuse too).
        """
        if len(data) < 4:
            raise ConversionError(f'Image CDR: truncated: {len(data)} bytes')
        if data[0] != 0 or data[1] != 1:  # encapsulation kind: 0x0001 is CDR little-endian
            return None
        r = CdrReader(data, 'Image')
        stamp_ns = r.stamp()
        frame_id = r.string('header.frame_id')
        height, width = r.u32(), r.u32()
        encoding = r.string('encoding')
        bigendian = r.u8()
        step, size = r.u32(), r.u32()
        off = r.off
        if size != height * step:
            raise ConversionError(
                f'Image CDR: data is {size} bytes at offset {off} of {len(data)}, expected height x step = {height * step}'
            )
        if not 0 <= len(data) - (off + size) <= MAX_PADDING:
            raise ConversionError(
                f'Image CDR: {len(data)} bytes, but the {size} bytes of data from offset {off} end at byte {off + size}'
            )
        if bigendian or encoding not in DRAWABLE:
            return None
        channels, dtype = IMAGE_ENCODINGS[encoding]
        if step < width * channels * dtype.itemsize:
            raise ConversionError(f'Image CDR: step {step} is shorter than a row of {width} pixels ({encoding})')
        return cls(stamp_ns, frame_id, height, width, encoding, step, off)

    def pixels(self, buffer: bytes | bytearray) -> np.ndarray:
        """A (H, W[, C]) view of the pixels inside ``buffer``: writable in a bytearray copy of the
        message bytes, read-only in the recorded bytes themselves."""
        channels, dtype = IMAGE_ENCODINGS[self.encoding]
        arr = np.ndarray(
            shape=(self.height, self.width, channels),
            dtype=dtype.newbyteorder('<'),
            buffer=buffer,
            offset=self.offset,
            strides=(self.step, channels * dtype.itemsize, dtype.itemsize),
        )
        return arr[:, :, 0] if channels == 1 else arr

