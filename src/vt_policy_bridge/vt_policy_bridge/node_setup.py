"""Turning the bridge node's parameters into its parts (schema, kinematics, backend, limits, clients,
each episode's executor and decoder), and preparing its process for the control timer (:func:`prepare_process`).

Kept apart from :mod:`vt_policy_bridge.bridge_node` so that the node module stays a readable
list of topics, services and callbacks, and so the CLI and the benchmark build the very same
parts from the same parameter values.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.actions import ActionDecoder
from vt_policy_bridge.backends import BackendOptions, RobotBackend, backend_class, make_backend
from vt_policy_bridge.backends.streaming import StreamLimit
from vt_policy_bridge.chunking import ChunkExecutor
from vt_policy_bridge.episode import Episode, EpisodeConfig, EpisodeListener
from vt_policy_bridge.kinematics import EeKinematics
from vt_policy_bridge.observation import ObservationBuilder
from vt_policy_bridge.openpi.client import ClientConfig
from vt_policy_bridge.safety import SafetyLayer, SafetyLimits
from vt_policy_bridge.schemas import ObservationSchema, load_schema
from vt_policy_bridge.worker import WorkerPool


def parse_overrides(entries: list[str], field: str) -> dict[str, str]:
    """``['observation/image=/vt/tac_view', ...]`` -> ``{key: topic}``."""
    out: dict[str, str] = {}
    for entry in entries:
        key, sep, value = entry.partition('=')
        if not sep or not key.strip() or not value.strip():
            raise ConfigError('bridge_node parameters', field, f'{entry!r} is not key=topic')
        out[key.strip()] = value.strip()
    return out


def build_schema(schema: str, image_topics: list[str]) -> ObservationSchema:
    return load_schema(schema).with_image_topics(parse_overrides(image_topics, 'image_topics'))


def check_backend_takes(schema: ObservationSchema, backend: str) -> None:
    """Refuse, at node start, a schema whose actions the backend cannot execute.

    Otherwise every step of a ``joint_velocity`` schema (DROID) on ``xarm_sdk``/``xarm_ros2``
    would fail in the control loop, the arm never moving while the episode "runs".
    """
    if schema.action.kind == 'ee_delta' or backend_class(backend).supports_joint_targets:
        return
    raise ConfigError('bridge_node parameters', 'schema',
                      f'schema {schema.name!r} sends {schema.action.kind} actions (joint targets), which backend '
                      f'{backend!r} cannot execute: use a backend that takes joint targets (dry_run, sim) or an '
                      'ee_delta schema')


def delta_reference(value: str, action_kind: str) -> str:
    """The ``delta_reference`` an episode uses: ``auto`` is ``measured`` for ``joint_velocity`` actions
    (DROID adds each joint delta to the measured joints, ``joint_delta + get_joint_positions()``)
    and ``commanded`` for ``ee_delta`` ones (the paper's deltas chain from the last target)."""
    if value != 'auto':
        return value
    return 'measured' if action_kind == 'joint_velocity' else 'commanded'


def build_episode(p: Any, config: EpisodeConfig, schema: ObservationSchema, period_s: float,
                  builder: ObservationBuilder, safety: SafetyLayer, worker: WorkerPool,
                  listener: EpisodeListener) -> Episode:
    """One episode, with its chunk executor (the execution mode and latency parameters, one chunk in
    flight per policy connection) and its action decoder (the task's action scale)."""
    executor = ChunkExecutor(p.execution_mode, period_s, schema.action.steps_per_chunk, p.async_margin_steps,
                             p.initial_latency_s, max_in_flight=worker.size)
    decoder = ActionDecoder(schema.action, config.task.action_scale, p.arm_joints)
    return Episode(config, schema, builder, decoder, executor, safety, worker, listener)


def build_kinematics(urdf_text: str, source: str, p: Any) -> EeKinematics:
    return EeKinematics(urdf_text, source, base_frame=p.base_frame, ee_frame=p.ee_frame, arm_joints=p.arm_joints)


def safety_limits(p: Any) -> SafetyLimits:
    if len(p.workspace_min) != 3 or len(p.workspace_max) != 3:
        raise ConfigError('bridge_node parameters', 'workspace_min/max', 'need three values each (x, y, z metres)')
    try:
        return SafetyLimits(tuple(p.workspace_min), tuple(p.workspace_max), p.max_step_translation_m,
                            p.max_step_rotation_rad, p.max_step_joint_rad, p.joint_margin_rad)
    except ValueError as exc:
        raise ConfigError('bridge_node parameters', 'safety limits', str(exc)) from None


def client_config(p: Any) -> ClientConfig:
    """The client of the primary server (``policy_host``:``policy_port``)."""
    return client_configs(p)[0]


def parse_endpoint(entry: str, field: str) -> tuple[str, int]:
    """``'host:port'`` or ``'ws://host:port'`` -> (host, port); a ws:// URI is kept whole (port 0)."""
    text = entry.strip()
    if text.startswith(('ws://', 'wss://')):
        return text, 0
    host, sep, port = text.rpartition(':')
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError('bridge_node parameters', field, f'{entry!r} is not host:port')
    return host, int(port)


def client_configs(p: Any) -> list[ClientConfig]:
    """One client per connection (``policy_connections``), round robin over the endpoints."""
    endpoints = [(p.policy_host, p.policy_port)] + [parse_endpoint(e, 'policy_endpoints') for e in p.policy_endpoints]
    if p.policy_connections > 1 and p.execution_mode != 'async':
        raise ConfigError('bridge_node parameters', 'policy_connections',
                          f'{p.policy_connections} connections need execution_mode async (sync has one request '
                          'in flight)')
    return [ClientConfig(host=host, port=port, api_key=p.policy_api_key or None,
                         connect_timeout_s=p.connect_timeout_s, infer_timeout_s=p.infer_timeout_s,
                         backoff_max_s=p.backoff_max_s)
            for host, port in (endpoints[i % len(endpoints)] for i in range(p.policy_connections))]


def backend_settings(p: Any) -> dict[str, Any]:
    """The backend-specific settings from the node's parameters."""
    if p.backend == 'xarm_sdk':
        return {'ip': p.xarm_ip, 'mode': p.xarm_mode, 'servo_rate_hz': p.servo_rate_hz}
    if p.backend == 'xarm_ros2':
        return {'namespace': p.xarm_ros2_namespace, 'rotation': p.xarm_ros2_rotation,
                'servo_rate_hz': min(p.servo_rate_hz, 100.0), 'joint_states_topic': p.joint_states_topic}
    return {}


def build_backend(p: Any, period_s: float, clock_ns: Callable[[], int], kinematics: EeKinematics | None,
                  ctx: Any) -> RobotBackend:
    initial = None
    if p.dry_run_initial_joints:
        if len(p.dry_run_initial_joints) != len(p.arm_joints):
            raise ConfigError('bridge_node parameters', 'dry_run_initial_joints',
                              f'{len(p.dry_run_initial_joints)} values for {len(p.arm_joints)} arm joints')
        initial = dict(zip(p.arm_joints, p.dry_run_initial_joints, strict=True))
    limit = StreamLimit.from_steps(p.max_step_translation_m, p.max_step_rotation_rad, period_s)
    options = BackendOptions(clock_ns=clock_ns, arm_joints=tuple(p.arm_joints), period_s=period_s,
                             settings=backend_settings(p), kinematics=kinematics, ctx=ctx, initial_joints=initial,
                             stream_limit=limit)
    return make_backend(p.backend, options)


#: GIL switch interval of the bridge process, seconds (Python's default is 5 ms).
SWITCH_INTERVAL_S = 0.0005


def prepare_process() -> None:
    """Make the process fit for a 10 Hz control timer that must fire within a few milliseconds.

    * Everything long-lived is imported first and then frozen out of the garbage collector
      (``gc.freeze()``): a full collection over Pinocchio, numpy and rclpy objects would otherwise
      stall the timer for tens of milliseconds now and then (52 ms measured).
    * The GIL switch interval drops from 5 ms to 0.5 ms: while the inference worker packs an
      observation or a websocket thread copies a frame, the timer's thread waited up to a full
      interval for the GIL; with 5 ms, half of the benchmark's async runs on the loaded 2-core
      machine had a p99 tick error over 5 ms (up to 23 ms), with 0.5 ms none did (0.5-4.8 ms).
    """
    import gc
    import sys
    from importlib import import_module

    for module in ('pinocchio', 'PIL.Image', 'websockets.sync.client', 'vt_overlay.kinematics'):
        import_module(module)
    from vt_msgs_py.typestore import typestore

    typestore()
    gc.collect()
    gc.freeze()
    sys.setswitchinterval(SWITCH_INTERVAL_S)
