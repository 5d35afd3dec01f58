"""A policy client for openpi's websocket protocol that never blocks forever.

openpi-client's ``WebsocketClientPolicy`` waits for the server inside its constructor and its
``infer()`` has no timeout: fine for a benchmark script, not for a robot that must hold when the
network stalls. :class:`PolicyClient` speaks the same protocol (the server sends its metadata
first; requests and replies are msgpack-numpy binary frames; a text frame is the server's error
traceback) over the ``websockets`` sync client, with

* a connect timeout covering TCP, the websocket handshake and the metadata frame;
* an inference timeout; after a timeout the connection is closed, never reused (a late reply
  would otherwise be taken as the answer to the next request);
* reconnection with exponential backoff: :meth:`PolicyClient.connect` refuses to dial again
  before the backoff has elapsed, so a caller polling it cannot hammer a dead server;
* the server's own timing (openpi's ``server_timing``) and the round trip recorded per call.

Example::

    client = PolicyClient(ClientConfig(host='127.0.0.1', port=8000))
    client.connect()
    result = client.infer({'observation/state': np.zeros(8), 'prompt': 'pick up the cube'})
    result.outputs['actions'].shape        # (10, 7)
"""

from __future__ import annotations

import dataclasses
import inspect
import logging
import time
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.sync.client import ClientConnection, connect

from vt_policy_bridge.errors import (
    PolicyConnectionError,
    PolicyServerError,
    PolicyTimeoutError,
    ProtocolError,
)
from vt_policy_bridge.openpi.protocol import Packer, unpack_map

_LOG = logging.getLogger('vt.policy.client')
# websockets >= 15 honours HTTP(S)_PROXY by default; a policy server on the LAN must be dialled
# directly. Older releases (the robot PC may have 13 or 14) have no proxy support to turn off.
_NO_PROXY = {'proxy': None} if 'proxy' in inspect.signature(connect).parameters else {}


@dataclasses.dataclass(frozen=True)
class ClientConfig:
    """Where the server is and how long to wait for it.

    :param host: host name or IP, or a full ``ws://`` URI (then ``port`` may be 0).
    :param port: TCP port (openpi's default is 8000).
    :param api_key: sent as ``Authorization: Api-Key <key>`` when set, as openpi-client does.
    :param connect_timeout_s: TCP + handshake + metadata frame, seconds.
    :param infer_timeout_s: from sending an observation to its reply, seconds.
    :param backoff_initial_s: wait after the first failed connect, seconds.
    :param backoff_max_s: the longest wait between connect attempts, seconds.
    :param backoff_factor: growth of the wait per consecutive failure.
    """

    host: str = '127.0.0.1'
    port: int = 8000
    api_key: str | None = None
    connect_timeout_s: float = 5.0
    infer_timeout_s: float = 2.0
    backoff_initial_s: float = 0.2
    backoff_max_s: float = 5.0
    backoff_factor: float = 2.0

    @property
    def uri(self) -> str:
        base = self.host if self.host.startswith(('ws://', 'wss://')) else f'ws://{self.host}'
        return f'{base}:{self.port}' if self.port else base


class ServerTiming(NamedTuple):
    """openpi's ``server_timing`` map: ``infer_ms`` of this call, ``prev_total_ms`` of the previous one."""

    infer_ms: float | None
    prev_total_ms: float | None


class InferenceResult(NamedTuple):
    """One reply: the outputs (``server_timing`` removed), its timing and the round trip."""

    outputs: dict[str, Any]
    round_trip_s: float
    server_timing: ServerTiming
    request_index: int


@dataclasses.dataclass
class ClientStats:
    """Counters a status topic can show; all monotonically increasing except the last_* fields."""

    connects: int = 0
    connect_failures: int = 0
    requests: int = 0
    replies: int = 0
    timeouts: int = 0
    server_errors: int = 0
    disconnects: int = 0
    last_error: str = ''
    last_round_trip_s: float | None = None
    last_infer_ms: float | None = None
    last_reply_s: float | None = None  # the client's clock when the last reply came


