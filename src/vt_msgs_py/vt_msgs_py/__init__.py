"""Visible Touch messages without ROS: definitions, types, numpy converters and MCAP I/O.

The errors and the typestore API are imported eagerly (they are small); the converters (which
load OpenCV for CompressedImage) and the bag reader/writer (which load mcap and zstd) are
imported the first time one of their names is used, so that ``import vt_msgs_py`` stays cheap
for a node that needs only a message class::

    from vt_msgs_py import msg_class, numpy_to_taxels, open_bag, VtError

Every name below is also importable from its home module (``vt_msgs_py.convert``,
``vt_msgs_py.bag``, ``vt_msgs_py.typestore``, ``vt_msgs_py.errors``), which is what the
workspace's own code does.
"""

from __future__ import annotations

import importlib
from typing import Any

from vt_msgs_py.errors import BagError, ConfigError, ConversionError, VtError
from vt_msgs_py.typestore import (
    TAXEL_ARRAY,
    deserialize,
    msg_class,
    new_message,
    register_service,
    serialize,
    taxel_array_definition,
    typestore,
)

# name -> home module, for the names loaded on first use (PEP 562)
_LAZY: dict[str, str] = {
    **dict.fromkeys(
        (
            'CameraIntrinsics', 'TaxelFrame', 'camera_info_to_intrinsics', 'compressed_to_numpy',
            'dict_to_joint_state', 'image_to_numpy', 'intrinsics_to_camera_info', 'joint_state_to_dict',
            'load_camera_yaml', 'make_header', 'ns_to_stamp', 'numpy_to_compressed', 'numpy_to_image',
            'numpy_to_taxels', 'stamp_to_ns', 'taxels_to_numpy',
        ),
        'vt_msgs_py.convert',
    ),
    **dict.fromkeys(
        ('BagMessage', 'BagTruncatedWarning', 'BagWriter', 'bag_info', 'bag_topics', 'open_bag'),
        'vt_msgs_py.bag',
    ),
    'shared_data': 'vt_msgs_py.testing',
}

__all__ = [
    'TAXEL_ARRAY',
    'BagError',
    'ConfigError',
    'ConversionError',
    'VtError',
    'deserialize',
    'msg_class',
    'new_message',
    'register_service',
    'serialize',
    'taxel_array_definition',
    'typestore',
    *sorted(_LAZY),
]


def __getattr__(name: str) -> Any:
    """Import a converter or bag name from its home module on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
