"""Image preprocessing for the policy: message -> RGB uint8 -> optional flip -> openpi letterbox.

openpi's examples resize on the robot side with ``openpi_client.image_tools.resize_with_pad``
(a PIL port of ``tf.image.resize_with_pad``: scale to fit, bilinear, centre on a black canvas)
to cut network traffic; :func:`resize_with_pad` reproduces it exactly (a test compares pixels
with openpi-client's own function), so the robot PC needs Pillow but not openpi-client.
ROT180 (LIBERO training data) and FLIPUD (the Stanford checkpoint's convention) are applied to
the full-resolution frame before resizing, as openpi's LIBERO example does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from PIL import Image

from vt_msgs_py.convert import compressed_to_numpy, image_to_numpy
from vt_msgs_py.errors import ConversionError


def message_to_rgb(msg: Any) -> np.ndarray:
    """An ``Image`` or ``CompressedImage`` as (H, W, 3) RGB uint8 (mono is replicated).

    :raises ConversionError: for encodings without an 8-bit colour meaning (depth, 16-bit).
    """
    if hasattr(msg, 'format'):  # CompressedImage: OpenCV layout (BGR or mono)
        array = compressed_to_numpy(msg)
        if array.ndim == 2:
            if array.dtype != np.uint8:
                raise ConversionError(f'CompressedImage: {array.dtype} mono is not an 8-bit image')
            return np.repeat(array[:, :, None], 3, axis=2)
        return np.ascontiguousarray(array[:, :, ::-1])
    encoding = msg.encoding
    array = image_to_numpy(msg)
    if encoding == 'rgb8':
        return np.ascontiguousarray(array)
    if encoding == 'bgr8':
        return np.ascontiguousarray(array[:, :, ::-1])
    if encoding == 'rgba8':
        return np.ascontiguousarray(array[:, :, :3])
    if encoding == 'bgra8':
        return np.ascontiguousarray(array[:, :, 2::-1])
    if encoding == 'mono8':
        return np.repeat(array[:, :, None], 3, axis=2)
    raise ConversionError(f'Image.encoding: {encoding!r} cannot feed a policy image (rgb8/bgr8/rgba8/bgra8/mono8)')


def apply_transform(image: np.ndarray, transform: str) -> np.ndarray:
    """``'none'``, ``'rot180'`` (both axes reversed) or ``'flipud'`` (rows reversed)."""
    if transform == 'none':
        return image
    if transform == 'rot180':
        return np.ascontiguousarray(image[::-1, ::-1])
    if transform == 'flipud':
        return np.ascontiguousarray(image[::-1])
    raise ValueError(f'unknown image transform {transform!r}')


def resize_with_pad(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Letterbox one (H, W, 3) uint8 image to (height, width, 3) exactly as openpi-client does.

    Scale by ``1 / max(W / width, H / height)`` with PIL bilinear resampling (sizes truncated
    to int), paste at the integer-truncated centre offsets onto zeros. Already-sized images are
    returned unchanged (the same object), as openpi's function returns them.
    """
    if image.shape[0] == height and image.shape[1] == width:
        return image
    pil = Image.fromarray(image)
    cur_width, cur_height = pil.size
    ratio = max(cur_width / width, cur_height / height)
    new_height, new_width = int(cur_height / ratio), int(cur_width / ratio)
    resized = pil.resize((new_width, new_height), resample=Image.BILINEAR)
    canvas = Image.new(resized.mode, (width, height), 0)
    canvas.paste(resized, (max(0, int((width - new_width) / 2)), max(0, int((height - new_height) / 2))))
    return np.asarray(canvas)


def preprocess(msg: Any, height: int, width: int, transform: str = 'none') -> np.ndarray:
    """Message -> (height, width, 3) RGB uint8, the form openpi's examples send."""
    return resize_with_pad(apply_transform(message_to_rgb(msg), transform), height, width)
