"""A callback failing on every message: counted in full, kept and logged in bounded amounts."""

from __future__ import annotations

import gc
import logging
import weakref

import pytest

from vt_msgs_py.typestore import new_message
from vt_runtime.callback_failures import KEEP, CallbackFailures
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import Executor

STRING = 'std_msgs/msg/String'


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_counts_every_failure_keeps_the_first_few() -> None:
    failures = CallbackFailures(keep=3)
    for k in range(10):
        failures.add('subscription /a' if k % 2 else 'timer', ValueError(str(k)))
    assert failures.total == 10
    assert failures.counts == {'timer': 5, 'subscription /a': 5}
    assert [str(exc) for _, exc in failures] == ['0', '1', '2'] and len(failures) == 3
    assert failures[1][0] == 'subscription /a' and [label for label, _ in failures[:2]] == ['timer', 'subscription /a']
    summary = failures.summary(limit=2)
    assert summary[:2] == ['FAILED timer: ValueError: 0', 'FAILED subscription /a: ValueError: 1']
    assert summary[2] == '... and 8 more callback failures (timer: 5, subscription /a: 5)'
    assert not CallbackFailures() and CallbackFailures().summary() == []


def test_logs_the_first_of_each_label_then_one_line_per_period() -> None:
    clock = _Clock()
    failures = CallbackFailures(log_period_s=5.0, clock=clock)
    first = failures.add('timer', ZeroDivisionError('division by zero'))
    assert first is not None and first.first and first.text == 'timer failed: ZeroDivisionError: division by zero'
    other = failures.add('subscription /b', KeyError('x'))
    assert other is not None and other.first  # another callback is not hidden behind the first
    for _ in range(7):
        clock.now += 0.5
        assert failures.add('timer', ZeroDivisionError('division by zero')) is None
    clock.now += 2.0  # 5.5 s after the first line
    again = failures.add('timer', ZeroDivisionError('division by zero'))
    assert again is not None and not again.first
    assert again.text.endswith('(7 more failures of it since the last line, 9 in all)')


class _Frame:
    """Stands for what a failed callback holds: an image, a message."""


def test_a_long_run_does_not_keep_every_failure_alive(caplog: pytest.LogCaptureFixture) -> None:
    ex = Executor()
    ctx = ex.create_context('fragile')
    alive: list[weakref.ref[_Frame]] = []

    def callback(msg: object) -> None:
        frame = _Frame()  # a local of the failing call: its traceback references it
        alive.append(weakref.ref(frame))
        raise ValueError('malformed frame')

    ctx.create_subscription(STRING, '/t', callback, SENSOR_DATA)
    for k in range(200):
        msg = new_message(STRING)
        msg.data = str(k)
        ex.inject('/t', STRING, msg, k + 1)
    with caplog.at_level(logging.ERROR, logger='vt.executor'):
        ex.spin()
    gc.collect()
    assert ex.callback_errors.total == 200 and len(ex.callback_errors) == KEEP
    assert sum(ref() is not None for ref in alive) == KEEP  # the kept ones only
    assert all(ref() is None for ref in alive[KEEP:])
    lines = [r for r in caplog.records if 'malformed frame' in r.getMessage()]
    assert len(lines) == 1 and lines[0].exc_info is not None  # the first, with its traceback; the rest throttled
