"""The inference workers against a real scripted server: one request per connection at a time,
outcomes in arrival order, errors as outcomes (never raised into the control loop)."""

from __future__ import annotations

import time

import numpy as np

from vt_policy_bridge.errors import PolicyConnectionError
from vt_policy_bridge.openpi.client import ClientConfig, PolicyClient
from vt_policy_bridge.openpi.scripted import scripted_chunk, scripted_server
from vt_policy_bridge.worker import InferenceOutcome, WorkerPool


def clock_ns() -> int:
    return time.monotonic_ns()


def collect(pool: WorkerPool, count: int, timeout_s: float = 5.0) -> list[InferenceOutcome]:
    """Poll (bounded) until ``count`` outcomes arrived."""
    outcomes: list[InferenceOutcome] = []
    deadline = time.monotonic() + timeout_s
    while len(outcomes) < count and time.monotonic() < deadline:
        outcome = pool.poll()
        if outcome is None:
            time.sleep(0.005)
        else:
            outcomes.append(outcome)
    return outcomes


def pool_for(port: int, connections: int) -> WorkerPool:
    config = ClientConfig(port=port, connect_timeout_s=1.0, infer_timeout_s=2.0, backoff_initial_s=0.05,
                          backoff_max_s=0.1)
    return WorkerPool([PolicyClient(config) for _ in range(connections)], clock_ns)


def test_each_connection_takes_one_request_and_outcomes_come_in_arrival_order():
    with scripted_server(latency_ms=150) as server:
        pool = pool_for(server.port, 2)
        pool.start()
        try:
            deadline = time.monotonic() + 5.0
            while pool.connected_count < 2 and time.monotonic() < deadline:
                time.sleep(0.01)
            assert pool.connected_count == 2
            assert pool.submit({'prompt': 'a'}, 1) and pool.submit({'prompt': 'b'}, 2)
            assert pool.busy and not pool.submit({'prompt': 'c'}, 3)  # every connection has one in flight
            outcomes = collect(pool, 2)
        finally:
            pool.stop()
    assert sorted(o.request_ns for o in outcomes) == [1, 2]
    assert outcomes[0].arrival_ns <= outcomes[1].arrival_ns
    for outcome in outcomes:  # each connection runs its own script from the start
        np.testing.assert_array_equal(outcome.result.outputs['actions'], scripted_chunk(0))
        assert outcome.result.round_trip_s >= 0.15
    stats = pool.stats()
    assert (stats.connects, stats.requests, stats.replies) == (2, 2, 2) and stats.last_round_trip_s >= 0.15
    assert server.connections == 2


def test_a_dead_server_is_an_outcome_with_the_error_not_an_exception():
    with scripted_server() as server:
        port = server.port
    pool = pool_for(port, 1)
    pool.start()
    try:
        assert pool.submit({'prompt': 'x'}, 7)
        (outcome,) = collect(pool, 1)
    finally:
        pool.stop()
    assert outcome.request_ns == 7 and outcome.result is None
    assert isinstance(outcome.error, PolicyConnectionError) and not pool.connected


def test_a_server_failing_every_request_is_logged_once_a_second_with_every_failure_an_outcome(caplog):
    """A policy that raises on every request: each request comes back as an error outcome (the
    safety layer counts them), but the worker warned at each one, at the control rate."""
    import logging

    from vt_policy_bridge.failure_log import FAILURE_LOG_PERIOD_S
    from vt_policy_bridge.openpi.server import PolicyServer

    def broken(observation, index):
        raise RuntimeError('CUDA out of memory')

    with PolicyServer(broken) as server, caplog.at_level(logging.WARNING, logger='vt.policy.worker'):
        pool = pool_for(server.port, 1)
        pool.start()
        try:
            outcomes: list[InferenceOutcome] = []
            begin = time.monotonic()
            while time.monotonic() - begin < 1.5 * FAILURE_LOG_PERIOD_S:
                if pool.submit({'prompt': 'a'}, len(outcomes)):
                    outcomes += collect(pool, 1)
        finally:
            pool.stop()
    assert len(outcomes) >= 5 and all(o.error is not None for o in outcomes)  # every failure an outcome
    warned = [r.getMessage() for r in caplog.records if r.name == 'vt.policy.worker']
    assert 2 <= len(warned) <= 3 and warned[0].startswith('inference failed (1 in a row): after ')
    assert 'more time(s) since the last line, before it stopped: PolicyServerError x' in warned[-1]  # told at stop
