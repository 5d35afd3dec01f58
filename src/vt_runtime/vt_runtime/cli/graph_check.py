"""``vt-graph check``: validate a graph file and show what it wires together.

    vt-graph check config/graph/replay_sample.yaml
    vt-graph check config/graph/sim_demo.yaml --no-spawn

Validation covers the file (fields, node entry points, params files, remap rules, names). Unless
``--no-spawn``, the nodes are then constructed on a simulated-clock executor that never spins
(no timer fires, no message flows; constructors must not do I/O, as STYLE.md asks), which
resolves every topic and service name exactly as ``vt-graph run`` would.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from vt_runtime.context import Reliability
from vt_runtime.executor import Executor
from vt_runtime.graph import Graph, load_graph, parse_param_overrides


@dataclasses.dataclass
class TopicReport:
    """One resolved topic: its type and who publishes and subscribes (node name, QoS)."""

    msg_type: str
    publishers: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    subscribers: list[tuple[str, str]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class CheckReport:
    graph: Graph
    parameters: dict[str, dict[str, Any]]
    classes: dict[str, str]
    topics: dict[str, TopicReport] | None
    services: dict[str, tuple[str, str]] | None


def _qos_name(qos: Any) -> str:
    reliability = 'reliable' if getattr(qos, 'reliability', None) is Reliability.RELIABLE else 'best_effort'
    durability = getattr(getattr(qos, 'durability', None), 'value', 'volatile')
    return reliability if durability == 'volatile' else f'{reliability}, {durability}'


def _entities(executor: Executor) -> tuple[set[int], set[int]]:
    bus = executor.bus
    pubs = {id(p) for ps in bus.publishers.values() for p in ps}
    subs = {id(s) for ss in bus.subscriptions.values() for s in ss}
    return pubs, subs


def check_graph(path: Path, *, spawn: bool = True, params: Iterable[str] = ()) -> CheckReport:
    """Validate ``path`` (and construct its nodes unless ``spawn`` is false).

    :raises ConfigError: naming the file and field at fault, or the node whose parameters fail.
    """
    graph = load_graph(path)
    overrides = parse_param_overrides(list(params), graph)
    classes = {}
    parameters = {}
    origins: dict[str, dict[str, str]] = {}
    for index, node in enumerate(graph.nodes):
        cls = node.load_class()
        classes[node.fully_qualified_name] = f'{cls.__module__}:{cls.__qualname__}'
        origins[node.fully_qualified_name] = {}
        parameters[node.fully_qualified_name] = node.resolved_parameters(overrides.get(index),
                                                                         origins[node.fully_qualified_name])
    if not spawn:
        return CheckReport(graph, parameters, classes, None, None)
    executor = Executor(realtime=False, start_ns=0)
    topics: dict[str, TopicReport] = {}
    try:
        for node in graph.nodes:
            known_pubs, known_subs = _entities(executor)
            executor.spawn(node.load_class(), node.name, node.namespace,
                           parameters[node.fully_qualified_name], node.remap_rules(),
                           parameter_origins=origins[node.fully_qualified_name])
            for topic, publishers in executor.bus.publishers.items():
                for publisher in publishers:
                    if id(publisher) not in known_pubs:
                        report = topics.setdefault(topic, TopicReport(publisher.msg_type))
                        report.publishers.append((node.fully_qualified_name, _qos_name(publisher.qos)))
            for topic, subscriptions in executor.bus.subscriptions.items():
                for subscription in subscriptions:
                    if id(subscription) not in known_subs:
                        report = topics.setdefault(topic, TopicReport(subscription.msg_type))
                        report.subscribers.append((node.fully_qualified_name, _qos_name(subscription.qos)))
        services = {name: (service.srv_type, service.ctx.fully_qualified_name)
                    for name, service in getattr(executor, 'bus_services', {}).items()}
    finally:
        executor.shutdown()
    return CheckReport(graph, parameters, classes, dict(sorted(topics.items())), dict(sorted(services.items())))


def format_report(report: CheckReport) -> str:
    """The text ``vt-graph check`` prints."""
    graph = report.graph
    clock = 'wall clock (realtime)' if graph.needs_realtime else "simulated (a bag's clock, as fast as possible)"
    lines = [f'{graph.path}: OK, {len(graph.nodes)} node(s), clock: {clock}']
    if graph.description:
        lines.append(f'  {graph.description}')
    lines.append('nodes:')
    for node in graph.nodes:
        fqn = node.fully_qualified_name
        lines.append(f'  {fqn}  ({node.package} {node.executable} -> {report.classes[fqn]})')
        values = ', '.join(f'{k}={v!r}' for k, v in sorted(report.parameters[fqn].items())) or '(defaults)'
        lines.append(f'      parameters: {values}')
        rules = ', '.join(node.remap_rules()) or '(none)'
        lines.append(f'      remappings: {rules}')
    if report.topics is None:
        lines.append('topics: not resolved (--no-spawn)')
        return '\n'.join(lines) + '\n'
    lines.append('topics:')
    for topic, entry in report.topics.items():
        lines.append(f'  {topic}  [{entry.msg_type}]')
        for who, qos in entry.publishers:
            lines.append(f'      published by {who} ({qos})')
        for who, qos in entry.subscribers:
            lines.append(f'      subscribed by {who} ({qos})')
        if not entry.publishers:
            lines.append('      (no publisher in the graph: an input from a bag or the robot)')
    lines.append('services:' if report.services else 'services: none')
    for name, (srv_type, who) in (report.services or {}).items():
        lines.append(f'  {name}  [{srv_type}] served by {who}')
    return '\n'.join(lines) + '\n'
