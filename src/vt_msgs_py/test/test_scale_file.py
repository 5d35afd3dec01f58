"""Scale file format: round trip, reordering, and errors naming file and field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.scale_file import load_scale, write_scale

REPO = Path(__file__).resolve().parents[3]


def test_round_trip_and_reorder(tmp_path: Path) -> None:
    scale = np.arange(1, 55, dtype=float).reshape(2, 9, 3)
    path = tmp_path / 'scale.yaml'
    write_scale(path, ['left', 'right'], scale, extra={'samples': 10})
    pads, loaded = load_scale(path)
    assert pads == ['left', 'right'] and np.array_equal(loaded, scale)
    pads, swapped = load_scale(path, ['right', 'left'], 9)
    assert np.array_equal(swapped, scale[::-1])
    assert 'samples: 10' in path.read_text()


@pytest.mark.parametrize(('text', 'field', 'problem'), [
    ('pads: [left]\ntaxels_per_pad: 1\n', 'scale', 'missing'),
    ('pads: left\ntaxels_per_pad: 1\nscale: []\n', 'pads', 'list of pad names'),
    ('pads: [left]\ntaxels_per_pad: 0\nscale: []\n', 'taxels_per_pad', 'positive integer'),
    ('pads: [left]\ntaxels_per_pad: 1\nscale: [[[1, 2]]]\n', 'scale[0][0]', 'expected [x, y, z]'),
    ('pads: [left]\ntaxels_per_pad: 2\nscale: [[[1, 2, 3]]]\n', 'scale[0]', 'expected 2 taxels'),
    ('pads: [left]\ntaxels_per_pad: 1\nscale: [[[1, 0, 3]]]\n', 'scale[0][0][1]', 'positive finite'),
    ('pads: [left]\ntaxels_per_pad: 1\nscale: [[[1, .nan, 3]]]\n', 'scale[0][0][1]', 'positive finite'),
    ('pads: [left]\ntaxels_per_pad: 1\nscale: [[[1, x, 3]]]\n', 'scale[0][0][1]', 'not a number'),
    ('[1, 2]\n', '', 'expected a mapping'),
    ('pads: [a\n', '', 'not valid YAML'),
])
def test_errors_name_file_and_field(tmp_path: Path, text: str, field: str, problem: str) -> None:
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_scale(path)
    assert info.value.source == str(path) and info.value.field == field
    assert problem in info.value.problem


def test_layout_mismatch(tmp_path: Path) -> None:
    path = tmp_path / 'scale.yaml'
    write_scale(path, ['left', 'right'], np.ones((2, 9, 3)))
    with pytest.raises(ConfigError, match='taxels_per_pad: 9 in the file, but the sensor has 16'):
        load_scale(path, ['left', 'right'], 16)
    with pytest.raises(ConfigError, match=r"does not include the configured pad\(s\) \['thumb'\]"):
        load_scale(path, ['left', 'thumb'], 9)
    with pytest.raises(ConfigError, match='cannot read'):
        load_scale(tmp_path / 'missing.yaml')


def test_write_refuses_bad_scale(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        write_scale(tmp_path / 's.yaml', ['left'], np.zeros((1, 9, 3)))


def test_sample_scale_file_loads_in_the_driver_layout() -> None:
    pads, scale = load_scale(REPO / 'data/sample/scale.yaml', ['left', 'right'], 9)
    assert pads == ['left', 'right'] and scale.shape == (2, 9, 3)
