"""Turning the bridge node's parameters into its parts (schema, kinematics, backend, limits).

Kept apart from :mod:`vt_policy_bridge.bridge_node` so that the node module stays a readable
list of topics, services and callbacks, and so the CLI and the benchmark build the very same
parts from the same parameter values.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.backends import BackendOptions, RobotBackend, make_backend
from vt_policy_bridge.kinematics import EeKinematics
from vt_policy_bridge.openpi.client import ClientConfig
from vt_policy_bridge.safety import SafetyLimits
from vt_policy_bridge.schemas import ObservationSchema, load_schema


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
    return ClientConfig(host=p.policy_host, port=p.policy_port, api_key=p.policy_api_key or None,
                        connect_timeout_s=p.connect_timeout_s, infer_timeout_s=p.infer_timeout_s,
                        backoff_max_s=p.backoff_max_s)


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
    options = BackendOptions(clock_ns=clock_ns, arm_joints=tuple(p.arm_joints), period_s=period_s,
                             settings=backend_settings(p), kinematics=kinematics, ctx=ctx, initial_joints=initial)
    return make_backend(p.backend, options)
