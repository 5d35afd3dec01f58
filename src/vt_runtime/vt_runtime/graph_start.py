"""Starting a graph file in-process: load it, pick the clock, build the executor, spawn the nodes.

``vt-graph run`` (:func:`vt_runtime.cli.graph_run.run_graph`) and ``vt-dataset record``
(vt_dataset's ``Session``) start a graph the same way and differ only in what they attach
between building the executor and spawning the nodes (a whole-graph recorder, a per-episode
one), so that part is here, once::

    prepared = prepare_graph(Path('config/graph/replay_sample.yaml'), bag=Path('data/sample'))
    recorder = Recorder(prepared.executor, Path('out/run'))   # sees every node's first message
    nodes = prepared.spawn()                                  # {'/overlay': <OverlayNode>, ...}
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vt_msgs_py.bag import bag_info
from vt_msgs_py.errors import ConfigError
from vt_runtime.executor import Executor
from vt_runtime.graph import Graph, load_graph, parse_param_overrides

_LOG = logging.getLogger('vt.graph')


@dataclasses.dataclass(frozen=True)
class PreparedGraph:
    """A validated graph, its parameter overrides and a fresh executor on the clock it runs on.

    :param overrides: ``{node index: {parameter: value}}`` from ``--param``, applied after the
        graph's own parameters.
    :param realtime: the executor's clock: True the wall clock, False simulated (a bag's).
    """

    graph: Graph
    overrides: dict[int, dict[str, Any]]
    realtime: bool
    executor: Executor

    def spawn(self) -> dict[str, Any]:
        """Construct every node of the graph on the executor, in file order.

        Each gets its entry point's class, its parameters (dicts and params files in order, then
        the overrides), its namespace and its remappings, as ``ros2 launch`` would give them.

        :return: ``{fully qualified node name: node instance}``.
        :raises ConfigError: a node class that does not import, or parameters a node refuses.
        """
        nodes: dict[str, Any] = {}
        for index, spec in enumerate(self.graph.nodes):
            node_class = spec.load_class()
            origins: dict[str, str] = {}
            parameters = spec.resolved_parameters(self.overrides.get(index), origins)
            _LOG.info('starting %s (%s/%s)', spec.fully_qualified_name, spec.package, spec.executable)
            nodes[spec.fully_qualified_name] = self.executor.spawn(
                node_class, spec.name, spec.namespace, parameters, spec.remap_rules(), parameter_origins=origins)
        return nodes


def prepare_graph(path: Path, params: Sequence[str] = (), realtime: bool | None = None,
                  bag: Path | None = None, duration_s: float | None = None) -> PreparedGraph:
    """Validate everything a run needs before anything runs, and build its executor.

    :param path: the graph file.
    :param params: ``NODE.PARAMETER:=VALUE`` overrides (``--param``).
    :param realtime: force the clock; ``None``: the wall clock only if the graph asks for it.
    :param bag: a rosbag2 folder or ``.mcap`` to be played in; on the simulated clock the
        executor starts at its first message.
    :param duration_s: how long the caller will run, seconds; required without ``bag`` on the
        simulated clock (timers would run forever). Its sign is the caller's to check.
    :raises ConfigError: a bad graph file or override, or a missing ``--duration``.
    :raises BagError: ``bag`` cannot be read.
    """
    graph = load_graph(path)
    overrides = parse_param_overrides(list(params), graph)
    clock_realtime = graph.needs_realtime if realtime is None else realtime
    info = bag_info(bag) if bag is not None else None
    if info is None and duration_s is None and not clock_realtime:
        raise ConfigError('--duration', '', 'without --bag a graph on the simulated clock needs --duration '
                          '(its timers would run forever)')
    start_ns = info.start_ns if info is not None and not clock_realtime else 0
    executor = Executor(realtime=clock_realtime, start_ns=start_ns)
    return PreparedGraph(graph, overrides, clock_realtime, executor)
