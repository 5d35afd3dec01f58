"""QoS profiles as rosbag2 records them (``offered_qos_profiles``), without ROS.

A profile is rosbags' :class:`rosbags.interfaces.Qos` named tuple, so profiles read from any bag
(ours, rosbag2's, rosbags') compare equal and replay tools can copy them through untouched.

rosbag2 stores the publishers' offered profiles twice: as a YAML *string* in each MCAP channel's
``offered_qos_profiles`` metadata, and in ``metadata.yaml``. Jazzy (metadata version 9) writes
policies as strings (``reliable``, ``keep_last``...) and, in ``metadata.yaml``, the profiles as a
YAML list rather than an embedded string; Humble/Iron (version <= 8) wrote the rmw enum integers
inside a string. We write the Jazzy form and read both (rosbags' ``parse_qos`` does the policy
parsing). Durations are ``{sec, nsec}``; rmw's "infinite" is sec 9223372036, nsec 854775807.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from vt_msgs_py.errors import BagError

# RMW_DURATION_INFINITE as rosbag2 serializes it (INT64_MAX nanoseconds split into sec/nsec).
INFINITE = QosTime(9223372036, 854775807)

# Depth of the default profile: DESIGN.md's "our publications are reliable, keep-last 5".
DEFAULT_DEPTH = 5


def make_qos(
    *,
    reliability: str = 'reliable',
    durability: str = 'volatile',
    history: str = 'keep_last',
    depth: int = DEFAULT_DEPTH,
) -> Qos:
    """Build a profile from policy names as ``ros2 topic info -v`` prints them.

    Deadline, lifespan and liveliness lease are infinite and liveliness automatic: what an rclcpp
    or rclpy publisher offers unless told otherwise.

    :param reliability: ``'reliable'``, ``'best_effort'``, ``'system_default'`` or ``'best_available'``.
    :param durability: ``'volatile'``, ``'transient_local'``, ``'system_default'`` or ``'best_available'``.
    :param history: ``'keep_last'``, ``'keep_all'`` or ``'system_default'``.
    :param depth: queue depth in messages (used with ``keep_last``), >= 0.
    :raises ValueError: a policy name is not one rmw knows, or depth is negative.
    """
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise ValueError(f'depth must be an int >= 0, got {depth!r}')
    return Qos(
        history=_policy(QosHistory, 'history', history),
        depth=depth,
        reliability=_policy(QosReliability, 'reliability', reliability),
        durability=_policy(QosDurability, 'durability', durability),
        deadline=INFINITE,
        lifespan=INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=INFINITE,
        avoid_ros_namespace_conventions=False,
    )


def default_qos() -> Qos:
    """The profile a topic gets when the writer is not told one: reliable, volatile, keep-last 5."""
    return make_qos()


def qos_to_list(profiles: Iterable[Qos]) -> list[dict[str, Any]]:
    """Profiles as the YAML list Jazzy's ``metadata.yaml`` (version 9) holds, policies as strings."""
    return dump_qos_v9(list(profiles))


def qos_to_yaml(profiles: Iterable[Qos]) -> str:
    """Profiles as the YAML string of an MCAP channel's ``offered_qos_profiles`` metadata.

    Same layout as rosbag2's ``serialize_rclcpp_qos_vector`` (a block sequence, key order as
    rosbag2 writes it, no trailing newline); an empty list gives ``''`` as rosbag2 does.
    """
    items = qos_to_list(profiles)
    if not items:
        return ''
    return yaml.dump(items, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=2**16).rstrip(
        '\n'
    )


def qos_from_yaml(value: str | Sequence[Any] | None, source: str = 'offered_qos_profiles') -> tuple[Qos, ...]:
    """Parse offered profiles in any form rosbag2 or rosbags ever wrote.

    :param value: a YAML string (channel metadata, metadata.yaml <= v8), an already parsed list
        (metadata.yaml v9), or ``''``/``None`` (no profiles recorded).
    :param source: where the value came from, for the error message (file and field).
    :raises BagError: the value is not YAML or a profile lacks a field.
    """
    if not value:
        return ()
    try:
        return tuple(parse_qos(value))  # type: ignore[arg-type]
    except (ReaderError, KeyError, TypeError, ValueError) as exc:
        raise BagError(f'{source}: not a list of QoS profiles: {exc!r}') from None


def _policy(enum: Any, field: str, name: str) -> Any:
    """Look a policy up by its rmw string name, failing with the valid names."""
    try:
        return enum.__members__[name.upper()]
    except (KeyError, AttributeError):
        valid = ', '.join(sorted(m.lower() for m in enum.__members__ if m != 'UNKNOWN'))
        raise ValueError(f'{field}: {name!r} is not one of {valid}') from None


class _Dumper(yaml.SafeDumper):
    """PyYAML dumper that lays YAML out like yaml-cpp (rosbag2's emitter).

    Block sequences inside mappings are indented by two (yaml-cpp style) instead of PyYAML's
    indentless default, ``None`` is ``~`` and the empty string is ``""``, as in rosbag2's files.
    """

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        """Never indentless: ``key:\\n  - item`` as yaml-cpp writes it."""
        super().increase_indent(flow, False)


def _represent_none(dumper: yaml.SafeDumper, _value: None) -> yaml.ScalarNode:
    return dumper.represent_scalar('tag:yaml.org,2002:null', '~')


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    if value == '':
        return dumper.represent_scalar('tag:yaml.org,2002:str', value, style='"')
    return dumper.represent_scalar('tag:yaml.org,2002:str', value)


_Dumper.add_representer(type(None), _represent_none)
_Dumper.add_representer(str, _represent_str)


def dump_yaml(document: Any) -> str:
    """Dump a document of dicts, lists and scalars in rosbag2's (yaml-cpp's) layout."""
    return yaml.dump(document, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=2**16)
