"""The vt-dataset verbs end to end on scripted recordings (output text, CSV files, exit codes)."""

import csv
from pathlib import Path

import pytest

from vt_dataset.cli.main import build_parser, main

ARM = '--arm-joints=joint1,joint2,joint3,joint4,joint5'


def test_accept_prints_per_task_verdicts_and_writes_csv(demos, rig_dir: Path, tmp_path: Path, capsys):
    bags = [str(demos[k]) for k in ('good_cube', 'no_grasp', 'still')]
    code = main(['accept', *bags, '--rig', str(rig_dir / 'rig.yaml'), ARM, '--csv', str(tmp_path / 'a.csv'),
                 '--jobs', '1', '--no-progress'])
    out = capsys.readouterr().out
    assert code == 0
    assert 'pick up the cube   1         1' in out
    assert 'rejected [transfer the tube]' in out and 'gripper open->close' in out
    rows = list(csv.DictReader((tmp_path / 'a.csv').read_text().splitlines()))
    assert [r['accepted'] for r in rows] == ['True', 'False', 'False']
    assert rows[0]['steps'] == '30' and rows[0]['leading_idle'] == '10'


def test_stats_with_deltas(demos, rig_dir: Path, tmp_path: Path, capsys):
    deltas = tmp_path / 'd.csv'
    deltas.write_text('task,delta,headroom\npick up the cube,0.3,0.5\ntransfer the tube,0.1,0.2\n')
    bags = [str(demos[k]) for k in ('good_cube', 'good_tube', 'still')]
    code = main(['stats', *bags, '--rig', str(rig_dir / 'rig.yaml'), ARM, '--deltas', str(deltas),
                 '-o', str(tmp_path / 'out'), '--jobs', '1', '--no-progress'])
    assert code == 0
    out = capsys.readouterr().out
    assert '#contact onsets' in out
    rows = list(csv.DictReader((tmp_path / 'out/task_stats.csv').read_text().splitlines()))
    assert [(r['task'], r['n'], r['rejected'], r['steps_mean']) for r in rows] == [
        ('pick up the cube', '1', '0', '30.0'), ('transfer the tube', '1', '1', '30.0'), ('All', '2', '1', '30.0')]
    assert float(rows[0]['contact_percent']) == pytest.approx(100 * 14 / 30)
    assert (tmp_path / 'out/correlations.csv').is_file()


def test_export_then_validate(demos, rig_dir: Path, tmp_path: Path, capsys):
    code = main(['export', str(demos['good_tube']), '--rig', str(rig_dir / 'rig.yaml'), ARM, '--variant', 'multi_arrows',
                 '-o', str(tmp_path / 'ds'), '--jobs', '1', '--no-progress', '--task', 'renamed task'])
    assert code == 0
    assert main(['validate', str(tmp_path / 'ds/multi_arrows')]) == 0
    assert 'valid LeRobot v2.1 dataset' in capsys.readouterr().out
    assert '"renamed task"' in (tmp_path / 'ds/multi_arrows/meta/tasks.jsonl').read_text()
    assert main(['validate', str(tmp_path)]) == 1
    assert main(['export', str(demos['good_tube']), '--rig', str(rig_dir / 'rig.yaml'), ARM,
                 '--variant', 'sparkles', '-o', str(tmp_path / 'x')]) == 2


def test_every_verb_documents_its_flags():
    parser = build_parser()
    for verb in ('record', 'export', 'accept', 'stats', 'characterize', 'validate'):
        sub = parser._subparsers._group_actions[0].choices[verb]
        assert 'Example::' in sub.description
        for action in sub._actions:
            assert action.help, f'{verb} {action.option_strings or action.dest} has no help'


