"""The magnet grid: DESIGN.md's formula, the rig file's block, and the refusals that name the field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.errors import ConfigError
from vt_pad_mold.config import load_pad
from vt_pad_mold.layout import layout_from_rig, parse_layout


def test_grid_follows_design_md_taxel_order():
    layout = parse_layout({'rows': 2, 'cols': 3, 'pitch': 0.009}, 'pad.yaml')
    # taxel i = r*cols + c at ((c - (cols-1)/2) p, (r - (rows-1)/2) p, 0), written out by hand
    expected = [[-9, -4.5], [0, -4.5], [9, -4.5], [-9, 4.5], [0, 4.5], [9, 4.5]]
    np.testing.assert_allclose(layout.xy_mm, expected, atol=1e-12)
    assert layout.describe() == '2x3 grid, 9 mm pitch'


def test_rig_layout_is_the_pad_files_layout(pad_dir: Path):
    from vt_msgs_py.testing import REPO_ROOT

    rig = REPO_ROOT / 'config' / 'rig' / 'xarm7_d435.yaml'
    from_rig = layout_from_rig(rig)
    from_pad = load_pad(pad_dir / 'pad_3x3.yaml').layout
    assert (from_rig.source, from_rig.field) == ('xarm7_d435.yaml', 'sensor.layout')
    assert from_rig.same_as(from_pad)
    # and the overlay's own loader sees exactly these positions
    from vt_overlay.rig import load_rig

    np.testing.assert_array_equal(load_rig(rig).sensor.positions, from_rig.positions)


def test_explicit_positions_win_and_keep_their_order():
    layout = parse_layout({'positions': [[0.004, 0.0, 0.0], [-0.004, 0.002, 0.0]], 'rows': 9}, 'pad.yaml')
    np.testing.assert_allclose(layout.xy_mm, [[4, 0], [-4, 2]])
    assert layout.describe() == '2 explicit positions'


@pytest.mark.parametrize(('block', 'field', 'words'), [
    ({'rows': 3, 'pitch': 0.009}, 'layout.cols', 'missing'),
    ({'rows': 3, 'cols': 0, 'pitch': 0.009}, 'layout.cols', 'below 1'),
    ({'rows': 3, 'cols': 3, 'pitch': 9}, 'layout.pitch', 'metres'),
    ({'rows': 3, 'cols': 3, 'pitch': 0.009, 'spacing': 1}, 'layout.spacing', 'unknown'),
    ({'positions': [[0.0, 0.0]]}, 'layout.positions', '[[x, y, z]'),
])
def test_bad_layouts_name_the_field(block, field, words):
    with pytest.raises(ConfigError) as err:
        parse_layout(block, 'pad.yaml')
    assert err.value.source == 'pad.yaml' and err.value.field == field and words in err.value.problem


def test_rig_and_pad_file_must_agree(make_rig, pad_dir: Path):
    rig = make_rig('{rows: 4, cols: 4, pitch: 0.009}')
    with pytest.raises(ConfigError) as err:
        load_pad(pad_dir / 'pad_3x3.yaml', rig=rig)
    assert err.value.field == 'layout'
    assert '3x3 grid, 9 mm pitch disagrees with rig.yaml: sensor.layout (4x4 grid, 9 mm pitch)' in str(err.value)


def test_pad_without_layout_takes_the_rigs(make_rig, tmp_path: Path):
    rig = make_rig('{rows: 2, cols: 2, pitch: 0.008}')
    pad = tmp_path / 'pad.yaml'
    pad.write_text('pad: {thickness_mm: 4.0}\n')
    spec = load_pad(pad, rig=rig)
    assert spec.layout.source == 'rig.yaml' and spec.layout.count == 4
    np.testing.assert_allclose(spec.layout.xy_mm, [[-4, -4], [4, -4], [-4, 4], [4, 4]])
    with pytest.raises(ConfigError, match='pad.yaml: layout: missing'):
        load_pad(pad)
