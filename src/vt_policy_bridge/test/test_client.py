"""Our bounded client against a server that follows openpi's own handler, including one that
stalls, errors or dies. All on 127.0.0.1; every wait is bounded."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from vt_policy_bridge.errors import PolicyConnectionError, PolicyServerError, PolicyTimeoutError
from vt_policy_bridge.openpi.client import ClientConfig, PolicyClient

OBS = {'observation/image': np.zeros((224, 224, 3), dtype=np.uint8), 'observation/state': np.zeros(8),
       'prompt': 'pick up the cube'}


def make_client(port: int, **kwargs) -> PolicyClient:
    config = dict(connect_timeout_s=2.0, infer_timeout_s=0.5, backoff_initial_s=0.05, backoff_max_s=0.2)
    config.update(kwargs)
    return PolicyClient(ClientConfig(host='127.0.0.1', port=port, **config))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_metadata_first_then_round_trips_with_server_timing(openpi_server):
    openpi_server.metadata = {'policy': 'pi05', 'action_horizon': 10}
    with make_client(openpi_server.port) as client:
        assert client.connect() == {'policy': 'pi05', 'action_horizon': 10}
        first = client.infer(OBS)
        second = client.infer(OBS)
    assert first.outputs['actions'].shape == (10, 7) and first.outputs['actions'].dtype == np.float32
    assert 'server_timing' not in first.outputs
    assert first.server_timing.infer_ms is not None and first.server_timing.prev_total_ms is None
    assert second.server_timing.prev_total_ms is not None
    assert float(second.outputs['actions'][0, 0]) == 2.0  # the server saw both requests
    assert first.request_index == 0 and second.request_index == 1
    received = openpi_server.requests[0]
    assert received['prompt'] == 'pick up the cube'
    np.testing.assert_array_equal(received['observation/image'], OBS['observation/image'])
    assert client.stats.replies == 2 and client.stats.last_round_trip_s is not None


def test_text_frame_is_a_server_error_with_the_traceback(openpi_server):
    openpi_server.behaviour = 'error'
    client = make_client(openpi_server.port)
    client.connect()
    with pytest.raises(PolicyServerError, match='policy exploded on purpose'):
        client.infer(OBS)
    assert not client.connected and client.stats.server_errors == 1


def test_stalled_server_times_out_and_the_connection_is_dropped(openpi_server):
    openpi_server.behaviour = 'stall'
    client = make_client(openpi_server.port, infer_timeout_s=0.3)
    client.connect()
    start = time.monotonic()
    with pytest.raises(PolicyTimeoutError, match='no reply within 300 ms'):
        client.infer(OBS)
    assert time.monotonic() - start < 1.5
    assert not client.connected and client.stats.timeouts == 1
    # a late reply can never be taken for the next request: the next call needs a new connection
    with pytest.raises(PolicyConnectionError, match='not connected'):
        client.infer(OBS)


def test_server_closing_mid_request_is_a_connection_error(openpi_server):
    openpi_server.behaviour = 'close'
    client = make_client(openpi_server.port)
    client.connect()
    with pytest.raises(PolicyConnectionError, match='connection lost'):
        client.infer(OBS)
    assert not client.connected


def test_refused_connect_backs_off_then_reconnects_when_the_server_returns(openpi_server):
    """Real refused connections and a real server; the backoff is read on a clock the test moves."""
    port = free_port()
    now = [1000.0]  # seconds; only the test advances it, so no pause of the machine shifts the windows
    client = PolicyClient(ClientConfig(host='127.0.0.1', port=port, connect_timeout_s=2.0, infer_timeout_s=0.5,
                                       backoff_initial_s=0.2, backoff_max_s=1.0), clock=lambda: now[0])
    start = time.monotonic()
    with pytest.raises(PolicyConnectionError, match='cannot connect'):
        client.connect()
    assert time.monotonic() - start < 1.0  # refused at once, not after the connect timeout
    assert client.backoff_remaining_s() == pytest.approx(0.2)
    with pytest.raises(PolicyConnectionError, match='backing off'):
        client.connect()  # no second dial before the backoff elapsed
    assert client.stats.connect_failures == 1
    now[0] += 0.19
    with pytest.raises(PolicyConnectionError, match='backing off'):
        client.connect()
    # the next failure doubles the wait
    now[0] += 0.02
    with pytest.raises(PolicyConnectionError, match='cannot connect'):
        client.connect()
    assert client.backoff_remaining_s() == pytest.approx(0.4)
    # bring a server up on that port: after the backoff the client connects and works
    openpi_server.stop()
    openpi_server.start(port)
    now[0] += 0.41
    deadline = time.monotonic() + 5.0
    while not client.connected and time.monotonic() < deadline:
        try:
            client.connect()
        except PolicyConnectionError:
            now[0] += 1.0  # past any backoff: the server may need a moment to listen
            time.sleep(0.02)
    assert client.connected
    assert client.infer(OBS).outputs['actions'].shape == (10, 7)
    assert client.backoff_remaining_s() == 0.0


def test_server_that_dies_is_survived_by_reconnecting(openpi_server):
    client = make_client(openpi_server.port)
    client.connect()
    client.infer(OBS)
    port = openpi_server.port
    openpi_server.stop()
    with pytest.raises(PolicyConnectionError):
        client.infer(OBS)
    openpi_server.start(port)
    deadline = time.monotonic() + 5.0
    while not client.connected and time.monotonic() < deadline:
        try:
            client.connect()
        except PolicyConnectionError:
            time.sleep(0.02)
    assert client.infer(OBS).outputs['actions'].shape == (10, 7)
    assert client.stats.connects == 2


def test_a_server_that_never_sends_metadata_hits_the_connect_timeout():
    with socket.socket() as listener:
        listener.bind(('127.0.0.1', 0))
        listener.listen(1)  # accepts TCP but never speaks websocket
        client = make_client(listener.getsockname()[1], connect_timeout_s=0.3)
        start = time.monotonic()
        with pytest.raises(PolicyConnectionError, match='cannot connect'):
            client.connect()
        assert time.monotonic() - start < 2.0


def test_api_key_header_is_sent(openpi_server):
    captured = {}
    original = openpi_server._handler

    async def handler(websocket):
        captured['auth'] = websocket.request.headers.get('Authorization')
        await original(websocket)

    openpi_server._handler = handler
    port = openpi_server.port
    openpi_server.stop()
    openpi_server.start(port)
    client = make_client(port, api_key='secret')
    client.connect()
    assert captured['auth'] == 'Api-Key secret'
    client.close()
