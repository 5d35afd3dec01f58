"""topic_monitor on the executor, and the README's parameter table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import new_message
from vt_runtime.context import RELIABLE
from vt_runtime.executor import Executor
from vt_runtime.params import parameter_table
from vt_runtime.topic_monitor import Params, TopicMonitorNode

README = Path(__file__).parents[1] / 'README.md'
T0 = 1_700_000_000_000_000_000


def test_readme_lists_exactly_the_parameters() -> None:
    assert parameter_table(Params) in README.read_text()


def test_reports_rates_and_warns_about_silent_topics() -> None:
    ex = Executor(start_ns=T0)
    monitor = ex.spawn(TopicMonitorNode, 'monitor', parameters={
        'topics': ['chatter', '/silent'], 'types': ['std_msgs/msg/String', 'std_msgs/msg/String'],
        'period_s': 1.0, 'stale_after_s': 0.5}, namespace='/vt', remappings=['chatter:=/talk'])
    assert monitor.topics == ['/talk', '/silent']
    diagnostics: list[Any] = []
    probe = ex.create_context('probe')
    probe.create_subscription('diagnostic_msgs/msg/DiagnosticArray', '/diagnostics', diagnostics.append, RELIABLE)
    publisher = probe.create_publisher('std_msgs/msg/String', '/talk', RELIABLE)
    probe.create_timer(0.1, lambda: publisher.publish(new_message('std_msgs/msg/String', data='x')))
    ex.spin_for(3.0)
    summary = monitor.summary()
    assert summary['/talk']['count'] == 30 and summary['/talk']['rate_hz'] == pytest.approx(10.0, rel=0.05)
    assert summary['/silent'] == {'count': 0, 'rate_hz': 0.0, 'age_s': None}
    last = {s.name: s for s in diagnostics[-1].status}
    assert last['monitor: topic /talk'].level == 0
    assert last['monitor: topic /silent'].level == 1 and last['monitor: topic /silent'].message == 'no message yet'
    ex.shutdown()


def test_every_silent_topic_is_warned_of_once(caplog) -> None:
    """One call site warns of every silent topic: with rclpy's per-call-site ``once`` only the
    first topic would ever be named. Each is named once, however long it stays silent."""
    import logging

    ex = Executor(start_ns=T0)
    with caplog.at_level(logging.WARNING, logger='vt.monitor'):
        ex.spawn(TopicMonitorNode, 'monitor', parameters={
            'topics': ['/a', '/b'], 'types': ['std_msgs/msg/String', 'std_msgs/msg/String'],
            'period_s': 1.0, 'stale_after_s': 0.5})
        ex.spin_for(5.0)
    ex.shutdown()
    lines = [r.getMessage().split(' ')[0] for r in caplog.records if 'has not published' in r.getMessage()]
    assert lines == ['/a', '/b']


def test_one_type_per_topic() -> None:
    ex = Executor()
    with pytest.raises(ConfigError, match='1 types for 2 topics'):
        ex.spawn(TopicMonitorNode, 'monitor', parameters={'topics': ['/a', '/b'], 'types': ['std_msgs/msg/String']})
