"""Layouts that do not fit, walls that do not hold: refused before any geometry, naming the constraint."""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_msgs_py.errors import ConfigError
from vt_pad_mold.checks import check_fit
from vt_pad_mold.config import load_pad, parse_pad


def refusal(data: dict) -> ConfigError:
    spec = parse_pad({'layout': {'rows': 3, 'cols': 3, 'pitch': 0.009}, **data}, 'pad.yaml', Path('.'))
    with pytest.raises(ConfigError) as err:
        check_fit(spec)
    return err.value


def test_defaults_and_shipped_pads_fit(pad_dir: Path):
    check_fit(parse_pad({'layout': {'rows': 3, 'cols': 3, 'pitch': 0.009}}, 'pad.yaml', Path('.')))
    for name in ('pad_3x3.yaml', 'pad_4x4.yaml'):
        check_fit(load_pad(pad_dir / name))


def test_4x4_at_9mm_does_not_fit_the_3x3_outline():
    err = refusal({'layout': {'rows': 4, 'cols': 4, 'pitch': 0.009}})
    assert err.field == 'layout'
    # corner magnet (-13.5, -13.5): the 2 mm corner arc is 2 - 0.2*sqrt(2) = 1.717 mm from it; minus the
    # draft (3 mm * tan 1 deg = 0.052) and the 2.135 mm cavity's radius leaves 0.598 mm
    assert 'magnet 0 at (-13.50, -13.50) mm leaves 0.60 mm' in err.problem
    assert 'magnet.edge_margin_mm asks for 1 mm' in err.problem and '30.6 x 30.6' in err.problem


def test_magnets_too_close():
    err = refusal({'layout': {'rows': 1, 'cols': 2, 'pitch': 0.0025}})
    assert err.field == 'layout'
    assert 'magnets 0 and 1 are 2.50 mm apart' in err.problem and 'magnet.min_web_mm asks for 1 mm' in err.problem


def test_cavity_must_stay_blind():
    err = refusal({'magnet': {'seat_depth_mm': 2.7}})
    assert err.field == 'magnet.seat_depth_mm'
    assert 'leaves 0.30 mm of silicone under the cavities' in err.problem and 'min_floor_mm asks for 0.5' in err.problem


@pytest.mark.parametrize(('data', 'field', 'words'), [
    ({'mold': {'wall_mm': 0.5}}, 'mold.wall_mm', 'thinner than mold.min_wall_mm (0.8 mm)'),
    ({'mold': {'headroom_mm': 1.0}}, 'mold.headroom_mm', 'leaves 0.40 mm of wall over the 0.6 mm groove'),
    ({'mold': {'flange_mm': 2.0}}, 'mold.flange_mm', 'clamp holes'),
    ({'pad': {'corner_radius_mm': 16.0}}, 'pad.corner_radius_mm', 'more than half the outline'),
    ({'spacer': {'thickness_mm': 1.5}}, 'spacer.thickness_mm', 'leaves 0.90 mm over the components; they need 1.3 mm'),
    # hole at (14.8, 14.8): 1.5*sqrt(2) - 2 = 0.12 mm outside the pad's corner arc, head radius 1.9 -> 1.78 short
    ({'spacer': {'margin_mm': 2.0}}, 'spacer.screw_inset_mm', 'spacer screw holes come 1.78 mm too close to the 30.60'),
    ({'spacer': {'keepout_margin_mm': 10.5}}, 'spacer.keepout_margin_mm', 'component pocket leaves -0.11 mm of wall'),
    ({'spacer': {'keepout_margin_mm': 9.0}}, 'spacer.keepout_margin_mm', 'too close to the 36.00 x 36.00 mm component'),
])
def test_walls_and_spacer_refusals(data, field, words):
    err = refusal(data)
    assert err.source == 'pad.yaml' and err.field == field and words in err.problem


def test_refusal_names_the_rig_when_the_grid_came_from_it(make_rig, tmp_path: Path):
    rig = make_rig('{rows: 4, cols: 4, pitch: 0.009}')
    pad = tmp_path / 'pad.yaml'
    pad.write_text('pad: {outline_mm: [30.6, 30.6]}\n')
    with pytest.raises(ConfigError) as err:
        check_fit(load_pad(pad, rig=rig))
    assert str(err.value).startswith('rig.yaml: sensor.layout: magnet 0 at (-13.50, -13.50) mm')
