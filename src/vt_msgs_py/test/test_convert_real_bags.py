"""The converters on messages recorded by other tools: real CDR bytes from third-party rosbag2 MCAP files.

The files are read in place from the shared data folder (never copied into the repo); the raw
message bytes come straight from the mcap library, so no code of ours sits between the file
and the converters except the typestore's CDR decoder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from vt_msgs_py.convert import (
    camera_info_to_intrinsics,
    compressed_to_numpy,
    dict_to_joint_state,
    image_to_numpy,
    intrinsics_to_camera_info,
    joint_state_to_dict,
    numpy_to_compressed,
    numpy_to_image,
    stamp_to_ns,
)
from vt_msgs_py.errors import ConversionError
from vt_msgs_py.testing import shared_data
from vt_msgs_py.typestore import deserialize

DATA = shared_data('mcap')
RERUN = DATA / 'rerun_rosbag2_humble_sensor_msgs' / 'rosbag2_2025_09_10-13_03_56_0.mcap'
ROSBAGS_RS = DATA / 'rosbags_rs_test_bag_mcap' / 'test_bag_mcap.mcap'



def _messages(path: Path, topic: str) -> list:
    with path.open('rb') as stream:
        return [deserialize(m.data, s.name) for s, _, m in make_reader(stream).iter_messages(topics=[topic])]


def test_humble_rgb8_image() -> None:
    (msg,) = _messages(RERUN, '/image')
    pixels = image_to_numpy(msg)
    assert pixels.shape == (480, 640, 3)
    assert pixels.dtype == np.uint8
    assert np.shares_memory(pixels, msg.data)
    again = numpy_to_image(pixels, 'rgb8', stamp_to_ns(msg.header.stamp), msg.header.frame_id)
    assert (again.step, again.height, again.width) == (msg.step, msg.height, msg.width)
    assert bytes(again.data) == bytes(msg.data)


def test_humble_jpeg_compressed_image() -> None:
    (msg,) = _messages(RERUN, '/compressed_image')
    assert msg.format == 'jpeg'
    bgr = compressed_to_numpy(msg)
    assert bgr.shape == (480, 640, 3)
    assert bgr.dtype == np.uint8
    assert np.array_equal(compressed_to_numpy(numpy_to_compressed(bgr, 'png')), bgr)


def test_humble_camera_info() -> None:
    (msg,) = _messages(RERUN, '/camera_info')
    intr = camera_info_to_intrinsics(msg)
    assert (intr.width, intr.height, intr.distortion_model, intr.frame_id) == (
        640,
        480,
        'plumb_bob',
        'base_link',
    )
    assert (intr.fx, intr.fy, intr.cx, intr.cy) == (500.0, 500.0, 320.0, 240.0)
    assert camera_info_to_intrinsics(intrinsics_to_camera_info(intr)) == intr


def test_humble_joint_states() -> None:
    messages = _messages(RERUN, '/joint_state')
    assert len(messages) == 15
    for msg in messages:
        positions = joint_state_to_dict(msg)
        assert list(positions) == ['shoulder_joint', 'elbow_joint', 'wrist_joint', 'gripper_joint']
        assert np.array_equal(np.asarray(msg.position), list(positions.values()))
        assert joint_state_to_dict(dict_to_joint_state(positions)) == positions


def test_rosbags_camera_info_with_distortion_and_joint_state() -> None:
    for msg in _messages(ROSBAGS_RS, '/test/sensor_msgs/camera_info'):
        intr = camera_info_to_intrinsics(msg)
        assert intr.D.tolist() == [0.1, -0.2, 0.001, 0.002, 0.0]
        assert (intr.fx, intr.cx) == (525.0, 320.0)
    for msg in _messages(ROSBAGS_RS, '/test/sensor_msgs/joint_state'):
        assert joint_state_to_dict(msg) == {'joint1': 0.1, 'joint2': 0.2, 'joint3': 0.3}


def test_malformed_recorded_image_is_refused() -> None:
    # header says 640x480 rgb8, step 1920, but only 30 bytes were recorded
    for msg in _messages(ROSBAGS_RS, '/test/sensor_msgs/image'):
        with pytest.raises(
            ConversionError, match=r'Image\.data: 30 bytes, expected height x step = 480 x 1920'
        ):
            image_to_numpy(msg)


def test_malformed_recorded_jpeg_is_refused() -> None:
    # a 10-byte 'jpeg' that starts like one (ffd8ffe0) but is not decodable
    for msg in _messages(ROSBAGS_RS, '/test/sensor_msgs/compressed_image'):
        with pytest.raises(ConversionError, match=r'CompressedImage\.data: 10 bytes \(starting ff d8 ff e0'):
            compressed_to_numpy(msg)
