"""Calibration files in camera_calibration_parsers' YAML layout -> :class:`CameraIntrinsics`.

This is the file ``camera_info_manager`` loads and the ROS ``cameracalibrator`` writes
(``image_width``, ``image_height``, ``camera_name``, ``camera_matrix``, ``distortion_model``,
``distortion_coefficients``, ``rectification_matrix``, ``projection_matrix``; each matrix as
``{rows, cols, data}``). A rig file may point at one instead of a ``camera_info`` topic.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from vt_msgs_py.convert.camera_info import CameraIntrinsics, intrinsics_problem
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml_mapping

_YAML_FIELDS = {
    'width': 'image_width',
    'height': 'image_height',
    'K': 'camera_matrix.data',
    'D': 'distortion_coefficients.data',
    'distortion_model': 'distortion_model',
}


def load_camera_yaml(path: str | os.PathLike[str], *, frame_id: str = '') -> CameraIntrinsics:
    """Load a calibration YAML file into intrinsics.

    The format has no frame id, hence the keyword. Like camera_calibration_parsers, a missing
    ``distortion_model`` means ``plumb_bob`` and a missing ``distortion_coefficients`` means no
    distortion. ``rectification_matrix`` and ``projection_matrix`` are not needed for a
    monocular raw-image model and are ignored.

    :param path: the ``.yaml`` file.
    :param frame_id: the camera's optical frame, stored in the result.
    :raises ConfigError: naming the file and the key (``camera_matrix.data``, ...) at fault.
    """
    source = str(path)
    doc = load_yaml_mapping(path, 'calibration keys (image_width, image_height, camera_matrix, ...)')
    for key in ('image_width', 'image_height', 'camera_matrix'):
        if key not in doc:
            raise ConfigError(source, key, 'missing (required by the camera_calibration_parsers layout)')
    k = _matrix(source, doc, 'camera_matrix', (3, 3))
    model = doc.get('distortion_model', 'plumb_bob')
    d = (
        _matrix(source, doc, 'distortion_coefficients', None)
        if 'distortion_coefficients' in doc
        else np.zeros(0)
    )
    problem = intrinsics_problem(doc['image_width'], doc['image_height'], k, d.reshape(-1), model)
    if problem is not None:
        attr, text = problem
        raise ConfigError(source, _YAML_FIELDS[attr], text)
    return CameraIntrinsics(doc['image_width'], doc['image_height'], k, d.reshape(-1), model, frame_id)


def _matrix(source: str, doc: dict[str, Any], key: str, shape: tuple[int, int] | None) -> np.ndarray:
    """Read one ``{rows, cols, data}`` block, checking that ``data`` has rows x cols numbers."""
    block = doc[key]
    if not isinstance(block, dict):
        raise ConfigError(source, key, f'{block!r} is not a mapping with rows, cols and data')
    for part in ('rows', 'cols', 'data'):
        if part not in block:
            raise ConfigError(source, f'{key}.{part}', 'missing')
    rows, cols, data = block['rows'], block['cols'], block['data']
    for part, value in (('rows', rows), ('cols', cols)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(source, f'{key}.{part}', f'{value!r} is not a non-negative integer')
    if shape is not None and (rows, cols) != shape:
        raise ConfigError(source, key, f'rows x cols = {rows} x {cols}, expected {shape[0]} x {shape[1]}')
    if not isinstance(data, list):
        raise ConfigError(source, f'{key}.data', f'{data!r} is not a list of numbers')
    numbers = [_number(v) for v in data]
    if None in numbers:
        raise ConfigError(source, f'{key}.data', f'{data!r} is not a list of numbers')
    if len(data) != rows * cols:
        raise ConfigError(
            source, f'{key}.data', f'{len(data)} values, but rows x cols = {rows} x {cols} = {rows * cols}'
        )
    return np.array(numbers, dtype=np.float64).reshape(rows, cols)


def _number(value: Any) -> float | None:
    """A YAML number, or None. PyYAML reads YAML 1.1, where ``1e-05`` (no dot) is a string; accept it."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None
