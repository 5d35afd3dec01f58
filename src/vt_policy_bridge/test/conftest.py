"""Shared fixtures: the real xArm7 URDF, kinematics, and openpi-protocol peers on 127.0.0.1."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

#: The project's xArm7 + gripper description (UFACTORY's default kinematics, primitive geometry).
URDF = Path(__file__).resolve().parents[3] / 'config' / 'urdf' / 'xarm7_vt.urdf'


@pytest.fixture(scope='session')
def urdf_path() -> Path:
    assert URDF.exists(), f'{URDF} is missing'
    return URDF


@pytest.fixture(scope='session')
def kinematics(urdf_path: Path) -> Any:
    from vt_policy_bridge.kinematics import EeKinematics

    return EeKinematics.from_file(urdf_path)


class OpenpiStyleServer:
    """A minimal server following openpi's ``WebsocketPolicyServer._handler`` code path.

    Built from openpi's own semantics with openpi-client's packer (not our protocol module):
    metadata first, then unpack -> policy -> add ``server_timing`` -> pack; a policy exception
    sends the traceback as a text frame and closes with 1011. ``behaviour`` changes what the
    policy does per request: ``'ok'``, ``'stall'`` (never answers), ``'error'`` (raises),
    ``'close'`` (drops the connection without answering).
    """

    def __init__(self, metadata: dict[str, Any] | None = None) -> None:
        self.metadata = metadata or {'policy': 'openpi-style'}
        self.behaviour = 'ok'
        self.requests: list[dict[str, Any]] = []
        self.connections = 0
        self.port = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()

    def policy(self, obs: dict[str, Any]) -> dict[str, Any]:
        import numpy as np

        return {'actions': np.full((10, 7), float(len(self.requests)), dtype=np.float32)}

    async def _handler(self, websocket: Any) -> None:
        import traceback

        import websockets
        import websockets.frames
        from openpi_client import msgpack_numpy

        self.connections += 1
        packer = msgpack_numpy.Packer()
        await websocket.send(packer.pack(self.metadata))
        prev_total_time = None
        while True:
            try:
                start_time = time.monotonic()
                obs = msgpack_numpy.unpackb(await websocket.recv())
                self.requests.append(obs)
                infer_time = time.monotonic()
                if self.behaviour == 'stall':
                    await self._stop.wait()  # answers never; returns when the server stops
                if self.behaviour == 'close':
                    await websocket.close()
                    return
                if self.behaviour == 'error':
                    raise RuntimeError('policy exploded on purpose')
                action = self.policy(obs)
                infer_time = time.monotonic() - infer_time
                action['server_timing'] = {'infer_ms': infer_time * 1000}
                if prev_total_time is not None:
                    action['server_timing']['prev_total_ms'] = prev_total_time * 1000
                await websocket.send(packer.pack(action))
                prev_total_time = time.monotonic() - start_time
            except websockets.ConnectionClosed:
                break
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - exactly openpi's server behaviour under test
                await websocket.send(traceback.format_exc())
                await websocket.close(code=websockets.frames.CloseCode.INTERNAL_ERROR,
                                      reason='Internal server error. Traceback included in previous frame.')
                return

    async def _main(self, port: int) -> None:
        import websockets.asyncio.server as server

        self._stop = asyncio.Event()
        async with server.serve(self._handler, '127.0.0.1', port, compression=None, max_size=None) as srv:
            self.port = srv.sockets[0].getsockname()[1]
            self._ready.set()
            await self._stop.wait()

    def start(self, port: int = 0) -> OpenpiStyleServer:
        self._ready.clear()
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_until_complete, args=(self._main(port),), daemon=True)
        self._thread.start()
        assert self._ready.wait(5.0), 'server did not start'
        return self

    def stop(self) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None


@pytest.fixture
def openpi_server() -> Iterator[OpenpiStyleServer]:
    server = OpenpiStyleServer().start()
    yield server
    server.stop()


@pytest.fixture
def scripted() -> Iterator[Any]:
    from vt_policy_bridge.openpi.scripted import scripted_server

    server = scripted_server().start()
    yield server
    server.stop()


def wait_for(predicate: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    """Poll (bounded) until ``predicate()``; for assertions on other threads."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()