class PolicyClient:
    """A bounded, reconnecting client for one openpi policy server.

    Thread-safety: one thread at a time may call :meth:`connect`/:meth:`infer`/:meth:`close`
    (the bridge owns the client from its inference worker); :attr:`stats` may be read anywhere.

    :param config: server address and timeouts.
    :param clock: monotonic seconds (injectable for tests of the backoff).
    """

    def __init__(self, config: ClientConfig, clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self._clock = clock
        self._conn: ClientConnection | None = None
        self._packer = Packer()
        self._metadata: dict[str, Any] = {}
        self._failures = 0
        self._next_attempt = 0.0
        self._requests_on_connection = 0
        self.stats = ClientStats()

    # --- connection ----------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._conn is not None

    @property
    def metadata(self) -> dict[str, Any]:
        """The server's metadata frame of the current (or last) connection."""
        return dict(self._metadata)

    def backoff_remaining_s(self) -> float:
        """Seconds until :meth:`connect` will dial again (0 when it may dial now)."""
        return max(0.0, self._next_attempt - self._clock())

    def connect(self) -> dict[str, Any]:
        """Open a connection and read the metadata frame; return the metadata.

        A no-op returning the metadata when already connected.

        :raises PolicyConnectionError: refused, handshake or metadata failed within
            ``connect_timeout_s``, or the backoff after an earlier failure has not elapsed.
        """
        if self._conn is not None:
            return self.metadata
        wait = self.backoff_remaining_s()
        if wait > 0:
            raise PolicyConnectionError(f'{self.config.uri}: backing off, next attempt in {wait:.2f} s '
                                        f'(last error: {self.stats.last_error})')
        deadline = self._clock() + self.config.connect_timeout_s
        headers = {'Authorization': f'Api-Key {self.config.api_key}'} if self.config.api_key else None
        conn: ClientConnection | None = None
        try:
            conn = connect(self.config.uri, compression=None, max_size=None, additional_headers=headers,
                           open_timeout=self.config.connect_timeout_s, close_timeout=1.0, ping_interval=None,
                           **_NO_PROXY)
            # we own the connection's lifetime (close() exits it); entering marks that for websockets >= 17
            conn = conn.__enter__()
            frame = conn.recv(timeout=max(0.01, deadline - self._clock()))
            if isinstance(frame, str):
                raise PolicyServerError(f'server sent an error instead of metadata:\n{frame}')
            metadata = unpack_map(frame, 'metadata frame')
        except (OSError, TimeoutError, InvalidHandshake, InvalidURI, ConnectionClosed, PolicyServerError) as exc:
            if conn is not None:
                conn.close()
            self._note_connect_failure(exc)
            raise PolicyConnectionError(f'{self.config.uri}: cannot connect: {_describe(exc)}') from exc
        self._conn, self._metadata = conn, metadata
        self._failures = 0
        self._requests_on_connection = 0
        self.stats.connects += 1
        _LOG.info('connected to %s, metadata %s', self.config.uri, _short(metadata))
        return self.metadata

    def _note_connect_failure(self, exc: BaseException) -> None:
        self._failures += 1
        self.stats.connect_failures += 1
        self.stats.last_error = _describe(exc)
        delay = min(self.config.backoff_max_s,
                    self.config.backoff_initial_s * self.config.backoff_factor ** (self._failures - 1))
        self._next_attempt = self._clock() + delay

    def close(self) -> None:
        """Close the connection (idempotent); the next :meth:`connect` dials without backoff."""
        conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()
            self.stats.disconnects += 1

    def _drop(self, exc: BaseException) -> None:
        """Close after a failed request and arm the backoff, as after a failed connect."""
        self.close()
        self._note_connect_failure(exc)

    # --- inference ------------------------------------------------------------------------------
    def infer(self, observation: Mapping[str, Any], timeout_s: float | None = None) -> InferenceResult:
        """Send one observation and wait (bounded) for its reply.

        :param observation: openpi observation keys -> numpy arrays, strings or numbers.
        :param timeout_s: overrides ``infer_timeout_s`` for this call, seconds.
        :raises PolicyConnectionError: not connected (call :meth:`connect`) or the link closed.
        :raises PolicyTimeoutError: no reply in time; the connection has been dropped.
        :raises PolicyServerError: the server answered with a text frame (its traceback) or garbage.
        """
        conn = self._conn
        if conn is None:
            raise PolicyConnectionError(f'{self.config.uri}: not connected')
        limit = self.config.infer_timeout_s if timeout_s is None else timeout_s
        payload = self._packer.pack(dict(observation))
        self.stats.requests += 1
        start = self._clock()
        try:
            conn.send(payload)
            frame = conn.recv(timeout=limit)
        except TimeoutError as exc:
            self.stats.timeouts += 1
            self._drop(exc)
            raise PolicyTimeoutError(f'{self.config.uri}: no reply within {limit * 1000:.0f} ms '
                                     f'(request {self._requests_on_connection} on this connection)') from None
        except (ConnectionClosed, OSError) as exc:
            self._drop(exc)
            raise PolicyConnectionError(f'{self.config.uri}: connection lost: {_describe(exc)}') from exc
        round_trip = self._clock() - start
        index = self._requests_on_connection
        self._requests_on_connection += 1
        if isinstance(frame, str):
            self.stats.server_errors += 1
            self._drop(PolicyServerError('server error frame'))
            raise PolicyServerError(f'error in inference server:\n{frame}')
        try:
            outputs = unpack_map(frame, 'reply')
        except ProtocolError as exc:
            self.stats.server_errors += 1
            self._drop(exc)
            raise
        timing = _server_timing(outputs.pop('server_timing', None))
        self.stats.replies += 1
        self.stats.last_round_trip_s = round_trip
        self.stats.last_infer_ms = timing.infer_ms
        self.stats.last_reply_s = start + round_trip
        return InferenceResult(outputs, round_trip, timing, index)

    def __enter__(self) -> PolicyClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _server_timing(value: Any) -> ServerTiming:
    if not isinstance(value, dict):
        return ServerTiming(None, None)

    def number(key: str) -> float | None:
        item = value.get(key)
        return float(item) if isinstance(item, (int, float)) else None

    return ServerTiming(number('infer_ms'), number('prev_total_ms'))


def _describe(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return f'{type(exc).__name__}: {text}' if type(exc).__name__ not in text else text


def _short(metadata: Mapping[str, Any]) -> str:
    text = repr(dict(metadata))
    return text if len(text) < 200 else text[:197] + '...'
