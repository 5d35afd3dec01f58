"""A step of the system clock on the wall-clock executor: deadlines move with it, nothing freezes or bursts.

Stepping the real system clock needs root and would disturb the whole machine, so the executor is
given the system time plus an offset that the test steps, from inside the graph (a timer), as
NTP, chrony's ``makestep`` or an operator's ``date -s`` would step it under a running graph.
Each run is in a thread with a bound of real time, so a graph frozen by a backward step fails
the test instead of hanging it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

from vt_msgs_py.bag import BagWriter
from vt_msgs_py.typestore import new_message
from vt_runtime.context import SENSOR_DATA
from vt_runtime.executor import CLOCK_STEP_NS, Executor
from vt_runtime.player import Player

HOUR_NS = 3600 * 10**9
T0 = 1_700_000_000_000_000_000


class SteppableClock:
    """The system time plus an offset the test steps (the executor reads it as its system clock)."""

    def __init__(self) -> None:
        self.offset_ns = 0

    def __call__(self) -> int:
        return time.time_ns() + self.offset_ns


def _run_bounded(run: Callable[[], None], executor: Executor, bound_s: float = 10.0) -> float:
    """Run ``run`` on a thread; stop the executor if it is still going after ``bound_s``. Returns seconds taken."""
    begin = time.monotonic()
    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(bound_s)
    if worker.is_alive():
        executor.request_shutdown('test bound')
        worker.join(2.0)
    return time.monotonic() - begin


def _step_at(executor: Executor, clock: SteppableClock, after_s: float, step_ns: int) -> list[int]:
    """Step ``clock`` by ``step_ns`` from a one-shot timer ``after_s`` into the run; returns [system time just after]."""
    ctx = executor.create_context('operator')
    done: list[int] = []

    def step() -> None:
        if not done:
            clock.offset_ns += step_ns
            done.append(clock())

    ctx.create_timer(after_s, step)
    return done


def _ticking(executor: Executor, period_s: float) -> list[int]:
    ctx = executor.create_context('ticker')
    fired: list[int] = []
    ctx.create_timer(period_s, lambda: fired.append(time.monotonic_ns()))
    return fired


def test_a_backward_step_of_an_hour_leaves_timers_on_their_period() -> None:
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    fired = _ticking(executor, 0.02)
    stepped = _step_at(executor, clock, 0.15, -HOUR_NS)
    took = _run_bounded(lambda: executor.spin_for(0.5), executor)
    assert stepped, 'the step never happened'
    assert took < 2.0, f'spin_for(0.5) took {took:.1f} s across the step'
    after = [t for t in fired if t > fired[0] + 200_000_000]  # well past the step
    assert len(after) >= 5, f'the 20 ms timer fired {len(fired)} times in all, {len(after)} after the step'
    assert abs(executor.clock_step_ns + HOUR_NS) < CLOCK_STEP_NS
    executor.shutdown()


def test_a_forward_step_of_an_hour_fires_no_burst() -> None:
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    fired = _ticking(executor, 0.02)
    _step_at(executor, clock, 0.15, HOUR_NS)
    _run_bounded(lambda: executor.spin_for(0.5), executor)
    assert 10 <= len(fired) <= 30, f'{len(fired)} ticks of a 20 ms timer in 0.5 s'
    gaps = [b - a for a, b in zip(fired, fired[1:], strict=False)]
    assert sum(g < 2_000_000 for g in gaps) <= 2, 'ticks came in a burst'
    assert abs(executor.clock_step_ns - HOUR_NS) < CLOCK_STEP_NS
    executor.shutdown()


def test_spin_until_is_bounded_by_real_time_across_a_backward_step() -> None:
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    _step_at(executor, clock, 0.05, -HOUR_NS)
    result: list[bool] = []
    took = _run_bounded(lambda: result.append(executor.spin_until(lambda: False, timeout_s=0.3)), executor)
    assert result == [False] and took < 2.0
    executor.shutdown()


def _bag(folder: Path, count: int, period_ns: int) -> Path:
    with BagWriter(folder) as bag:
        for i in range(count):
            bag.write('/a', new_message('std_msgs/msg/String', data=str(i)), T0 + i * period_ns)
    return folder


def _play_across(step_ns: int, tmp_path: Path) -> tuple[list[tuple[int, int, int]], list[int], Player]:
    """Play 0.6 s of a 50 Hz bag on the wall clock with a step 0.2 s in: (monotonic, stamp, system) per message."""
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    got: list[tuple[int, int, int]] = []
    probe = executor.create_context('probe')
    probe.create_subscription('std_msgs/msg/String', '/a',
                              lambda m: got.append((time.monotonic_ns(), executor.now_ns(), clock())), SENSOR_DATA)
    player = Player(executor, _bag(tmp_path / 'bag', 30, 20_000_000))
    stepped = _step_at(executor, clock, 0.2, step_ns)
    result: list[bool] = []
    _run_bounded(lambda: result.append(player.play(timeout_s=5.0)), executor)
    assert result == [True], 'the player did not finish'
    executor.shutdown()
    return got, stepped, player


def test_a_bag_plays_on_at_its_pace_across_a_step_either_way(tmp_path: Path) -> None:
    for step in (HOUR_NS, -HOUR_NS):
        got, stepped, player = _play_across(step, tmp_path / str(step > 0))
        assert stepped and len(got) == 30 and player.done
        seconds = (got[-1][0] - got[0][0]) / 1e9
        assert 0.5 <= seconds < 1.5, f'step {step / 1e9:+.0f} s: 0.58 s of bag played in {seconds:.2f} s'
        gaps = [b[0] - a[0] for a, b in zip(got, got[1:], strict=False)]
        assert sum(g < 2_000_000 for g in gaps) <= 3, f'step {step / 1e9:+.0f} s: messages came in a burst'
        # after the step, messages carry the new system time, as a live source would stamp them
        late = [(stamp, system) for t, stamp, system in got if system > stepped[0] - 10**9 and t > got[0][0] + 3 * 10**8]
        assert late and all(abs(system - stamp) < 200_000_000 for stamp, system in late)


def test_the_slew_of_ntp_is_not_a_step() -> None:
    """A few hundred ppm (ntpd's and chrony's slew) keeps deadlines where they are."""
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    ctx = executor.create_context('slew')
    ctx.create_timer(0.01, lambda: setattr(clock, 'offset_ns', clock.offset_ns + 5_000))  # 500 ppm
    _ticking(executor, 0.02)
    _run_bounded(lambda: executor.spin_for(0.3), executor)
    assert executor.clock_step_ns == 0
    executor.shutdown()


def test_work_from_other_threads_right_after_a_step_runs_at_once() -> None:
    """A step while the executor sleeps, then a call, a publish and a new timer from outside: none waits the step.

    The first look at the clock after the step may come from that very call (before the executor
    wakes); what it schedules is then on the new clock already and must not be moved again.
    """
    for step in (HOUR_NS, -HOUR_NS):
        late = _work_after_a_step(step)
        assert set(late) == {'called', 'delivered', 'timer', 'step'}, f'step {step / 1e9:+.0f} s: only {late} ran'
        assert late['called'] < 0.3 and late['delivered'] < 0.3 and late['timer'] < 0.4, late
        assert abs(late['step'] - step / 1e9) < CLOCK_STEP_NS / 1e9


def _work_after_a_step(step: int) -> dict[str, float]:
    """Seconds from the outside calls to their running, and the step the executor counted (s)."""
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    probe = executor.create_context('probe')
    publisher = probe.create_publisher('std_msgs/msg/String', '/a', SENSOR_DATA)
    ran: dict[str, int] = {}
    probe.create_subscription('std_msgs/msg/String', '/a', lambda m: ran.setdefault('delivered', time.monotonic_ns()),
                              SENSOR_DATA)
    worker = threading.Thread(target=lambda: executor.spin_for(1.0), daemon=True)
    worker.start()
    time.sleep(0.1)  # the executor waits for work: it has none
    clock.offset_ns += step
    sent = time.monotonic_ns()
    executor.call_soon_threadsafe(lambda: ran.setdefault('called', time.monotonic_ns()))
    publisher.publish(new_message('std_msgs/msg/String', data='after the step'))
    executor.call_soon_threadsafe(lambda: probe.create_timer(0.05, lambda: ran.setdefault('timer', time.monotonic_ns())))
    worker.join(5.0)
    if worker.is_alive():
        executor.request_shutdown('test bound')
        worker.join(2.0)
    late = {name: (t - sent) / 1e9 for name, t in ran.items()}
    late['step'] = executor.clock_step_ns / 1e9
    executor.shutdown()
    return late


def test_vt_graph_run_duration_is_kept_across_a_step_either_way() -> None:
    """``vt-graph run --duration 0.5`` on the wall clock: neither ended by a step forward nor stretched by one back."""
    from vt_runtime.cli.graph_run import RunConfig, _spin

    for step in (HOUR_NS, -HOUR_NS):
        clock = SteppableClock()
        executor = Executor(realtime=True, system_clock=clock)
        _step_at(executor, clock, 0.1, step)
        took = _run_bounded(lambda e=executor: _spin(e, RunConfig(Path('g.yaml'), duration_s=0.5, progress=False), None),
                            executor)
        assert 0.45 <= took < 2.0, f'step {step / 1e9:+.0f} s: a 0.5 s run took {took:.2f} s'
        executor.shutdown()


def test_the_time_and_the_steps_are_read_as_one_pair() -> None:
    """A run's end moves by the steps since it was set: the time it is compared with comes with
    the steps followed up to that reading, not one step more or less."""
    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    now, steps = executor.now_and_clock_steps_ns()
    assert steps == 0 and abs(now - clock()) < 50_000_000
    clock.offset_ns -= HOUR_NS
    now, steps = executor.now_and_clock_steps_ns()  # this reading is the one that notices the step
    assert abs(steps + HOUR_NS) < 1_000_000 and abs(now - clock()) < 50_000_000
    simulated = Executor(start_ns=T0)
    assert simulated.now_and_clock_steps_ns() == (T0, 0)
    executor.shutdown()


def test_rates_stale_statuses_and_silent_topics_count_from_a_step_back(caplog) -> None:
    """After the clock steps back an hour, everything received before lies in the future: rates
    start again, a status not updated again goes STALE and a topic that fell silent is reported
    silent after their usual limits, not an hour later."""
    from vt_runtime.diagnostics import Counters, DiagnosticsPublisher
    from vt_runtime.topic_monitor import TopicMonitorNode

    clock = SteppableClock()
    executor = Executor(realtime=True, system_clock=clock)
    ctx = executor.create_context('driver')
    counters = Counters(ctx.now_ns, window_s=1.0)
    # both publish every 50 ms, as they would (1 s by default): each look after the step counts from it
    diagnostics = DiagnosticsPublisher(ctx, 'pads', period_s=0.05, stale_after_s=0.2)
    monitor = executor.spawn(TopicMonitorNode, 'monitor', parameters={
        'topics': ['/vt/taxels', '/never'], 'types': ['std_msgs/msg/String'] * 2, 'period_s': 0.05,
        'stale_after_s': 0.2})
    publisher = ctx.create_publisher('std_msgs/msg/String', '/vt/taxels', SENSOR_DATA)
    for _ in range(5):
        counters.increment('frames')
        publisher.publish(new_message('std_msgs/msg/String', data='x'))
        executor.spin_for(0.02)
    diagnostics.update('link', 'OK', 'streaming')
    assert counters.rate('frames') > 0 and monitor.summary()['/vt/taxels']['count'] == 5
    assert not any('/never has not published' in m for m in caplog.messages)  # 0.1 s in: not yet
    clock.offset_ns -= HOUR_NS  # the pads fall silent as the clock steps back
    with caplog.at_level('WARNING', logger='vt.monitor'):
        executor.spin_for(0.5)
    assert any('/never has not published' in m for m in caplog.messages)  # counted from the step, not in an hour
    assert counters.rate('frames') == 0.0 and counters.count('frames') == 5
    level, message, _ = diagnostics.statuses()['link']
    assert level == 3 and message.startswith('no update for')  # STALE
    age = monitor.summary()['/vt/taxels']['age_s']
    assert age is not None and 0.2 < age < 5.0, age
    counters.increment('frames')
    assert counters.rate('frames') > 0
    executor.shutdown()
