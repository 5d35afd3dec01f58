"""The scripted server (``vt-policy serve-scripted``) speaks openpi's protocol to openpi-client's
own ``WebsocketClientPolicy``, answers any observation with the scripted (10, 7) chunk, and
starts over on a new connection."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
from openpi_client.websocket_client_policy import WebsocketClientPolicy

from vt_policy_bridge.errors import PolicyConnectionError, PolicyServerError
from vt_policy_bridge.openpi.client import ClientConfig, PolicyClient
from vt_policy_bridge.openpi.scripted import (
    APPROACH_STEPS,
    GRASP_STEPS,
    LIFT_STEPS,
    scripted_chunk,
    scripted_step,
)
from vt_policy_bridge.openpi.server import PolicyServer


def openpi_client(port: int) -> WebsocketClientPolicy:
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)  # openpi-client's own use of websockets
        return WebsocketClientPolicy('127.0.0.1', port)


def test_openpi_client_gets_metadata_and_scripted_chunks(scripted):
    policy = openpi_client(scripted.port)
    assert policy.get_server_metadata()['action_horizon'] == 10
    chunks = [policy.infer({'observation/state': np.zeros(8), 'prompt': 'x'})['actions'] for _ in range(8)]
    for index, chunk in enumerate(chunks):
        assert chunk.shape == (10, 7) and chunk.dtype == np.float32
        np.testing.assert_array_equal(chunk, scripted_chunk(index))
    policy._ws.close()


def test_any_observation_keys_are_accepted(scripted):
    policy = openpi_client(scripted.port)
    for obs in ({}, {'whatever': np.zeros((3, 3), np.uint8)}, {'observation/exterior_image_1_left': np.zeros((224, 224, 3), np.uint8),
                                                              'observation/joint_position': np.zeros(7), 'prompt': 'p'}):
        reply = policy.infer(obs)
        assert reply['actions'].shape == (10, 7)
        assert reply['server_timing']['infer_ms'] >= 0
    policy._ws.close()


def test_new_connection_starts_the_script_over(scripted):
    first = openpi_client(scripted.port)
    for _ in range(3):
        first.infer({})
    first._ws.close()
    second = openpi_client(scripted.port)
    np.testing.assert_array_equal(second.infer({})['actions'], scripted_chunk(0))
    second._ws.close()


def test_script_is_approach_grasp_lift():
    steps = np.stack([scripted_step(s) for s in range(APPROACH_STEPS + GRASP_STEPS + LIFT_STEPS + 10)])
    approach, grasp = steps[:APPROACH_STEPS], steps[APPROACH_STEPS:APPROACH_STEPS + GRASP_STEPS]
    lift = steps[APPROACH_STEPS + GRASP_STEPS:APPROACH_STEPS + GRASP_STEPS + LIFT_STEPS]
    assert np.all(approach[:, 2] < 0) and np.all(approach[:, 6] == -1)
    assert np.all(grasp[:, :6] == 0) and np.all(grasp[:, 6] == 1)
    assert np.all(lift[:, 2] > 0) and np.all(lift[:, 6] == 1)
    assert np.all(steps[-10:, :6] == 0)
    assert abs(lift[:, 2].sum() + approach[:, 2].sum()) < 1e-6  # lifts back to the start height


def test_latency_is_added_to_every_reply():
    from vt_policy_bridge.openpi.scripted import scripted_server

    with scripted_server(latency_ms=120) as server:
        client = PolicyClient(ClientConfig(port=server.port, infer_timeout_s=2.0))
        client.connect()
        result = client.infer({})
        client.close()
    assert result.round_trip_s >= 0.12 and result.server_timing.infer_ms >= 120


def test_policy_exception_becomes_a_text_frame_like_openpi():
    def broken(obs, index):
        raise ValueError('scripted failure')

    with PolicyServer(broken) as server:
        policy = openpi_client(server.port)
        with pytest.raises(RuntimeError, match='scripted failure'):
            policy.infer({})
        ours = PolicyClient(ClientConfig(port=server.port))
        ours.connect()
        with pytest.raises(PolicyServerError, match='scripted failure'):
            ours.infer({})


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_cli_serve_scripted_subprocess():
    port = _free_port()
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    proc = subprocess.Popen([sys.executable, '-m', 'vt_policy_bridge.cli', 'serve-scripted', '--port', str(port),
                             '--latency-ms', '10'], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)
    try:
        client = PolicyClient(ClientConfig(port=port, connect_timeout_s=1.0, backoff_initial_s=0.05,
                                           backoff_max_s=0.1))
        deadline = time.monotonic() + 15.0
        while not client.connected and time.monotonic() < deadline:
            try:
                client.connect()
            except PolicyConnectionError:  # the subprocess may still be starting
                time.sleep(0.05)
        assert client.connected, 'vt-policy serve-scripted did not come up'
        policy = openpi_client(port)
        np.testing.assert_array_equal(policy.infer({'prompt': 'x'})['actions'], scripted_chunk(0))
        policy._ws.close()
        client.close()
    finally:
        proc.terminate()
        proc.wait(10)
    assert proc.returncode in (0, -15)


def test_cli_rejects_negative_latency():
    from vt_policy_bridge.cli import main

    assert main(['serve-scripted', '--port', '0', '--latency-ms', '-5']) == 2
