"""The in-process node logger keeps rclpy's RcutilsLogger rules, so tests fail where the robot would."""

from __future__ import annotations

import logging

import pytest

from vt_runtime.node_logger import NodeLogger


class Clock:
    def __init__(self) -> None:
        self.ns = 0

    def __call__(self) -> int:
        return self.ns


@pytest.fixture
def logged(caplog):
    caplog.set_level(logging.DEBUG, logger='vt.probe')
    return lambda: [r.getMessage() for r in caplog.records if r.name == 'vt.probe']


def test_throttling_is_per_call_site_whatever_the_message_says(logged) -> None:
    """rclpy keys a throttle by its CallerId: a message that carries a count is still one line."""
    clock = Clock()
    log = NodeLogger('probe', clock)
    for k in range(30):  # 3 s at 10 Hz, from one call site
        clock.ns = k * 100_000_000
        log.warning(f'device reset ({k + 1} so far)', throttle_duration_sec=1.0)
    assert logged() == ['device reset (1 so far)', 'device reset (11 so far)', 'device reset (21 so far)']


def test_two_call_sites_throttle_apart(logged) -> None:
    log = NodeLogger('probe', Clock())
    for _ in range(3):
        log.warning('a', throttle_duration_sec=5.0)
        log.warning('b', throttle_duration_sec=5.0)
    assert logged() == ['a', 'b']


def test_a_call_site_keeps_its_severity_and_filters_as_rclpy_demands() -> None:
    log = NodeLogger('probe', Clock())

    def summary(problem: bool) -> None:
        (log.error if problem else log.info)('episode done')  # one call site, two severities

    summary(False)
    with pytest.raises(ValueError, match='severity cannot be changed'):
        summary(True)

    def warn(period: float | None) -> None:
        log.warning('late', throttle_duration_sec=period)

    warn(1.0)
    with pytest.raises(ValueError, match='filters cannot be changed'):
        warn(2.0)
    with pytest.raises(TypeError):
        log.info('x', throttle=1.0)
    with pytest.raises(ValueError, match='RCUTILS_STEADY_TIME'):
        log.info('x', throttle_duration_sec=1.0, throttle_time_source_type='RCUTILS_ROS_TIME')


def test_once_and_skip_first_per_call_site(logged) -> None:
    log = NodeLogger('probe', Clock())
    for k in range(3):
        log.info(f'first {k}', once=True)
        log.info(f'later {k}', skip_first=True)
    assert logged() == ['first 0', 'later 1', 'later 2']


def test_a_keyed_throttle_lets_each_key_through_on_its_own() -> None:
    from vt_runtime.log_throttle import KeyedThrottle

    clock = Clock()
    throttle = KeyedThrottle(clock)
    assert throttle.due('front', 5.0) and throttle.due('side', 5.0) and not throttle.due('front', 5.0)
    clock.ns = 5_000_000_000
    assert throttle.due('front', 5.0) and not throttle.due('front', 5.0)
    assert throttle.due('topic', None) and not throttle.due('topic', None)  # None: once per key
    clock.ns = 1_000_000_000  # the clock stepped back: due again, not silenced for 4 s
    assert throttle.due('front', 5.0)


def test_a_clock_stepped_back_does_not_silence_a_throttled_line(logged) -> None:
    """The real-time executor's clock is the system clock: after it steps back an hour, a throttled
    line stayed silent for that hour."""
    clock = Clock()
    log = NodeLogger('probe', clock)
    clock.ns = 3_600_000_000_000
    for k in range(4):
        log.warning(f'late {k}', throttle_duration_sec=1.0)
        clock.ns = (0 if k == 0 else clock.ns + 1_100_000_000)
    assert logged() == ['late 0', 'late 1', 'late 2', 'late 3']
