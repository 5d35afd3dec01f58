"""DiagnosticsPublisher and Counters on the in-process executor's simulated clock."""

from __future__ import annotations

from typing import Any

import pytest

from vt_msgs_py.typestore import deserialize, serialize
from vt_runtime.context import RELIABLE
from vt_runtime.diagnostics import Counters, DiagnosticsPublisher, level_value
from vt_runtime.executor import Executor

START = 1_700_000_000_000_000_000


def _probe(ex: Executor) -> list[Any]:
    got: list[Any] = []
    ex.create_context('probe').create_subscription(
        'diagnostic_msgs/msg/DiagnosticArray', '/diagnostics', got.append, RELIABLE)
    return got


def test_statuses_go_out_together_every_period_with_level_bytes_and_string_values() -> None:
    ex = Executor(start_ns=START)
    got = _probe(ex)
    ctx = ex.create_context('driver', namespace='/vt')
    diagnostics = DiagnosticsPublisher(ctx, 'ttyACM0', period_s=0.5)
    diagnostics.update('serial', 'WARN', '3 CRC errors', {'crc_errors': 3, 'rate': 49.987654321, 'ok': True})
    diagnostics.update('normalization', 'OK', 'baseline ready', {})
    ex.spin_for(1.0)
    assert len(got) == 2
    first = got[0]
    assert first.header.stamp.sec == START // 10**9 and first.header.stamp.nanosec == 500_000_000
    by_name = {s.name: s for s in first.status}
    assert set(by_name) == {'driver: serial', 'driver: normalization'}
    serial = by_name['driver: serial']
    assert serial.level == 1 and serial.hardware_id == 'ttyACM0' and serial.message == '3 CRC errors'
    assert [(kv.key, kv.value) for kv in serial.values] == [('crc_errors', '3'), ('rate', '49.9877'),
                                                            ('ok', 'True')]
    # what goes out must serialize as a real diagnostic_msgs/msg/DiagnosticArray
    again = deserialize(serialize(first), 'diagnostic_msgs/msg/DiagnosticArray')
    assert [s.level for s in again.status] == [s.level for s in first.status]


def test_levels() -> None:
    assert [level_value(x) for x in ('OK', 'warn', 'ERROR', 'STALE', 0, 3)] == [0, 1, 2, 3, 0, 3]
    for bad in ('FATAL', 4, True, None):
        with pytest.raises(ValueError, match='diagnostic level'):
            level_value(bad)  # type: ignore[arg-type]


def test_nothing_is_published_before_a_status_exists_and_stale_statuses_say_so() -> None:
    ex = Executor(start_ns=START)
    got = _probe(ex)
    diagnostics = DiagnosticsPublisher(ex.create_context('cam'), 'd435', period_s=1.0, stale_after_s=1.5)
    ex.spin_for(2.0)
    assert got == []
    diagnostics.update('frames', 'OK', 'streaming')
    ex.spin_for(1.0)
    assert got[-1].status[0].level == 0
    ex.spin_for(2.0)
    stale = got[-1].status[0]
    assert stale.level == 3 and stale.message.startswith('no update for 3.0 s (last: streaming)')


def test_manual_publication_and_cancel() -> None:
    ex = Executor(start_ns=START)
    got = _probe(ex)
    diagnostics = DiagnosticsPublisher(ex.create_context('n'), 'hw', period_s=None)
    diagnostics.update('a', 'ERROR', 'broken')
    ex.spin_for(3.0)
    assert got == []
    diagnostics.publish()
    ex.spin_for(0.1)
    assert len(got) == 1 and got[0].status[0].level == 2
    timed = DiagnosticsPublisher(ex.create_context('m'), 'hw', period_s=0.1)
    timed.update('b', 'OK', 'fine')
    timed.cancel()
    ex.spin_for(1.0)
    assert len(got) == 1
    with pytest.raises(ValueError, match='not positive'):
        DiagnosticsPublisher(ex.create_context('bad'), 'hw', period_s=0.0)


def test_counter_rates_follow_the_node_clock() -> None:
    ex = Executor(start_ns=START)
    ctx = ex.create_context('n')
    counters = Counters(ctx.now_ns, window_s=5.0)
    ctx.create_timer(0.01, lambda: counters.increment('frames'))  # 100 Hz
    ctx.create_timer(0.25, lambda: counters.increment('errors'))  # 4 per second
    ex.spin_for(2.0)
    assert counters.count('frames') == 200
    assert counters.rate('frames') == pytest.approx(100.0, rel=0.02)  # window not yet full: since creation
    ex.spin_for(8.0)
    assert counters.rate('frames') == pytest.approx(100.0, rel=0.02)
    assert counters.rate('errors') == pytest.approx(4.0, abs=1.01 / 5.0)  # within one event per window
    assert counters.snapshot() == {'errors': 40, 'frames': 1000}
    assert counters.as_values()['frames rate'].endswith(' Hz')
    ex.spin_for(6.0)  # the timers still run; now stop them and let the window empty
    ex.shutdown()
    quiet = Executor(start_ns=START)
    clock_ctx = quiet.create_context('q')
    idle = Counters(clock_ctx.now_ns, window_s=1.0)
    idle.increment('x')
    quiet.spin_for(5.0)
    assert idle.rate('x') == 0.0 and idle.count('x') == 1 and idle.rate('never') == 0.0


def test_a_rate_right_after_creation_or_a_step_back_spans_at_least_a_bucket() -> None:
    """One event a millisecond in is not a rate of a thousand per second; nor is one after a step back."""
    now = [START]
    counters = Counters(lambda: now[0], window_s=1.0)  # buckets of 0.1 s
    now[0] += 1_000_000
    counters.increment('frames')
    assert counters.rate('frames') == pytest.approx(10.0)  # one event over one bucket
    for _ in range(20):  # 2 s at 10 Hz: the window is full
        now[0] += 100_000_000
        counters.increment('frames')
    assert counters.rate('frames') == pytest.approx(10.0, rel=0.15)
    now[0] -= 3600 * 10**9  # the clock steps back an hour
    now[0] += 1_000_000
    counters.increment('frames')
    assert counters.rate('frames') == pytest.approx(10.0) and counters.count('frames') == 22
