"""``vt-overlay`` verbs: exit codes, outputs, and messages naming what was wrong."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from overlay_testkit import RIG, SAMPLE, URDF

from vt_overlay.cli import main
from vt_overlay.cli.check_rig import PANE, TILE_HEIGHT
from vt_overlay.contact_sheet import GAP
from vt_overlay.preview import THUMB_WIDTH, ZOOM_SIDE


def test_replay_one_input_one_variant_writes_out_itself(tmp_path: Path, capsys) -> None:
    out = tmp_path / 'out'
    code = main(['replay', str(SAMPLE), '--rig', str(RIG), '--variant', 'avg_arrow', '-o', str(out),
                 '--preview', str(tmp_path / 'p.png'), '--jobs', '1', '--no-progress'])
    assert code == 0
    assert (out / 'metadata.yaml').is_file() and (out / 'out_0.mcap').is_file()
    text = capsys.readouterr().out
    assert '90 frames rendered: 90 drawn' in text and 'preview:' in text
    sheet = cv2.imread(str(tmp_path / 'p.png'))
    assert sheet is not None and sheet.shape[1] == 4 * (THUMB_WIDTH + GAP + ZOOM_SIDE) + 3 * GAP  # 4 samples + zooms


@pytest.mark.parametrize(('flag', 'value', 'message'), [
    ('--variant', 'arrows', 'argument --variant: arrows: not among multi_arrows'),
    ('--variant', 'binbars,binbars', "argument --variant: 'binbars,binbars' repeats a variant"),
    ('--jobs', '0', 'argument --jobs: 0 must be >= 1'),
    ('--baseline-samples', '-1', 'argument --baseline-samples: -1 must be >= 0'),
])
def test_replay_bad_argument_values_exit_2_naming_the_flag(tmp_path: Path, capsys, flag: str, value: str,
                                                           message: str) -> None:
    args = {'--variant': 'binbars', '--jobs': '1', '--baseline-samples': '0', flag: value}
    with pytest.raises(SystemExit) as info:
        main(['replay', str(SAMPLE), '--rig', str(RIG), '-o', str(tmp_path / 'o'), *[x for kv in args.items() for x in kv]])
    assert info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()


def test_replay_bad_arguments(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(['replay', str(SAMPLE), '--variant', 'binbars', '-o', str(tmp_path / 'o')])
    assert info.value.code == 2
    assert main(['replay', str(tmp_path / 'missing'), '--rig', str(RIG), '--variant', 'binbars', '-o', str(tmp_path / 'o')]) == 1


def test_check_rig_on_the_sample(tmp_path: Path, capsys) -> None:
    png = tmp_path / 'rig.png'
    assert main(['check-rig', str(SAMPLE), '--rig', str(RIG), '-o', str(png)]) == 0
    img = cv2.imread(str(png))
    assert img is not None and img.shape[0] == 2 * TILE_HEIGHT + 6  # one row per camera
    # beside the external frame (640 px), one zoom per pad: the left one shows the left pad's colour
    # (BGR 255, 200, 0) over many pixels (taxel markers, index digits), the right one the right pad's
    left_zoom, right_zoom = img[:PANE, 646 : 646 + PANE].astype(int), img[PANE : 2 * PANE, 646 : 646 + PANE].astype(int)
    assert (np.abs(left_zoom - (255, 200, 0)).sum(axis=2) < 60).sum() > 100
    assert (np.abs(right_zoom - (160, 0, 255)).sum(axis=2) < 60).sum() > 100
    assert 'external, wrist (0 problem(s))' in capsys.readouterr().out


def test_check_rig_reports_pads_outside_the_image(tmp_path: Path, capsys) -> None:
    rig = tmp_path / 'rig.yaml'
    text = RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF))
    external = 'xyz: [0.826, 0.3285, 0.3901]'
    assert external in text  # the external camera's mount in the repo rig
    rig.write_text(text.replace(external, 'xyz: [0.826, -2.0, 0.3901]'))  # camera moved away, still aimed the old way
    assert main(['check-rig', str(SAMPLE), '--rig', str(rig), '-o', str(tmp_path / 'x.png')]) == 3
    assert "camera 'external': pad 'left': taxels" in capsys.readouterr().err


def test_tune_lambda_proposes_a_value(capsys) -> None:
    assert main(['tune-lambda', str(SAMPLE), '--rig', str(RIG), '--pixels', '40']) == 0
    text = capsys.readouterr().out
    lam = float(text.split('\n  lambda: ')[1].split()[0])
    assert lam == pytest.approx(0.0396, rel=0.02)  # README and the rig file: the external camera's 40 px arrow
    assert '# from camera external' in text
    assert 'binbars: {height:' in text and '# camera wrist:' in text


def test_tune_lambda_without_contact_fails_clearly(tmp_path: Path, capsys) -> None:
    rig = tmp_path / 'rig.yaml'
    rig.write_text(RIG.read_text().replace('../urdf/xarm7_vt.urdf', str(URDF)).replace('threshold: 0.05', 'threshold: 5.0'))
    assert main(['tune-lambda', str(SAMPLE), '--rig', str(rig)]) == 1
    assert 'no contact in 1 recording(s)' in capsys.readouterr().err


def test_replay_of_an_input_with_a_corrupt_chunk_replays_the_rest_and_fails(tmp_path: Path, capsys) -> None:
    """The chunk is skipped with a warning naming its bytes; the output holds everything else, but
    lacks what that chunk held: exit 1, said in the summary."""
    import warnings

    from vt_msgs_py.bag import bag_info
    from vt_msgs_py.testing import corrupt_first_chunk

    damaged = tmp_path / 'damaged.mcap'
    corrupt_first_chunk(SAMPLE / 'sample_0.mcap', damaged)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        code = main(['replay', str(damaged), '--rig', str(RIG), '--variant', 'avg_arrow', '-o', str(tmp_path / 'out'),
                     '--jobs', '1', '--no-progress'])
    out = capsys.readouterr().out
    assert code == 1 and 'FAILED: 1 corrupt chunk(s) of the input skipped' in out
    assert any('corrupt' in str(w.message) for w in caught)
    copied = bag_info(tmp_path / 'out').topics['/joint_states'].count
    assert 0 < copied < bag_info(SAMPLE).topics['/joint_states'].count
