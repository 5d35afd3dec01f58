import math
from pathlib import Path

import numpy as np
import pytest

from vt_dataset.acceptance import Acceptance
from vt_dataset.errors import TableError
from vt_dataset.tables import format_table, write_csv
from vt_dataset.taskcorr import PROPERTIES, correlate, correlation_rows, load_delta_table
from vt_dataset.taskstats import STATS_HEADER, EpisodeSummary, stats_rows, task_stats


def ep(task: str, steps: int, grasps: int, contact: list[int] | None, accepted: bool = True) -> EpisodeSummary:
    verdict = Acceptance(accepted, () if accepted else ('x',), grasps, 0, steps, steps)
    return EpisodeSummary(f'{task}-{steps}', task, 'op', 10.0, verdict,
                          None if contact is None else np.asarray(contact, dtype=bool))


def test_demo_statistics_table_hand_computed():
    episodes = [
        ep('cube', 4, 1, [0, 1, 1, 0]),          # 50 % contact, 1 onset
        ep('cube', 6, 3, [1, 0, 1, 0, 1, 1]),    # 66.7 %, 2 onsets (starting in contact is no onset)
        ep('cube', 8, 2, None),                  # no taxels: left out of the contact means
        ep('cube', 100, 0, [0], accepted=False),  # rejected: left out of everything but the count
        ep('tube', 10, 2, [0] * 10),
    ]
    rows = {r.task: r for r in task_stats(episodes)}
    cube = rows['cube']
    assert (cube.n, cube.rejected) == (3, 1)
    assert cube.steps_mean == pytest.approx(6.0)
    assert cube.steps_std == pytest.approx(2.0)          # sample std of 4, 6, 8
    assert (cube.steps_min, cube.steps_max) == (4, 8)
    assert cube.seconds_mean == pytest.approx(0.6) and cube.seconds_std == pytest.approx(0.2)
    assert (cube.seconds_min, cube.seconds_max) == pytest.approx((0.4, 0.8))
    assert cube.grasps_median == 2.0
    assert cube.contact_percent == pytest.approx((50.0 + 200 / 3) / 2)
    assert cube.contact_onsets == pytest.approx(1.5)
    assert rows['tube'].steps_std == 0.0 and rows['tube'].contact_onsets == 0.0
    everything = rows['All']
    assert everything.n == 4 and everything.rejected == 1
    assert everything.steps_mean == pytest.approx(7.0)
    text = format_table(STATS_HEADER, stats_rows(list(rows.values())))
    assert 'cube' in text.splitlines()[2]


def test_correlations_against_a_delta_table(tmp_path: Path):
    lengths = {'a': 10, 'b': 20, 'c': 30, 'd': 40, 'e': 50}
    episodes = [ep(t, n, 1 + (n // 20), [0, 1] * (n // 2)) for t, n in lengths.items()]
    table = tmp_path / 'deltas.csv'
    table.write_text('task,delta,headroom,suite\nA,0.1,0.2,x\nb,0.25,0.4,x\nc,0.2,0.3,y\nd,0.5,0.7,y\ne,0.45,0.6,y\nz,1,1,q\n')
    delta = load_delta_table(table)
    assert delta.lookup('a') == {'delta': 0.1, 'headroom': 0.2}   # case-insensitive; text column skipped
    rows, unmatched = correlate(task_stats(episodes), delta)
    assert unmatched == ['z']
    by = {r.feature: r for r in rows}
    assert list(by) == ['headroom', *PROPERTIES]
    lengths_arr = np.array([10, 20, 30, 40, 50.0])
    deltas = np.array([0.1, 0.25, 0.2, 0.5, 0.45])
    assert by['trajectory length'].raw.r == pytest.approx(float(np.corrcoef(lengths_arr, deltas)[0, 1]))
    assert by['headroom'].partial is None and by['#grasps'].partial is not None
    assert math.isnan(by['%contact'].raw.r)        # every task has 50 % contact: no variance
    out = correlation_rows(rows)
    write_csv(tmp_path / 'c.csv', ('feature', 'n', 'r', 'p', 'partial_r', 'partial_p'), out)
    assert (tmp_path / 'c.csv').read_text().splitlines()[1].startswith('headroom,5,')


def test_delta_table_errors_name_line_and_column(tmp_path: Path):
    bad = tmp_path / 'bad.csv'
    bad.write_text('task,delta\ncube,0.3\ntube,lots\n')
    with pytest.raises(TableError, match=r'bad.csv:3: delta: .lots. is not a number'):
        load_delta_table(bad)
    bad.write_text('name,delta\ncube,1\n')
    with pytest.raises(TableError, match="no 'task' column"):
        load_delta_table(bad)
