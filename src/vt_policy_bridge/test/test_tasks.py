"""Task presets carry the paper's step budgets and action scales."""

from __future__ import annotations

import pytest

from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.tasks import get_task, load_tasks


def test_paper_budgets_scales_and_stages():
    tasks = load_tasks()
    assert {n: (t.title, t.step_budget, t.action_scale, t.stages) for n, t in tasks.items()} == {
        'lift': ('Lift', 150, 0.8, ('pick',)),
        'transfer_tube': ('Transfer Tube', 400, 0.4, ('pick', 'insert')),
        'put_mug_in_dishwasher': ('Put Mug in Dishwasher', 600, 0.8, ('pull', 'pick', 'place')),
        'plug_charger': ('Plug Charger', 600, 0.6, ('pick', 'insert')),
    }
    assert all(t.prompt for t in tasks.values())


@pytest.mark.parametrize(('text', 'message'), [
    ('lift: {step_budget: 0, action_scale: 0.8, stages: [pick]}', r'lift.step_budget: 0 is not a positive integer'),
    ('lift: {step_budget: 10, action_scale: 3, stages: [pick]}', r'lift.action_scale: 3 is not in \(0, 2\]'),
    ('lift: {step_budget: 10, action_scale: 1, stages: []}', r'lift.stages'),
    ('lift: {step_budget: 10, action_scale: 1, stages: [a, a]}', r'repeats a stage'),
    ('[1, 2]', r'expected a mapping'),
])
def test_bad_task_files(tmp_path, text, message):
    path = tmp_path / 'tasks.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_tasks(path)


def test_unknown_task_lists_the_known_ones():
    with pytest.raises(ConfigError, match='one of lift, transfer_tube'):
        get_task('stack')