def test_accept_counts_the_steps_export_writes_when_the_cameras_start_late(rig_dir: Path, tmp_path: Path, capsys):
    """The control grid spans what every exported stream covers: cameras up only after the arm started
    moving (1.5 s; it moves from 1 s) shorten both alike."""
    from vt_dataset.synthetic import ScriptedDemo, write_demo

    good = ScriptedDemo(duration=4.0, idle_s=1.0, close_s=2.05, open_s=3.45)  # conftest's GOOD
    bag = str(write_demo(tmp_path / 'late_cameras', good, task='pick up the cube', camera_start_s=1.5))
    assert main(['accept', bag, '--rig', str(rig_dir / 'rig.yaml'), ARM, '--csv', str(tmp_path / 'a.csv'),
                 '--jobs', '1', '--no-progress']) == 0
    steps = int(next(csv.DictReader((tmp_path / 'a.csv').read_text().splitlines()))['steps'])
    assert main(['export', bag, '--rig', str(rig_dir / 'rig.yaml'), ARM, '--variant', 'none', '-o', str(tmp_path / 'ds'),
                 '--jobs', '1', '--no-progress']) == 0
    episodes = (tmp_path / 'ds/none/meta/episodes.jsonl').read_text().splitlines()
    assert f'"length": {steps}' in episodes[0]
    assert steps < 30  # the on-time recording's 30 (test_accept_prints_per_task_verdicts_and_writes_csv)


def test_a_recording_with_a_corrupt_chunk_is_read_without_it_and_every_verb_exits_1(demos, rig_dir: Path,
                                                                                    tmp_path: Path, caplog):
    """The damaged chunk is skipped (warned with its byte offset) and the rest is used, but a dataset
    or table built without it must not look complete: accept, stats and export exit 1 and name it."""
    import shutil

    from vt_msgs_py.testing import corrupt_first_chunk

    source = demos['good_cube']
    damaged = tmp_path / 'damaged'
    shutil.copytree(source, damaged)
    (mcap,) = damaged.glob('*.mcap')
    corrupt_first_chunk(next(source.glob('*.mcap')), mcap)
    rig = ['--rig', str(rig_dir / 'rig.yaml'), ARM, '--jobs', '1', '--no-progress']
    assert main(['accept', str(source), *rig]) == 0
    for verb in (['accept', str(damaged), *rig], ['stats', str(damaged), *rig],
                 ['export', str(damaged), *rig, '--variant', 'none', '-o', str(tmp_path / 'ds')]):
        caplog.clear()
        with pytest.warns(UserWarning, match='corrupt'):
            assert main(verb) == 1, verb[0]
        assert any(f'{damaged}: 1 corrupt chunk(s) skipped' in r.getMessage() for r in caplog.records), verb[0]
    assert main(['validate', str(tmp_path / 'ds/none')]) == 0  # what was left is still a valid dataset


def test_export_skip_damaged_leaves_the_damaged_recording_out(demos, rig_dir: Path, tmp_path: Path, caplog):
    import json
    import shutil

    from vt_msgs_py.testing import corrupt_first_chunk

    damaged = tmp_path / 'damaged'
    shutil.copytree(demos['good_cube'], damaged)
    (mcap,) = damaged.glob('*.mcap')
    corrupt_first_chunk(next(demos['good_cube'].glob('*.mcap')), mcap)
    with pytest.warns(UserWarning, match='corrupt'):
        code = main(['export', str(damaged), str(demos['good_tube']), '--rig', str(rig_dir / 'rig.yaml'), ARM,
                     '--variant', 'none', '-o', str(tmp_path / 'ds'), '--jobs', '1', '--no-progress',
                     '--skip-damaged'])
    assert code == 0
    assert any(f'left out (--skip-damaged) {damaged}: 1 corrupt chunk(s)' in r.getMessage() for r in caplog.records)
    episodes = [json.loads(line) for line in (tmp_path / 'ds/none/meta/episodes.jsonl').read_text().splitlines()]
    assert [e['tasks'] for e in episodes] == [['transfer the tube']]  # good_tube only
