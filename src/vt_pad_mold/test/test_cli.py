"""``vt-mold`` end to end: files written, sheet printed, refusals as exit code 2 with the constraint logged."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
import trimesh

from vt_msgs_py.testing import REPO_ROOT
from vt_pad_mold.cli import build_parser, main

RIG = str(REPO_ROOT / 'config' / 'rig' / 'xarm7_d435.yaml')


def test_build_writes_every_file_and_prints_the_sheet(pad_dir: Path, tmp_path: Path, capsys):
    out = tmp_path / 'out'
    code = main(['build', str(pad_dir / 'pad_3x3.yaml'), '--rig', RIG, '-o', str(out), '--no-progress', '--no-preview'])
    assert code == 0
    for name in ('mold_1', 'mold_2', 'mold_3', 'spacer'):
        assert trimesh.load(out / f'{name}.stl', file_type='stl', force='mesh').is_volume
    assert (out / 'manifest.yaml').is_file() and (out / 'reference' / 'pad.stl').is_file()
    assert not (out / 'preview.png').exists()
    printed = capsys.readouterr().out
    assert printed.startswith('# Casting sheet: pad_3x3.yaml')
    assert printed.strip() == (out / 'casting_sheet.md').read_text().strip()


def test_refused_layout_exits_2_naming_the_constraint(tmp_path: Path, caplog):
    pad = tmp_path / 'big.yaml'
    pad.write_text('layout: {rows: 4, cols: 4, pitch: 0.009}\nbom: {prices: ' + str(REPO_ROOT / 'config/pad/prices.yaml') + '}\n')
    with caplog.at_level(logging.ERROR):
        code = main(['build', str(pad), '-o', str(tmp_path / 'out'), '--no-progress'])
    assert code == 2
    assert 'big.yaml: layout: magnet 0 at (-13.50, -13.50) mm leaves 0.60 mm' in caplog.text
    assert not (tmp_path / 'out').exists()  # nothing written for a refused pad


def test_check_and_sheet_verbs(pad_dir: Path, tmp_path: Path, capsys):
    assert main(['check', str(pad_dir / 'pad_4x4.yaml')]) == 0
    out = capsys.readouterr().out
    assert out.startswith('pad_4x4.yaml: OK, 4x4 grid, 9 mm pitch from pad_4x4.yaml: layout')
    assert 'tightest: 5.18 mm cavity to side (>= 1), 6.87 mm between cavities (>= 1)' in out
    sheet = tmp_path / 'sheet.md'
    assert main(['sheet', str(pad_dir / 'pad_4x4.yaml'), '-o', str(sheet)]) == 0
    printed = capsys.readouterr().out
    assert '16 magnets' in printed and printed.strip() == sheet.read_text().strip()
    assert '| Electronics (reusable) | pcb_4x4 | Magnetometer array PCB, 4x4 Allegro A31031 (estimate) |' in printed


def test_rig_disagreement_exits_2(pad_dir: Path, caplog):
    with caplog.at_level(logging.ERROR):
        assert main(['check', str(pad_dir / 'pad_4x4.yaml'), '--rig', RIG]) == 2
    assert 'pad_4x4.yaml: layout: 4x4 grid, 9 mm pitch disagrees with xarm7_d435.yaml: sensor.layout' in caplog.text


def test_every_flag_has_help():
    parser = build_parser()
    verbs = parser._subparsers._group_actions[0].choices
    assert set(verbs) == {'build', 'sheet', 'check'}
    for name, sub in verbs.items():
        for action in sub._actions:
            assert action.help, f'{name} {action.option_strings or action.dest} has no help'
        assert 'Example::' in sub.description


@pytest.mark.parametrize('verb', ['build', 'sheet', 'check'])
def test_help_runs(verb: str, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([verb, '--help'])
    assert exit_.value.code == 0 and '--rig' in capsys.readouterr().out


def test_unwritable_output_exits_2(pad_dir: Path, tmp_path: Path, caplog):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    with caplog.at_level(logging.ERROR):
        code = main(['build', str(pad_dir / 'pad_3x3.yaml'), '-o', str(blocker / 'out'), '--no-progress', '--no-preview'])
    assert code == 2 and 'a_file/out/mold_1.stl: cannot write the STL' in caplog.text
