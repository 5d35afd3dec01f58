"""Characterization on recordings whose responses are known: r = sqrt(9) * a for readings of a on one axis."""

from pathlib import Path

import cv2
import numpy as np
import pytest

from vt_dataset.characterize import from_force_topic, from_trials, monotonicity, plot_levels
from vt_dataset.errors import TableError
from vt_dataset.plot import nice_ticks
from vt_msgs_py.bag import BagWriter
from vt_msgs_py.convert import dict_to_joint_state, make_header, numpy_to_taxels
from vt_msgs_py.typestore import new_message

T0 = 1_000_000_000_000


def write_probe(path: Path, levels: list[tuple[float, float]], with_force: bool = False, lead_s: float = 0.0) -> Path:
    """1 s per level at 50 Hz: 9 taxels of the left pad read z = a (+ an offset of 5 on the right pad).

    ``lead_s``: the recording starts that long before the taxels, with a JointState (the arm's
    driver is up before the tactile one).
    """
    with BagWriter(path) as bag:
        if lead_s:
            start = T0 - int(lead_s * 1e9)
            bag.write('/joint_states', dict_to_joint_state({'joint1': 0.0}, start), start)
        k = 0
        for force, a in levels:
            for _ in range(50):
                stamp = T0 + k * 20_000_000
                readings = np.zeros((2, 9, 3))
                readings[0, :, 2] = a + (0.5 if k % 2 else -0.5)     # trial noise: +-0.5
                readings[1, :, 0] = 5.0 + 2 * a
                bag.write('/vt/taxels/raw', numpy_to_taxels(readings, ['left', 'right'], False, stamp), stamp)
                if with_force:
                    wrench = new_message('geometry_msgs/msg/WrenchStamped', header=make_header(stamp, 'ft'))
                    wrench.wrench.force.z = -force
                    bag.write('/ft/wrench', wrench, stamp)
                k += 1
    return path


def test_trials_csv_gives_mean_and_std_per_level(tmp_path: Path):
    write_probe(tmp_path / 'probe', [(0.0, 0.0), (1.0, 10.0), (2.0, 20.0), (3.0, 15.0)])
    rows = ['force_n,bag,start_s,end_s,pad,sensor']
    for i, force in enumerate((0.0, 1.0, 2.0, 3.0)):
        rows.append(f'{force},probe,{i + 0.1},{i + 0.5},left,unit A')
        rows.append(f'{force},probe,{i + 0.5},{i + 0.9},left,unit A')
    (tmp_path / 'trials.csv').write_text('\n'.join(rows) + '\n')
    levels = from_trials(tmp_path / 'trials.csv')
    assert [lv.force_n for lv in levels] == [0.0, 1.0, 2.0, 3.0]
    # each sample's r = 3 * |a +- 0.5|; a window's mean over equal counts of both: 3a (a > 0)
    assert [lv.mean for lv in levels] == pytest.approx([1.5, 30.0, 60.0, 45.0], abs=0.2)
    assert all(lv.n == 2 for lv in levels)
    checks = monotonicity(levels)
    assert not checks[0].monotonic and checks[0].violations == ((2.0, 3.0),)
    assert monotonicity(levels, tolerance=20.0)[0].monotonic
    plot_levels(levels, tmp_path / 'out.png')
    image = cv2.imread(str(tmp_path / 'out.png'))
    assert image.shape == (600, 900, 3) and (image != 255).any()


def test_trial_windows_count_from_the_recordings_first_message_not_the_first_taxel(tmp_path: Path):
    write_probe(tmp_path / 'probe', [(0.0, 0.0), (1.0, 10.0), (2.0, 20.0)], lead_s=1.0)
    # the recording's first second has no taxels: level k lies between k + 1 and k + 2 s
    (tmp_path / 'trials.csv').write_text('force_n,bag,start_s,end_s,pad\n'
                                         '1.0,probe,2.1,2.9,left\n2.0,probe,3.1,3.9,left\n')
    levels = from_trials(tmp_path / 'trials.csv')
    assert [lv.mean for lv in levels] == pytest.approx([30.0, 60.0], abs=0.2)
    (tmp_path / 'early.csv').write_text('force_n,bag,start_s,end_s\n0.0,probe,0.1,0.9\n')
    with pytest.raises(TableError, match='no taxel sample of probe between 0.1 and 0.9 s'):
        from_trials(tmp_path / 'early.csv')


def test_baseline_window_and_force_topic(tmp_path: Path):
    bag = write_probe(tmp_path / 'probe', [(0.0, 0.0), (1.5, 10.0), (3.0, 20.0)], with_force=True)
    (tmp_path / 'trials.csv').write_text('force_n,bag,start_s,end_s,pad,baseline_start_s,baseline_end_s\n'
                                         '1.5,probe,1.0,1.98,right,0.0,0.98\n')
    right = from_trials(tmp_path / 'trials.csv')
    assert right[0].mean == pytest.approx(np.sqrt(9) * 20.0)      # (5 + 2a) - 5 on one axis of 9 taxels
    levels = from_force_topic([bag], '/ft/wrench', bin_n=0.5)
    left = [lv for lv in levels if lv.sensor.endswith('/left')]
    assert [lv.force_n for lv in left] == [0.0, 1.5, 3.0]
    assert [lv.mean for lv in left] == pytest.approx([1.5, 30.0, 60.0])
    assert left[1].std == pytest.approx(1.5, rel=0.02) and left[1].n == 50
    assert all(c.monotonic for c in monotonicity(levels))


def test_nice_ticks():
    assert nice_ticks(0.0, 1.0).tolist() == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    assert nice_ticks(3.0, 97.0).tolist() == [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
