"""camera_calibration_parsers YAML -> CameraIntrinsics, with errors that name the file and key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.convert import camera_info_to_intrinsics, intrinsics_to_camera_info, load_camera_yaml
from vt_msgs_py.errors import ConfigError
from vt_msgs_py.testing import shared_data

# The real D435 factory calibration (third-party data, read in place, never copied into the repo).
D435_YAML = shared_data('camera/d435_color_640x480.yaml')

CALIBRATION = """\
image_width: 424
image_height: 240
camera_name: wrist
camera_matrix:
  rows: 3
  cols: 3
  data: [308.5, 0.0, 211.25, 0.0, 308.25, 119.75, 0.0, 0.0, 1.0]
distortion_model: rational_polynomial
distortion_coefficients:
  rows: 1
  cols: 8
  data: [0.1, -0.05, 0.001, 0.002, 0.0, 0.01, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [308.5, 0.0, 211.25, 0.0, 0.0, 308.25, 119.75, 0.0, 0.0, 0.0, 1.0, 0.0]
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'camera.yaml'
    path.write_text(text)
    return path


def test_real_d435_factory_calibration() -> None:
    intr = load_camera_yaml(D435_YAML, frame_id='camera_color_optical_frame')
    assert (intr.width, intr.height, intr.distortion_model) == (640, 480, 'plumb_bob')
    assert intr.fx == 616.8246459960938
    assert intr.fy == 616.609375
    assert intr.cx == 321.81976318359375
    assert intr.cy == 239.91116333007812
    assert np.array_equal(intr.D, np.zeros(5))
    assert intr.frame_id == 'camera_color_optical_frame'


def test_layout_loads_and_survives_a_camera_info_round_trip(tmp_path: Path) -> None:
    intr = load_camera_yaml(_write(tmp_path, CALIBRATION), frame_id='wrist_optical')
    assert (intr.width, intr.height) == (424, 240)
    assert intr.distortion_model == 'rational_polynomial'
    assert intr.D.tolist() == [0.1, -0.05, 0.001, 0.002, 0.0, 0.01, 0.0, 0.0]
    assert intr.K.tolist() == [[308.5, 0.0, 211.25], [0.0, 308.25, 119.75], [0.0, 0.0, 1.0]]
    assert camera_info_to_intrinsics(intrinsics_to_camera_info(intr)) == intr


def test_missing_model_means_plumb_bob_and_missing_coefficients_mean_none(tmp_path: Path) -> None:
    text = CALIBRATION.replace('distortion_model: rational_polynomial\n', '')
    text = text.replace('[0.1, -0.05, 0.001, 0.002, 0.0, 0.01, 0.0, 0.0]', '[0.1, -0.05, 0.001, 0.002, 0.0]')
    text = text.replace('cols: 8', 'cols: 5')
    assert load_camera_yaml(_write(tmp_path, text)).distortion_model == 'plumb_bob'
    head = CALIBRATION.split('distortion_model')[0]
    assert load_camera_yaml(_write(tmp_path, head)).D.size == 0


@pytest.mark.parametrize(
    ('edit', 'field', 'problem'),
    [
        (lambda t: t.replace('image_width: 424\n', ''), 'image_width', 'missing'),
        (
            lambda t: t.replace('image_width: 424', 'image_width: -424'),
            'image_width',
            '-424 is not a positive integer',
        ),
        (
            lambda t: t.replace('image_height: 240', 'image_height: 24.5'),
            'image_height',
            '24.5 is not a positive',
        ),
        (lambda t: t.split('camera_matrix')[0], 'camera_matrix', 'missing'),
        (
            lambda t: t.replace(
                '  data: [308.5, 0.0, 211.25, 0.0, 308.25, 119.75, 0.0, 0.0, 1.0]',
                '  data: [308.5, 0.0, 211.25, 0.0, 308.25, 119.75]',
            ),
            'camera_matrix.data',
            '6 values, but rows x cols = 3 x 3 = 9',
        ),
        (
            lambda t: t.replace('rows: 3\n  cols: 3\n  data: [308.5', 'rows: 2\n  cols: 3\n  data: [308.5'),
            'camera_matrix',
            'rows x cols = 2 x 3, expected 3 x 3',
        ),
        (
            lambda t: t.replace(
                '[308.5, 0.0, 211.25, 0.0, 308.25, 119.75, 0.0, 0.0, 1.0]',
                '[308.5, 0.0, 211.25, 0.0, abc, 119.75, 0.0, 0.0, 1.0]',
            ),
            'camera_matrix.data',
            'is not a list of numbers',
        ),
        (
            lambda t: t.replace(
                '[308.5, 0.0, 211.25, 0.0, 308.25, 119.75, 0.0, 0.0, 1.0]',
                '[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]',
            ),
            'camera_matrix.data',
            'the camera is not calibrated',
        ),
        (
            lambda t: t.replace('distortion_model: rational_polynomial', 'distortion_model: plumb_bob'),
            'distortion_coefficients.data',
            "8 coefficients, but 'plumb_bob' has 5",
        ),
        (
            lambda t: t.replace('distortion_model: rational_polynomial', 'distortion_model: kannala'),
            'distortion_model',
            "'kannala' is not supported",
        ),
        (lambda t: t.replace('  rows: 1\n', ''), 'distortion_coefficients.rows', 'missing'),
        (
            lambda t: t.replace(
                'camera_matrix:\n  rows: 3\n  cols: 3\n  data: [308.5, 0.0, 211.25, 0.0, 308.25, 119.75, 0.0, 0.0, 1.0]',
                'camera_matrix: [1, 2, 3]',
            ),
            'camera_matrix',
            'is not a mapping with rows, cols and data',
        ),
    ],
)
def test_errors_name_file_and_key(tmp_path: Path, edit, field: str, problem: str) -> None:
    path = _write(tmp_path, edit(CALIBRATION))
    with pytest.raises(ConfigError) as err:
        load_camera_yaml(path)
    assert err.value.source == str(path)
    assert err.value.field == field
    assert problem in err.value.problem
    assert str(err.value).startswith(f'{path}: {field}: ')


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / 'nope.yaml'
    with pytest.raises(ConfigError, match=r'nope\.yaml: cannot read: No such file'):
        load_camera_yaml(path)


def test_invalid_yaml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r'camera\.yaml: not valid YAML'):
        load_camera_yaml(_write(tmp_path, 'image_width: [640\n'))


def test_top_level_not_a_mapping(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r'camera\.yaml: expected a mapping with calibration keys.*; got list'):
        load_camera_yaml(_write(tmp_path, '- 640\n- 480\n'))


def test_exponent_without_dot_is_a_number(tmp_path: Path) -> None:
    # YAML 1.1 (PyYAML) reads 1e-05 as a string; calibration tools write such values
    text = CALIBRATION.replace(
        '[0.1, -0.05, 0.001, 0.002, 0.0, 0.01, 0.0, 0.0]', '[0.1, -0.05, 1e-05, 2E-3, 0, 0.01, 0, 0]'
    )
    assert load_camera_yaml(_write(tmp_path, text)).D.tolist() == [
        0.1,
        -0.05,
        1e-05,
        0.002,
        0.0,
        0.01,
        0.0,
        0.0,
    ]


def test_non_finite_matrix_value(tmp_path: Path) -> None:
    text = CALIBRATION.replace('0.0, 308.25, 119.75', '0.0, .nan, 119.75')
    with pytest.raises(ConfigError, match=r'camera\.yaml: camera_matrix\.data: non-finite values'):
        load_camera_yaml(_write(tmp_path, text))
