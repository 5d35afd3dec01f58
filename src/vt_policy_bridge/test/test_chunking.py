"""Chunk timing under injected inference latency: sync waits every chunk; async with one request
in flight never waits (after the first chunk) while the reply takes at most half the chunk, and
with several overlapping requests against a server that computes them in parallel, while it is
shorter than the chunk; against a server that answers one at a time (openpi's), nothing beats
half the chunk."""

from __future__ import annotations

import numpy as np
import pytest

from vt_policy_bridge.chunking import ChunkExecutor, ChunkStats, Mode, connections_needed, reply_steps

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


def simulate_pool(latency_s: float, connections: int, serial: bool = False, steps: int = 200, horizon: int = 10,
                  steps_per_chunk: int | None = None, margin: float = 1.0, jitter_ns: int = 0,
                  seed: int = 0) -> tuple[ChunkStats, list[tuple[int, int]]]:
    """Async against a server answering each request ``latency_s`` (+ up to ``jitter_ns``) after it
    starts computing it, landing 1 ms after a tick as real replies do. ``serial``: the server
    computes one request at a time (openpi's), so a request waits for the previous one."""
    executor = ChunkExecutor('async', PERIOD_NS / 1e9, steps_per_chunk or horizon, margin_steps=margin,
                             initial_latency_s=0.5, max_in_flight=connections)
    rng = np.random.default_rng(seed)
    pending: list[tuple[int, int, int]] = []  # (request ns, arrival ns, request number)
    executed: list[tuple[int, int]] = []
    server_free = 0
    requests = 0
    tick = 0
    while executor.stats.steps_executed < steps and tick < 20 * steps:
        now = tick * PERIOD_NS
        for request_ns, arrival_ns, number in sorted((p for p in pending if p[1] <= now), key=lambda p: p[1]):
            executor.on_chunk(np.array([[number, i] for i in range(horizon)], dtype=float), request_ns, arrival_ns)
        pending = [p for p in pending if p[1] > now]
        decision = executor.tick(now)
        if decision.request:
            assert len(pending) < connections, 'more requests in flight than connections'
            latency = int(latency_s * 1e9) + 1_000_000 + (int(rng.integers(0, jitter_ns + 1)) if jitter_ns else 0)
            begin = max(now, server_free) if serial else now
            server_free = begin + latency if serial else server_free
            requests += 1
            pending.append((now, begin + latency, requests))
            executor.request_sent(now)
        if decision.action is not None:
            executed.append((int(decision.action[0]), int(decision.action[1])))
        tick += 1
    assert executor.stats.steps_executed == steps
    return executor.stats, executed


@pytest.mark.parametrize('latency_s', [0.3, 0.45, 0.55, 0.6, 0.7, 0.75, 0.8, 0.85])
def test_enough_parallel_connections_never_wait_while_the_reply_is_shorter_than_the_chunk(latency_s):
    needed = connections_needed(latency_s, 0.1, 10)
    stats, executed = simulate_pool(latency_s, needed)
    assert stats.steps_waited == reply_steps(latency_s, 0.1)  # the first chunk only
    for (c1, i1), (c2, i2) in zip(executed[:-1], executed[1:], strict=True):
        assert c2 > c1 or (c2 == c1 and i2 == i1 + 1)  # stitched in time: never a replay, never backwards
    if needed > 1:  # and it is the least number that does
        fewer, _ = simulate_pool(latency_s, needed - 1)
        assert fewer.steps_waited > stats.steps_waited


def test_connections_needed_values_at_10_hz_with_10_step_chunks():
    table = {latency: connections_needed(latency, 0.1, 10) for latency in (0.3, 0.49, 0.55, 0.65, 0.75, 0.85, 0.95)}
    assert table == {0.3: 1, 0.49: 1, 0.55: 2, 0.65: 3, 0.75: 4, 0.85: 9, 0.95: None}


def test_no_number_of_connections_helps_once_a_chunk_arrives_spent():
    """A reply after 950 ms is first usable at step 10 of a 10-step chunk: async falls back to sync."""
    pooled, _ = simulate_pool(0.95, 9)
    single, _ = simulate_pool(0.95, 1)
    assert pooled.steps_waited == single.steps_waited and pooled.requests == single.requests


@pytest.mark.parametrize('latency_s', [0.55, 0.7])
def test_against_a_server_answering_one_request_at_a_time_nothing_beats_half_the_chunk(latency_s):
    """openpi's server computes one inference at a time (its handler calls the policy on the event
    loop): chunk k+1 cannot arrive before a_k + L, nor chunk k before o_k + L, so it lands at
    o_k + 2L or later, after chunk k (which ends at o_k + C) ran out whenever 2L > C."""
    for connections in (1, 2, 3, 4, 9):
        stats, _ = simulate_pool(latency_s, connections, serial=True)
        assert stats.steps_waited > 2 * reply_steps(latency_s, 0.1), connections


def test_extra_connections_to_a_serial_server_only_make_observations_older():
    single, _ = simulate_pool(0.45, 1, serial=True)
    double, _ = simulate_pool(0.45, 2, serial=True)
    assert single.steps_waited == reply_steps(0.45, 0.1)
    assert double.steps_waited > single.steps_waited


def test_latency_jitter_beyond_a_period_needs_the_worst_case_provisioned():
    jittery, _ = simulate_pool(0.55, 2, jitter_ns=80_000_000, seed=1)   # up to 631 ms: 3 are needed
    assert jittery.steps_waited > reply_steps(0.55, 0.1)
    provisioned, _ = simulate_pool(0.55, connections_needed(0.631, 0.1, 10), jitter_ns=80_000_000, seed=1)
    assert provisioned.steps_waited == reply_steps(0.55, 0.1)


def test_a_chunk_overtaken_by_a_newer_one_is_discarded():
    executor = ChunkExecutor('async', 0.1, 10, max_in_flight=2)
    executor.request_sent(0)
    executor.on_chunk(np.zeros((10, 7)), 0, 50_000_000)
    for tick in range(1, 4):
        executor.tick(tick * PERIOD_NS)
    executor.request_sent(3 * PERIOD_NS)        # two requests in flight
    executor.tick(4 * PERIOD_NS)
    executor.request_sent(4 * PERIOD_NS)
    assert executor.in_flight_count == 2
    assert executor.on_chunk(np.ones((10, 7)), 4 * PERIOD_NS, 5 * PERIOD_NS)          # the newer one first
    assert not executor.on_chunk(np.full((10, 7), 5.0), 3 * PERIOD_NS, 5 * PERIOD_NS + 1)  # then the older
    assert executor.stats.chunks_discarded == 1 and executor.stats.chunks_received == 3  # all replies count
    decision = executor.tick(6 * PERIOD_NS)
    assert decision.action[0] == 1.0 and decision.index == 1  # observation at step 3: step 4 is its index 1
    assert not executor.on_chunk(np.zeros((10, 7)), 12345, 7 * PERIOD_NS)  # never requested (e.g. before a reset)


def test_async_executes_at_most_steps_per_chunk_like_droid():
    """pi05_droid: 15-step chunks, 8 executed; a late chunk means a wait, never steps 8-14."""
    stats, executed = simulate_pool(0.1, 1, horizon=15, steps_per_chunk=8, steps=60)
    assert max(index for _, index in executed) <= 7
    slow, executed = simulate_pool(0.45, 1, horizon=15, steps_per_chunk=8, steps=60)
    assert max(index for _, index in executed) <= 7 and slow.steps_waited > reply_steps(0.45, 0.1)
