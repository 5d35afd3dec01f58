"""``vt-overlay`` verbs: exit codes, outputs, and messages naming what was wrong."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest
from overlay_testkit import RIG, SAMPLE, URDF

from vt_overlay.cli import main


def test_replay_one_input_one_variant_writes_out_itself(tmp_path: Path, capsys) -> None:
    out = tmp_path / 'out'
    code = main(['replay', str(SAMPLE), '--rig', str(RIG), '--variant', 'avg_arrow', '-o', str(out),
                 '--preview', str(tmp_path / 'p.png'), '--jobs', '1', '--no-progress'])
    assert code == 0
    assert (out / 'metadata.yaml').is_file() and (out / 'out_0.mcap').is_file()
    text = capsys.readouterr().out
    assert '90 frames rendered: 90 drawn' in text and 'preview:' in text
    sheet = cv2.imread(str(tmp_path / 'p.png'))
    assert sheet is not None and sheet.shape[1] == 4 * 320


def test_replay_bad_arguments(tmp_path: Path, capsys) -> None:
    assert main(['replay', str(SAMPLE), '--rig', str(RIG), '--variant', 'arrows', '-o', str(tmp_path / 'o')]) == 1
    assert "not among multi_arrows" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(['replay', str(SAMPLE), '--variant', 'binbars', '-o', str(tmp_path / 'o')])
    assert info.value.code == 2
    assert main(['replay', str(tmp_path / 'missing'), '--rig', str(RIG), '--variant', 'binbars', '-o', str(tmp_path / 'o')]) == 1


def test_check_rig_on_the_sample(tmp_path: Path, capsys) -> None:
    png = tmp_path / 'rig.png'
    assert main(['check-rig', str(SAMPLE), '--rig', str(RIG), '-o', str(png)]) == 0
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] == 480
    assert 'external, wrist (0 problem(s))' in capsys.readouterr().out


def test_check_rig_reports_pads_outside_the_image(tmp_path: Path, capsys) -> None:
    rig = tmp_path / 'rig.yaml'
    text = RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF))
    rig.write_text(text.replace('xyz: [1.15, 0.55, 0.55]', 'xyz: [1.15, -2.0, 0.55]'))  # camera moved away, still aimed the old way
    assert main(['check-rig', str(SAMPLE), '--rig', str(rig), '-o', str(tmp_path / 'x.png')]) == 3
    assert "camera 'external': pad 'left': taxels" in capsys.readouterr().err


def test_tune_lambda_proposes_a_value(capsys) -> None:
    assert main(['tune-lambda', str(SAMPLE), '--rig', str(RIG), '--pixels', '40']) == 0
    text = capsys.readouterr().out
    lam = float(text.split('\n  lambda: ')[1].split()[0])
    assert 0.005 < lam < 0.5
    assert 'binbars: {height:' in text and '# camera wrist:' in text


def test_tune_lambda_without_contact_fails_clearly(tmp_path: Path, capsys) -> None:
    rig = tmp_path / 'rig.yaml'
    rig.write_text(RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF)).replace('threshold: 0.05', 'threshold: 5.0'))
    assert main(['tune-lambda', str(SAMPLE), '--rig', str(rig)]) == 1
    assert 'no contact in 1 recording(s)' in capsys.readouterr().err
