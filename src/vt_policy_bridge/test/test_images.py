"""Policy images: RGB from any encoding, ROT180/FLIPUD, and openpi-client's exact letterbox."""

from __future__ import annotations

import numpy as np
import pytest
from openpi_client import image_tools

from vt_msgs_py.convert import numpy_to_compressed, numpy_to_image
from vt_msgs_py.errors import ConversionError
from vt_policy_bridge.images import apply_transform, message_to_rgb, preprocess, resize_with_pad


@pytest.mark.parametrize('shape', [(480, 640), (720, 1280), (224, 300), (500, 224), (100, 100), (1, 5)])
def test_resize_with_pad_matches_openpi_client_pixel_for_pixel(shape):
    rng = np.random.default_rng(shape[0] * 7 + shape[1])
    image = rng.integers(0, 256, size=(*shape, 3), dtype=np.uint8)
    ours = resize_with_pad(image, 224, 224)
    theirs = image_tools.resize_with_pad(image, 224, 224)
    assert ours.shape == theirs.shape == (224, 224, 3) and ours.dtype == np.uint8
    np.testing.assert_array_equal(ours, theirs)


def test_letterbox_pads_with_black_centred():
    image = np.full((480, 640, 3), 200, dtype=np.uint8)
    out = resize_with_pad(image, 224, 224)
    assert np.all(out[:27] == 0) and np.all(out[-27:] == 0) and np.all(out[30:190] == 200)


def test_already_sized_image_is_returned_as_is():
    image = np.zeros((224, 224, 3), dtype=np.uint8)
    assert resize_with_pad(image, 224, 224) is image


def test_transforms():
    image = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    np.testing.assert_array_equal(apply_transform(image, 'rot180'), np.rot90(image, 2))
    np.testing.assert_array_equal(apply_transform(image, 'flipud'), np.flipud(image))
    assert apply_transform(image, 'none') is image


@pytest.mark.parametrize('encoding', ['rgb8', 'bgr8', 'rgba8', 'bgra8'])
def test_colour_encodings_become_rgb(encoding):
    rgb = np.zeros((4, 5, 3), dtype=np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 10, 20, 30
    channels = {'rgb8': rgb, 'bgr8': rgb[..., ::-1]}
    if encoding in ('rgba8', 'bgra8'):
        base = rgb if encoding == 'rgba8' else rgb[..., ::-1]
        array = np.concatenate([base, np.full((4, 5, 1), 255, np.uint8)], axis=2)
    else:
        array = channels[encoding]
    out = message_to_rgb(numpy_to_image(np.ascontiguousarray(array), encoding))
    np.testing.assert_array_equal(out, rgb)


def test_mono_and_compressed():
    mono = np.arange(20, dtype=np.uint8).reshape(4, 5)
    np.testing.assert_array_equal(message_to_rgb(numpy_to_image(mono, 'mono8')), np.stack([mono] * 3, axis=2))
    bgr = np.zeros((8, 8, 3), dtype=np.uint8)
    bgr[..., 2] = 255  # red in BGR
    out = message_to_rgb(numpy_to_compressed(bgr, 'png'))
    assert out.shape == (8, 8, 3) and np.all(out[..., 0] == 255) and np.all(out[..., 2] == 0)


def test_depth_images_are_refused():
    with pytest.raises(ConversionError, match='32FC1'):
        message_to_rgb(numpy_to_image(np.zeros((4, 4), np.float32), '32FC1'))


def test_preprocess_rotates_before_resizing():
    image = np.zeros((480, 640, 3), dtype=np.uint8)
    image[:10] = 255  # a white band at the top
    out = preprocess(numpy_to_image(image, 'rgb8'), 224, 224, 'rot180')
    bright = np.flatnonzero(out.mean(axis=(1, 2)) > 100)
    assert bright.size and bright.min() > 112  # the band ended up at the bottom of the letterboxed content
    assert out[:28].max() == 0 and out[-28:].max() == 0  # padding untouched by the flip
