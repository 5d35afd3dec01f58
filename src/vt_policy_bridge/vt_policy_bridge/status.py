"""The bridge's ``vt_msgs/BridgeStatus`` message, built from its parts' counters.

Kept out of :mod:`vt_policy_bridge.bridge_node` so the node module stays a list of topics,
services and callbacks; every field of the message is documented in ``BridgeStatus.msg``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from vt_msgs_py.convert import make_header
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.backends.base import RobotBackend
from vt_policy_bridge.messages import BRIDGE_STATUS, counts_fields, nan_if_none
from vt_policy_bridge.safety import REASONS
from vt_policy_bridge.worker import WorkerPool


def bridge_status(stamp_ns: int, state: str, schema: str, backend: str, backend_connected: bool,
                  backend_error: str, episode: Mapping[str, Any], lifetime_interventions: Mapping[str, int],
                  pool: WorkerPool) -> Any:
    """The status message.

    :param stamp_ns: node time, nanoseconds.
    :param state: the bridge's state (``idle``, the episode's state, or ``estopped``).
    :param episode: :meth:`~vt_policy_bridge.episode.Episode.summary` of the current or last episode
        (empty before the first).
    :param lifetime_interventions: reason -> count since the node started.
    :param pool: the inference connections (their clients' counters are summed).
    """
    stats = pool.stats()
    reasons, episode_counts, totals = counts_fields(REASONS, episode.get('interventions', {}), lifetime_interventions)
    round_trip_ms = None if stats.last_round_trip_s is None else stats.last_round_trip_s * 1000.0
    return new_message(
        BRIDGE_STATUS, header=make_header(stamp_ns, ''), state=state, schema=schema, backend=backend,
        backend_connected=backend_connected, backend_error=backend_error,
        episode_id=episode.get('episode_id', ''), task=episode.get('task', ''), prompt=episode.get('prompt', ''),
        condition=episode.get('condition', ''), trial=int(episode.get('trial', -1)),
        end_reason=episode.get('reason', ''), step=int(episode.get('step', 0)),
        step_budget=int(episode.get('step_budget', 0)), steps_waited=int(episode.get('steps_waited', 0)),
        steps_skipped=int(episode.get('steps_skipped', 0)), chunks=int(episode.get('chunks', 0)),
        chunks_discarded=int(episode.get('chunks_discarded', 0)), server_errors=int(episode.get('server_errors', 0)),
        observation_errors=int(episode.get('observation_errors', 0)),
        latency_estimate_ms=float(episode.get('latency_estimate_ms', math.nan)),
        last_hold=episode.get('last_hold', ''), intervention_reasons=reasons, episode_interventions=episode_counts,
        total_interventions=totals, policy_uri=pool.client.config.uri, policy_connections=pool.size,
        policy_connections_open=pool.connected_count, round_trip_ms=nan_if_none(round_trip_ms),
        infer_ms=nan_if_none(stats.last_infer_ms), policy_connects=stats.connects, policy_timeouts=stats.timeouts,
        policy_server_errors=stats.server_errors, policy_last_error=stats.last_error)


class BackendFaults:
    """Which backend error the status shows: a connect/read/command error (``explicit``), or else
    a fault the backend survived (a failing setpoint stream, a disabled service) while its count
    still grows, and for ``show_s`` after it last grew (one old hiccup must not keep diagnostics at ERROR).
    """

    def __init__(self, show_s: float = 5.0) -> None:
        self.show_s = float(show_s)
        self._seen = 0
        self._grew_ns = 0

    def clear(self, backend: RobotBackend) -> None:
        """The backend (re)connected: the faults counted so far were the failed attempts before it."""
        self._seen, self._grew_ns = backend.health().failures, 0

    def shown(self, explicit: str, backend: RobotBackend | None, now_ns: int) -> str:
        if explicit or backend is None:
            return explicit
        health = backend.health()
        if health.failures != self._seen:
            self._seen, self._grew_ns = health.failures, now_ns
        if health.failures and self._grew_ns and now_ns - self._grew_ns <= self.show_s * 1e9:
            return health.last_error
        return ''


def update_diagnostics(diagnostics: Any, msg: Any, backend_failures: int, interventions: int) -> None:
    """The bridge's diagnostics status from its ``BridgeStatus`` ``msg``: ERROR on the e-stop or a backend error."""
    connected = msg.policy_connections_open > 0
    level = 'ERROR' if msg.state == 'estopped' or msg.backend_error else ('OK' if connected else 'WARN')
    diagnostics.update('policy bridge', level, msg.state, {
        'policy_connected': f'{msg.policy_connections_open}/{msg.policy_connections}',
        'backend_error': msg.backend_error, 'backend_failures': backend_failures, 'interventions': interventions,
        'observation_errors': msg.observation_errors, 'server_errors': msg.server_errors})
