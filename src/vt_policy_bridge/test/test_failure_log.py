"""FailureStreak: every failure counted, the log told of each kind of failure, never flooded."""

from __future__ import annotations

import logging

import pytest

from vt_policy_bridge.failure_log import FAILURE_LOG_PERIOD_S, NEW_KIND_GAP_S, FailureStreak

_LOG = logging.getLogger('vt.test.failure_log')


@pytest.fixture
def lines(caplog):
    caplog.set_level(logging.INFO, logger=_LOG.name)
    return lambda: [(r.levelname, r.getMessage()) for r in caplog.records if r.name == _LOG.name]


def test_a_repeated_failure_is_logged_first_and_then_once_a_period_with_what_came_between(lines):
    streak = FailureStreak(_LOG, 'servo setpoint')
    for k in range(250):  # 2.5 s at 100 Hz
        streak.failed(k * 0.01, 'code 1', 'code 1')
    assert streak.count == 250
    assert lines() == [
        ('WARNING', 'servo setpoint failed (1 in a row): code 1'),
        ('WARNING', 'servo setpoint failed (101 in a row; since the last line: code 1 x99): code 1'),
        ('WARNING', 'servo setpoint failed (201 in a row; since the last line: code 1 x99): code 1'),
    ]
    streak.succeeded()
    assert lines()[-1] == ('INFO', 'servo setpoint goes through again, after 250 failed in a row') and streak.count == 0


def test_another_kind_of_failure_in_a_streak_is_logged_at_once(lines):
    """ret 9 among ret 1s: the status shows only the newest error, so the log must name it (and
    the change back, once the gap has passed)."""
    streak = FailureStreak(_LOG, '/xarm/set_servo_cartesian_aa')
    for k in range(40):
        streak.failed(k * 0.01, 'ret 9' if k == 20 else 'ret 1')
    logged = [m for _, m in lines()]
    assert logged[:2] == [
        '/xarm/set_servo_cartesian_aa failed (1 in a row): ret 1',
        '/xarm/set_servo_cartesian_aa failed (21 in a row; since the last line: ret 1 x19): ret 9',
    ]
    assert len(logged) == 3 and logged[2].endswith('): ret 1')  # back to ret 1, NEW_KIND_GAP_S after


def test_kinds_alternating_faster_than_the_gap_are_summed_up_not_each_logged(lines):
    streak = FailureStreak(_LOG, 'x')
    steps = int(FAILURE_LOG_PERIOD_S / 0.01)
    for k in range(steps):
        streak.failed(k * 0.01, f'ret {1 + k % 2}')
    assert len(lines()) <= FAILURE_LOG_PERIOD_S / NEW_KIND_GAP_S + 1
    assert all('ret 1 x' in m and 'ret 2 x' in m for _, m in lines()[1:])  # each line sums up both kinds


def test_a_clock_stepped_back_does_not_silence_the_log(lines):
    """The node clock (ROS time) can step back 1000 s: the next failure is logged at once."""
    streak = FailureStreak(_LOG, 'x')
    streak.failed(2000.0, 'ret 1')
    streak.failed(1000.0, 'ret 1')
    streak.failed(1000.5, 'ret 1')
    streak.failed(1001.0, 'ret 1')
    assert [m for _, m in lines()] == ['x failed (1 in a row): ret 1', 'x failed (2 in a row): ret 1',
                                        'x failed (4 in a row; since the last line: ret 1 x1): ret 1']


def test_intermittent_failures_are_throttled_too(lines):
    """Every other setpoint refused for 2 s: a streak of one each time, still about a line a second."""
    streak = FailureStreak(_LOG, 'x')
    for k in range(200):
        if k % 2:
            streak.succeeded()
        else:
            streak.failed(k * 0.01, 'ret 1')
    warned = [m for level, m in lines() if level == 'WARNING']
    assert len(warned) == 2 and 'since the last line: ret 1 x49' in warned[1]
    assert len(lines()) <= 4  # and one "goes through again" per logged streak


def test_failures_between_lines_are_told_once_the_calls_go_through_again(lines):
    """ret 9 10 ms after a logged ret 1, then successes; or 70 refusals right after a logged one:
    without a later failure line, the successes tell them (once due)."""
    streak = FailureStreak(_LOG, 'x')
    streak.failed(0.0, 'ret 1')
    streak.failed(0.01, 'ret 9')  # within NEW_KIND_GAP_S: not logged yet
    for k in range(2, 120):
        streak.succeeded(k * 0.01)
    assert [m for _, m in lines()] == ['x failed (1 in a row): ret 1', 'x goes through again, after 2 failed in a row',
                                        'x failed 1 more time(s) since the last line: ret 9 x1']
    other = FailureStreak(_LOG, 'y')
    other.failed(0.0, 'ret 1')
    other.succeeded(0.01)
    for k in range(2, 72):
        other.failed(k * 0.01, 'ret 1')
    for k in range(72, 150):
        other.succeeded(k * 0.01)
    assert [m for _, m in lines()][-1] == 'y failed 70 more time(s) since the last line: ret 1 x70'


def test_failures_still_untold_when_the_caller_stops_are_told_by_close(lines):
    """A burst right before a recorder closes or a stream stops: no later call brings their line."""
    streak = FailureStreak(_LOG, 'x')
    streak.close()
    assert lines() == []  # nothing failed: nothing to say
    for k in range(40):
        streak.failed(k * 0.01, 'ret 1' if k < 30 else 'ret 9')
    told = len(lines())
    streak.close()
    assert len(lines()) == told + 1
    assert lines()[-1][1].startswith('x failed ') and 'more time(s) since the last line, before it stopped: ' in lines()[-1][1]
    streak.close()
    assert len(lines()) == told + 1  # told once


def test_the_level_is_the_callers(lines):
    streak = FailureStreak(_LOG, 'recording to /tmp/ep', logging.ERROR)
    streak.failed(0.0, 'disk full')
    assert lines() == [('ERROR', 'recording to /tmp/ep failed (1 in a row): disk full')]


def test_the_episode_recorder_counts_every_refused_message_and_logs_a_line_a_second(tmp_path, caplog):
    """A bag that refuses every message (here: each one's stamp) used to log an ERROR per message,
    30-50 a second in the bridge; every one is still counted."""
    import numpy as np

    from vt_policy_bridge.recorder import EpisodeRecorder

    recorder = EpisodeRecorder(tmp_path / 'episode')
    with caplog.at_level(logging.ERROR, logger='vt.policy.recorder'):
        for _ in range(300):
            recorder.action(np.zeros(7), -1)  # a negative log time: refused by the bag
        recorder.close()
    assert recorder.write_errors == 300 and recorder.messages == 0
    errors = [r.getMessage() for r in caplog.records if r.name == 'vt.policy.recorder']
    assert 2 <= len(errors) <= 3 and errors[0].startswith(f'recording to {tmp_path / "episode"} failed (1 in a row): ')
    # the failures after the last line are told when the recording closes, not lost with it
    assert 'before it stopped' in errors[-1]
    if len(errors) == 2:  # no once-a-second line in between: the close tells the 299 others
        assert errors[-1].startswith(f'recording to {tmp_path / "episode"} failed 299 more time(s)')
