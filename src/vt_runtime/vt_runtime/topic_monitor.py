"""topic_monitor: rates and ages of a few topics on ``/diagnostics``, so a graph says what it hears.

Subscribes (best effort, so it matches any publisher):
    each entry of ``topics`` with the type at the same index of ``types``.
Publishes:
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): one status per topic, named
    ``'<node>: topic <resolved name>'``: OK while messages arrive, WARN when the topic has been
    silent for more than ``stale_after_s`` (or never published); values: count, rate, age.
Parameters: see :class:`Params` (and the package README).

The replay demo runs it on the sample recording; on the robot
``ros2 run vt_runtime topic_monitor --ros-args -p topics:="[/joint_states]" -p types:="[sensor_msgs/msg/JointState]"``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from vt_msgs_py.errors import ConfigError
from vt_runtime.context import SENSOR_DATA, NodeContext
from vt_runtime.diagnostics import Counters, DiagnosticsPublisher
from vt_runtime.log_throttle import KeyedThrottle
from vt_runtime.params import declare_params, param


@dataclasses.dataclass(frozen=True)
class Params:
    # the topics to watch; relative names resolve under the node namespace, and remaps apply
    topics: list[str] = param(['/joint_states', '/vt/taxels'], 'topics to watch')
    # the type of each topic, in the same order
    types: list[str] = param(['sensor_msgs/msg/JointState', 'vt_msgs/msg/TaxelArray'],
                             'message type of each entry of topics, same order')
    # how often the report goes out on /diagnostics
    period_s: float = param(1.0, 'report period, seconds of the node clock', range=(0.01, 60.0))
    # a topic silent for longer than this is WARN
    stale_after_s: float = param(1.0, 'silence after which a topic is reported WARN, seconds', range=(0.0, 3600.0))
    # the window of the rate estimate
    window_s: float = param(5.0, 'rate window, seconds', range=(0.1, 600.0))


class TopicMonitorNode:
    """Counts messages per topic and reports count, rate and age on ``/diagnostics``."""

    def __init__(self, ctx: NodeContext) -> None:
        self.params = declare_params(ctx, Params)
        if len(self.params.topics) != len(self.params.types):
            raise ConfigError(f'node {ctx.name!r} parameters', 'types',
                              f'{len(self.params.types)} types for {len(self.params.topics)} topics; '
                              'give one type per topic, in the same order')
        self._ctx = ctx
        self._warned = KeyedThrottle(ctx.now_ns)  # the silent topics already warned of
        self._start_ns = ctx.now_ns()
        self._counters = Counters(ctx.now_ns, self.params.window_s)
        self._last_ns: dict[str, int] = {}
        self._diagnostics = DiagnosticsPublisher(ctx, hardware_id=ctx.name, period_s=None)
        self.topics: list[str] = []
        for topic, msg_type in zip(self.params.topics, self.params.types, strict=True):
            resolved = ctx.resolve_topic_name(topic)
            self.topics.append(resolved)
            ctx.create_subscription(msg_type, topic, lambda _msg, name=resolved: self._on_message(name),
                                    SENSOR_DATA)
        ctx.get_logger().info(f'watching {", ".join(self.topics)}')
        self._timer = ctx.create_timer(self.params.period_s, self.report)

    def _on_message(self, topic: str) -> None:
        self._counters.increment(topic)
        self._last_ns[topic] = self._ctx.now_ns()

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per resolved topic: ``count``, ``rate_hz`` and ``age_s`` (``None`` if never received).

        A message received after now came before the clock stepped back: its age is counted from
        now, so a topic silent since then is reported ``stale_after_s`` after the step, not after
        the step's length.
        """
        now = self._ctx.now_ns()
        self._start_ns = min(self._start_ns, now)
        out = {}
        for topic in self.topics:
            last = self._last_ns.get(topic)
            if last is not None and last > now:
                last = self._last_ns[topic] = now
            out[topic] = {
                'count': self._counters.count(topic),
                'rate_hz': self._counters.rate(topic),
                'age_s': None if last is None else (now - last) / 1e9,
            }
        return out

    def report(self) -> None:
        """Refresh every topic's status and publish them (the timer calls this each period)."""
        summary = self.summary()  # first: it moves the start back to now after a step back of the clock
        since_start = (self._ctx.now_ns() - self._start_ns) / 1e9
        for topic, entry in summary.items():
            values = {'count': entry['count'], 'rate': f"{entry['rate_hz']:.3g} Hz"}
            if entry['age_s'] is None:
                level, message = 'WARN', 'no message yet'
                if since_start > self.params.stale_after_s and self._warned.due(topic, None):  # once per topic
                    self._ctx.get_logger().warning(f'{topic} has not published in {since_start:.1f} s')
            elif entry['age_s'] > self.params.stale_after_s:
                level, message = 'WARN', f"silent for {entry['age_s']:.2f} s"
                values['age'] = f"{entry['age_s']:.3f} s"
            else:
                level, message = 'OK', f"{entry['rate_hz']:.3g} Hz"
                values['age'] = f"{entry['age_s']:.3f} s"
            self._diagnostics.update(f'topic {topic}', level, message, values)
        self._diagnostics.publish()

    def shutdown(self) -> None:
        self._timer.cancel()


def main(args: list[str] | None = None) -> int:
    """``ros2 run vt_runtime topic_monitor``."""
    from vt_runtime.ros_adapter import spin_node

    return spin_node(TopicMonitorNode, 'topic_monitor', args)
