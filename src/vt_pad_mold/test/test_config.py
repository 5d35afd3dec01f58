"""The pad file: defaults from the paper, strict keys and types, and the README's field table."""

from __future__ import annotations

from pathlib import Path

import pytest

from vt_msgs_py.errors import ConfigError
from vt_pad_mold.config import field_table, load_pad, parse_pad

LAYOUT = {'rows': 3, 'cols': 3, 'pitch': 0.009}


def test_defaults_are_the_papers_pad(pad_dir: Path):
    spec = parse_pad({'layout': LAYOUT}, 'pad.yaml', Path('.'))
    assert spec.pad.outline_mm == (30.6, 30.6) and spec.pad.thickness_mm == 4.0  # issue 8; paper l. 278
    assert (spec.magnet.diameter_mm, spec.magnet.height_mm) == (2.0, 1.0)  # paper l. 909, l. 982
    assert (spec.casting.base_parts, spec.casting.activator_parts) == (10.0, 1.0)  # paper l. 963
    assert spec.bom.pad_screws == 4  # paper l. 914
    assert spec.first_pour_mm == 3.0
    shipped = load_pad(pad_dir / 'pad_3x3.yaml')
    assert (shipped.pad, shipped.magnet, shipped.mold, shipped.spacer) == (spec.pad, spec.magnet, spec.mold, spec.spacer)
    assert shipped.prices_path == (pad_dir / 'prices.yaml').resolve()


@pytest.mark.parametrize(('data', 'field', 'words'), [
    ({'pad': {'outline': [30, 30]}}, 'pad.outline', 'unknown field'),
    ({'magnets': {}}, 'magnets', 'unknown section'),
    ({'pad': {'outline_mm': [30]}}, 'pad.outline_mm', 'list of 2 numbers'),
    ({'pad': {'thickness_mm': 'thick'}}, 'pad.thickness_mm', 'finite number'),
    ({'magnet': {'diameter_mm': -2}}, 'magnet.diameter_mm', 'outside'),
    ({'mold': {'segments': 64.5}}, 'mold.segments', 'integer'),
    ({'bom': {'extras': [{'item': 'x'}]}}, 'bom.extras[0]', '{item: NAME, qty: NUMBER}'),
])
def test_bad_values_name_the_field(data, field, words):
    with pytest.raises(ConfigError) as err:
        parse_pad({'layout': LAYOUT, **data}, 'pad.yaml', Path('.'))
    assert err.value.source == 'pad.yaml' and err.value.field == field and words in err.value.problem


def test_unreadable_and_invalid_files(tmp_path: Path):
    with pytest.raises(ConfigError, match='cannot read the pad file'):
        load_pad(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('layout: [unclosed\n')
    with pytest.raises(ConfigError, match='bad.yaml: not valid YAML'):
        load_pad(bad)


def test_readme_documents_every_field():
    readme = (Path(__file__).resolve().parents[1] / 'README.md').read_text()
    assert field_table() in readme
