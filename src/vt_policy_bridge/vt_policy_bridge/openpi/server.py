"""A threaded openpi-protocol server for test peers and demos (the serving side of the protocol).

It follows openpi's ``WebsocketPolicyServer`` handler step by step: on each connection it sends
the metadata frame first, then for every binary request unpacks the observation, calls the
policy, adds ``server_timing`` (``infer_ms`` of this call, ``prev_total_ms`` of the previous
request cycle) and answers with one binary frame; if the policy raises, it sends the traceback
as a text frame and closes with code 1011 (internal error), as openpi does. A ``GET /healthz``
gets ``200 OK``.

Each connection runs in its own thread (``websockets.sync.server``), so by default requests on
different connections are computed in parallel (as replicas of a model would be); with
``serial=True`` one request is computed at a time across all connections, as openpi's server
does (its asyncio handler calls the policy synchronously, so the event loop, and with it every
other connection, waits). An artificial latency is waited on an event, so
:meth:`PolicyServer.stop` returns promptly even mid-request.
"""

from __future__ import annotations

import http
import logging
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.frames import CloseCode
from websockets.http11 import Request, Response
from websockets.sync.server import Server, ServerConnection, serve

from vt_policy_bridge.errors import ProtocolError
from vt_policy_bridge.openpi.protocol import Packer, unpack_map

_LOG = logging.getLogger('vt.policy.server')

#: ``policy(observation, request_index) -> outputs``; request_index counts from 0 per connection.
PolicyFunction = Callable[[dict[str, Any], int], dict[str, Any]]


class PolicyServer:
    """Serve ``policy`` over openpi's websocket protocol on ``host:port`` (port 0: any free port).

    :param policy: called once per observation with the per-connection request index.
    :param host: bind address; 127.0.0.1 unless the robot PC must reach it.
    :param port: TCP port; 0 picks a free one (read :attr:`port` after :meth:`start`).
    :param metadata: the map sent first on every connection.
    :param latency_s: extra delay before each reply, seconds (inside ``infer_ms``, as a slow model).
    :param serial: compute one request at a time across all connections (openpi's behaviour).
    """

    def __init__(self, policy: PolicyFunction, host: str = '127.0.0.1', port: int = 0,
                 metadata: dict[str, Any] | None = None, latency_s: float = 0.0, serial: bool = False) -> None:
        self._policy = policy
        self._host = host
        self._requested_port = port
        self._metadata = dict(metadata or {})
        self.latency_s = float(latency_s)
        self._server: Server | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._lock = threading.Lock()
        self._compute_lock = threading.Lock() if serial else None
        self.connections = 0
        self.requests = 0

    @property
    def port(self) -> int:
        if self._server is None:
            raise RuntimeError('server not started')
        return int(self._server.socket.getsockname()[1])

    @property
    def uri(self) -> str:
        return f'ws://{self._host}:{self.port}'

    def start(self) -> PolicyServer:
        """Bind and serve in a background thread; returns self."""
        self._stopping.clear()
        self._server = serve(self._handle, self._host, self._requested_port, compression=None, max_size=None,
                             process_request=_health_check, ping_interval=None)
        self._thread = threading.Thread(target=self._server.serve_forever, name='vt-policy-server', daemon=True)
        self._thread.start()
        _LOG.info('policy server on %s', self.uri)
        return self

    def serve_forever(self) -> None:
        """Serve on the calling thread until :meth:`stop` is called from another thread."""
        if self._server is None:
            self._server = serve(self._handle, self._host, self._requested_port, compression=None,
                                 max_size=None, process_request=_health_check, ping_interval=None)
        self._server.serve_forever()

    def wait(self, timeout_s: float) -> bool:
        """Block up to ``timeout_s``; True while the serving thread is still running."""
        if self._thread is None:
            return False
        self._thread.join(timeout_s)
        return self._thread.is_alive()

    def stop(self) -> None:
        """Close the listening socket and every open connection (their clients see it close)."""
        self._stopping.set()
        server, self._server = self._server, None
        if server is not None:
            server.shutdown()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def __enter__(self) -> PolicyServer:
        return self.start() if self._server is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _handle(self, websocket: ServerConnection) -> None:
        with self._lock:
            self.connections += 1
        packer = Packer()
        try:
            websocket.send(packer.pack(self._metadata))
        except ConnectionClosed:
            _LOG.debug('client left before the metadata frame')
            return
        previous_total: float | None = None
        index = 0
        while not self._stopping.is_set():
            try:
                frame = websocket.recv()
                start = time.monotonic()
                if isinstance(frame, str):
                    raise ProtocolError('expected a binary msgpack frame, got text')
                observation = unpack_map(frame, 'observation')
                answer = self._compute(observation, index)
                if answer is None:
                    return
                outputs, infer_s = answer
                timing: dict[str, float] = {'infer_ms': infer_s * 1000.0}
                if previous_total is not None:
                    timing['prev_total_ms'] = previous_total * 1000.0
                outputs['server_timing'] = timing
                websocket.send(packer.pack(outputs))
                previous_total = time.monotonic() - start
                index += 1
                with self._lock:
                    self.requests += 1
            except ConnectionClosed:
                return
            except Exception:  # noqa: BLE001 - like openpi: report any policy failure to the client
                _LOG.warning('policy failed on request %d:\n%s', index, traceback.format_exc())
                try:
                    websocket.send(traceback.format_exc())
                    websocket.close(CloseCode.INTERNAL_ERROR,
                                    'Internal server error. Traceback included in previous frame.')
                except ConnectionClosed:
                    _LOG.debug('client left before the error frame was sent')
                return

    def _compute(self, observation: dict[str, Any], index: int) -> tuple[dict[str, Any], float] | None:
        """The policy's answer after the artificial latency and its compute time in seconds (a
        serial server's queueing excluded, as openpi's ``infer_ms`` excludes it); None when the
        server stops meanwhile."""
        if self._compute_lock is None:
            return self._policy_answer(observation, index)
        with self._compute_lock:
            return self._policy_answer(observation, index)

    def _policy_answer(self, observation: dict[str, Any], index: int) -> tuple[dict[str, Any], float] | None:
        start = time.monotonic()
        if self.latency_s > 0 and self._stopping.wait(self.latency_s):
            return None
        outputs = dict(self._policy(observation, index))
        return outputs, time.monotonic() - start


def _health_check(connection: ServerConnection, request: Request) -> Response | None:
    if request.path == '/healthz':
        return connection.respond(http.HTTPStatus.OK, 'OK\n')
    return None
