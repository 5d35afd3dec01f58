"""Converters between messages and numpy, usable on ROS (rclpy objects) and off it (typestore dataclasses).

Every ``*_to_numpy``/``*_to_dict``/``*_to_intrinsics`` reader accesses messages by attribute
only, so a node has one code path on ROS and in replay; every builder returns a typestore
dataclass, which the rclpy adapter converts at the ROS boundary. All failures are
:class:`~vt_msgs_py.errors.ConversionError` (``ConfigError`` for calibration files) naming the
field and the offending value.
"""

from vt_msgs_py.convert.camera_info import (
    DISTORTION_MODELS,
    CameraIntrinsics,
    camera_info_to_intrinsics,
    intrinsics_to_camera_info,
)
from vt_msgs_py.convert.camera_yaml import load_camera_yaml
from vt_msgs_py.convert.compressed import (
    CompressedFormat,
    compressed_to_numpy,
    numpy_to_compressed,
    parse_compressed_format,
)
from vt_msgs_py.convert.image import IMAGE_ENCODINGS, image_encoding_info, image_to_numpy, numpy_to_image
from vt_msgs_py.convert.joint_state import dict_to_joint_state, joint_state_to_dict
from vt_msgs_py.convert.stamps import make_header, ns_to_stamp, stamp_to_ns
from vt_msgs_py.convert.taxels import (
    NORMALIZED_TOLERANCE,
    TaxelFrame,
    checked_taxel_frame,
    numpy_to_taxels,
    taxels_to_numpy,
)

__all__ = [
    'DISTORTION_MODELS',
    'IMAGE_ENCODINGS',
    'NORMALIZED_TOLERANCE',
    'CameraIntrinsics',
    'CompressedFormat',
    'TaxelFrame',
    'checked_taxel_frame',
    'camera_info_to_intrinsics',
    'compressed_to_numpy',
    'dict_to_joint_state',
    'image_encoding_info',
    'image_to_numpy',
    'intrinsics_to_camera_info',
    'joint_state_to_dict',
    'load_camera_yaml',
    'make_header',
    'ns_to_stamp',
    'numpy_to_compressed',
    'numpy_to_image',
    'numpy_to_taxels',
    'parse_compressed_format',
    'stamp_to_ns',
    'taxels_to_numpy',
]
