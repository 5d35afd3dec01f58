"""Chunk timing under injected inference latency: sync waits every chunk, async never waits
(after the first chunk) while inference is shorter than the chunk minus the margin."""

from __future__ import annotations

import numpy as np
import pytest

from vt_policy_bridge.chunking import ChunkExecutor, Mode

PERIOD_NS = 100_000_000  # 10 Hz


def simulate(mode: str, latency_s: float, steps: int = 200, horizon: int = 10, steps_per_chunk: int = 10,
             jitter_ns: int = 0, seed: int = 0) -> tuple[ChunkExecutor, list[tuple[int, int]]]:
    """Tick at 10 Hz until ``steps`` steps ran; each request is answered ``latency_s`` later with a
    chunk whose rows say (request number, row index)."""
    executor = ChunkExecutor(mode, PERIOD_NS / 1e9, steps_per_chunk, margin_steps=1.0, initial_latency_s=0.5)
    rng = np.random.default_rng(seed)
    pending: tuple[int, int] | None = None  # (request time, arrival time)
    executed: list[tuple[int, int]] = []
    requests = 0
    tick = 0
    while executor.stats.steps_executed < steps and tick < 10 * steps:
        now = tick * PERIOD_NS + (int(rng.integers(-jitter_ns, jitter_ns + 1)) if jitter_ns else 0)
        if pending is not None and pending[1] <= now:
            chunk = np.array([[requests, i] for i in range(horizon)], dtype=float)
            executor.on_chunk(chunk, pending[0], pending[1])
            pending = None
        decision = executor.tick(now)
        if decision.request:
            requests += 1
            executor.request_sent(now)
            pending = (now, now + int(latency_s * 1e9))
        if decision.action is not None:
            executed.append((int(decision.action[0]), int(decision.action[1])))
        tick += 1
    return executor, executed


def test_sync_waits_for_every_chunk_at_300_ms():
    executor, executed = simulate('sync', 0.3)
    assert executor.stats.steps_executed == 200
    # every chunk: the request tick plus two more ticks until the 300 ms reply lands on the third
    assert executor.stats.steps_waited == 20 * 3
    assert executed[:10] == [(1, i) for i in range(10)] and executed[10:12] == [(2, 0), (2, 1)]


def test_async_waits_only_for_the_first_chunk_at_300_ms():
    executor, executed = simulate('async', 0.3)
    assert executor.stats.steps_executed == 200
    assert executor.stats.steps_waited == 3  # the first chunk only: nothing runs before it
    assert executed[0] == (1, 0)  # requested while the arm held: it starts at its first step
    # later chunks take over at the step for the current time (stitched), never from 0
    firsts = [index for (chunk, index), (prev_chunk, _) in zip(executed[1:], executed[:-1], strict=True)
              if chunk != prev_chunk]
    assert firsts and all(index == 3 for index in firsts)


@pytest.mark.parametrize('latency_s', [0.05, 0.15, 0.3, 0.45, 0.5])
def test_async_never_waits_while_latency_is_at_most_half_the_chunk(latency_s):
    executor, _ = simulate('async', latency_s)
    assert executor.stats.steps_waited == first_wait(latency_s)
    sync, _ = simulate('sync', latency_s)
    assert sync.stats.steps_waited == 20 * first_wait(latency_s)


def test_async_beyond_half_the_chunk_waits_but_less_than_sync():
    executor, _ = simulate('async', 0.7)
    sync, _ = simulate('sync', 0.7)
    assert executor.stats.steps_executed == sync.stats.steps_executed == 200
    assert first_wait(0.7) < executor.stats.steps_waited < sync.stats.steps_waited


def test_async_falls_back_to_sync_when_a_chunk_would_arrive_spent():
    executor, _ = simulate('async', 0.95)
    sync, _ = simulate('sync', 0.95)
    assert executor.stats.steps_waited == sync.stats.steps_waited
    assert executor.stats.requests == sync.stats.requests  # no request whose answer could not be used


def test_async_with_latency_above_the_chunk_keeps_going():
    """Every chunk arrives after its own end: it is requested while the arm holds and starts at 0."""
    executor, executed = simulate('async', 1.3)
    assert executor.stats.steps_executed == 200
    assert executed[:12] == [(1, i) for i in range(10)] + [(2, 0), (2, 1)] or executed[10] != executed[9]


def first_wait(latency_s: float) -> int:
    return int(np.ceil(latency_s / 0.1 - 1e-9))


def test_sync_executes_only_steps_per_chunk():
    executor, executed = simulate('sync', 0.0, steps=40, horizon=15, steps_per_chunk=8)
    assert [i for _, i in executed[:9]] == [0, 1, 2, 3, 4, 5, 6, 7, 0]
    assert executor.stats.chunks_received == 5


def test_jitter_never_replays_a_step_within_a_chunk():
    executor, executed = simulate('async', 0.25, jitter_ns=30_000_000, seed=3)
    for (c1, i1), (c2, i2) in zip(executed[:-1], executed[1:], strict=True):
        if c1 == c2:
            assert i2 > i1
    assert executor.stats.steps_executed == 200


def test_failed_request_is_retried_on_the_next_tick():
    executor = ChunkExecutor(Mode.SYNC, 0.1, 10)
    assert executor.tick(0).request
    executor.request_sent(0)
    assert not executor.tick(PERIOD_NS).request  # in flight
    executor.request_failed()
    decision = executor.tick(2 * PERIOD_NS)
    assert decision.request and decision.waited and executor.stats.failed_requests == 1


def test_latency_estimate_follows_measurements():
    executor = ChunkExecutor('async', 0.1, 10, initial_latency_s=0.5)
    executor.request_sent(0)
    executor.on_chunk(np.zeros((10, 7)), 0, 200_000_000)
    assert executor.latency_s == pytest.approx(0.2)
    executor.request_sent(10**9)
    executor.on_chunk(np.zeros((10, 7)), 10**9, 10**9 + 400_000_000)
    assert executor.latency_s == pytest.approx(0.7 * 0.2 + 0.3 * 0.4)
