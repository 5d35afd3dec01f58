"""``vt-policy eval-report`` on recorded trials with known answers: the paper's own table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.errors import BagError
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.cli import main as vt_policy
from vt_policy_bridge.evaluation.report import aggregate, load_trials, render_markdown, report_json
from vt_policy_bridge.messages import TRIAL_RESULT, trial_result
from vt_policy_bridge.recorder import TRIAL_TOPIC

STAGES = {'lift': ['pick'], 'transfer_tube': ['pick', 'insert'], 'put_mug_in_dishwasher': ['pull', 'pick', 'place'],
          'plug_charger': ['pick', 'insert']}
# Table (real-world evaluation) of the paper: successes out of 30 per sub-task.
PAPER = {
    'baseline': {'lift': [20], 'transfer_tube': [5, 0], 'put_mug_in_dishwasher': [21, 11, 11], 'plug_charger': [9, 0]},
    'tac_view': {'lift': [16], 'transfer_tube': [9, 0], 'put_mug_in_dishwasher': [22, 18, 16], 'plug_charger': [17, 0]},
    'multi_arrows': {'lift': [24], 'transfer_tube': [24, 16], 'put_mug_in_dishwasher': [28, 22, 21],
                     'plug_charger': [18, 2]},
}


def trial(condition, task, index, successes, **extra):
    """Trial ``index`` of a condition: stage ``k`` succeeds in the first ``successes[k]`` trials."""
    stages = STAGES[task]
    record = {'episode_id': f'{condition}_{task}_{index}', 'task': task, 'condition': condition, 'trial': index,
              'stages': stages, 'stage_success': [index < n for n in successes], 'outcome': 'finished'}
    record.update(extra)
    return record


def write_bag(folder, records):
    with BagWriter(folder) as bag:
        for i, record in enumerate(records):
            bag.write(TRIAL_TOPIC, trial_result(**record), 1_000 + i)


@pytest.fixture
def paper_recordings(tmp_path):
    root = tmp_path / 'episodes'
    for condition, tasks in PAPER.items():
        records = [trial(condition, task, i, counts) for task, counts in tasks.items() for i in range(30)]
        write_bag(root / f'{condition}_session', records)
    return root


def test_the_papers_table_and_its_plus_30_3_pp(paper_recordings):
    records, unscored = load_trials([paper_recordings])
    assert len(records) == 3 * 4 * 30 and unscored == 0
    report = aggregate(records, baseline='baseline')
    assert report.conditions[0] == 'baseline'
    assert report.counts[('multi_arrows', 'transfer_tube', 'insert')] == (16, 30)
    assert report.task_mean('baseline', 'put_mug_in_dishwasher') == pytest.approx(43 / 90)
    assert report.macro_difference('multi_arrows') == pytest.approx(30.2778, abs=1e-3)  # the paper's +30.3 pp
    assert report.macro_difference('tac_view') == pytest.approx(5.2778, abs=1e-3)
    table = render_markdown(report)
    lines = table.splitlines()
    assert lines[0] == ('| Method | Lift: Pick | Transfer Tube: Pick | Transfer Tube: Insert | Put Mug in Dishwasher: '
                        'Pull | Put Mug in Dishwasher: Pick | Put Mug in Dishwasher: Place | Plug Charger: Pick | '
                        'Plug Charger: Insert |')
    assert lines[2] == '| baseline | 20/30 | 5/30 | 0/30 | 21/30 | 11/30 | 11/30 | 9/30 | 0/30 |'
    assert '| multi_arrows | 24/30 | 24/30 | 16/30 | 28/30 | 22/30 | 21/30 | 18/30 | 2/30 |' in lines
    assert '| multi_arrows | 80.0% | 66.7% | 78.9% | 33.3% | 64.7% | +30.3 |' in lines
    assert lines[-3].startswith('| baseline |') and lines[-3].endswith('| - |')


def test_cli_prints_the_table_and_json(paper_recordings, capsys):
    assert vt_policy(['eval-report', str(paper_recordings), '--baseline', 'baseline']) == 0
    out = capsys.readouterr().out
    assert '| multi_arrows | 80.0% | 66.7% | 78.9% | 33.3% | 64.7% | +30.3 |' in out
    assert vt_policy(['eval-report', str(paper_recordings), '--baseline', 'baseline', '--format', 'json']) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc['conditions']['multi_arrows']['macro_difference_pp'] == pytest.approx(30.2778, abs=1e-3)
    assert doc['conditions']['baseline']['counts']['lift/pick'] == [20, 30]


def test_collisions_fail_every_stage_and_unscored_trials_are_left_out(tmp_path):
    write_bag(tmp_path / 'a', [
        trial('x', 'transfer_tube', 0, [1, 1]),
        trial('x', 'transfer_tube', 1, [2, 2], collision=True),      # would pass both, but collided
        trial('x', 'transfer_tube', 2, [3, 3], scored=False),
    ])
    write_bag(tmp_path / 'b', [trial('x', 'transfer_tube', 0, [0, 0])])  # re-recorded: the last record wins
    records, unscored = load_trials([tmp_path / 'a', tmp_path / 'b'])
    assert unscored == 1 and len(records) == 2
    report = aggregate(records)
    assert report.counts[('x', 'transfer_tube', 'pick')] == (0, 2)
    assert report_json(report)['conditions']['x']['macro_difference_pp'] is None


def test_bad_inputs_fail_clearly(tmp_path, capsys):
    write_bag(tmp_path / 'a', [trial('x', 'lift', 0, [1]), {**trial('x', 'lift', 1, [1]), 'stages': ['grab']}])
    records_error = None
    try:
        aggregate(load_trials([tmp_path / 'a'])[0])
    except BagError as exc:
        records_error = str(exc)
    assert records_error and "has stages ['grab'], other trials ['pick']" in records_error
    with BagWriter(tmp_path / 'bad') as bag:  # two stages, one result
        bag.write(TRIAL_TOPIC, new_message(TRIAL_RESULT, episode_id='e1', task='transfer_tube', condition='x',
                                           stages=['pick', 'insert'], stage_success=np.array([True]), scored=True), 1)
    with pytest.raises(BagError, match=r"bad: /vt/eval/trial: trial 'e1' has 1 stage results for 2 stages"):
        load_trials([tmp_path / 'bad'])
    with BagWriter(tmp_path / 'string') as bag:  # not a TrialResult at all
        bag.write(TRIAL_TOPIC, new_message('std_msgs/msg/String', data='{}'), 1)
    with pytest.raises(BagError, match='/vt/eval/trial at 1 ns is a std_msgs/msg/String, not a vt_msgs/msg/TrialResult'):
        load_trials([tmp_path / 'string'])
    with pytest.raises(BagError, match='no such recording'):
        load_trials([tmp_path / 'missing'])
    assert vt_policy(['eval-report', str(tmp_path / 'missing')]) == 1
    with pytest.raises(ValueError, match='baseline condition'):
        aggregate(load_trials([tmp_path / 'a'])[0][:1], baseline='nope')
