"""Runs one episode of the demo graph: waits until the loop is live, starts it, watches the object.

A node, so the graph file holds it next to the sim, driver, overlay, bridge and policy server:

1. waits for ``/joint_states``, the normalized taxels and the external overlay image (everything
   the bridge observes is flowing);
2. calls the bridge's ``/vt/policy/start_episode`` (which re-zeroes the pads through ``/vt/zero``);
3. follows ``/vt_sim/object_pose`` and ``/vt/taxels``: the episode counts as lifted when the object
   stays more than ``lift_height_m`` above the table for ``hold_s``; it ends then, or after
   ``episode_timeout_s``, and calls ``/vt/policy/stop_episode``;
4. with ``end_run: true`` (the demo graph), once stop_episode has answered (or ``stop_wait_s``
   later) it ends the whole in-process run: ``vt-graph run`` and ``vt_sim.demo`` stop there
   instead of at ``--duration``.

:attr:`DemoEpisodeNode.result` holds what happened (for ``vt_sim.demo``'s summary) once
:attr:`DemoEpisodeNode.finished` is set.

Ending the run goes through :meth:`NodeContext.request_shutdown`: in-process every spin returns
and ``vt-graph run`` reports ``ended by /episode: <reason>``; under ROS the node's rclpy context is
shut down and its process exits.
"""

from __future__ import annotations

import dataclasses
import threading
from typing import Any

import numpy as np

from vt_msgs_py.convert import taxels_to_numpy
from vt_msgs_py.typestore import new_message
from vt_runtime.context import SENSOR_DATA, NodeContext
from vt_runtime.params import declare_params, param


@dataclasses.dataclass(frozen=True)
class Params:
    task: str = param('lift', 'task preset passed to start_episode', read_only=True)
    overlay_topic: str = param('/camera/external/color/image_overlay', 'overlay image that must flow first',
                               read_only=True)
    ready_timeout_s: float = param(30.0, 'give up when the loop is not live after this long, s', range=(1.0, 600.0))
    episode_timeout_s: float = param(25.0, 'end the episode after this long, s', range=(1.0, 600.0))
    lift_height_m: float = param(0.05, 'lifted: object bottom this far above the table, m', range=(0.001, 1.0))
    hold_s: float = param(1.0, 'lifted for this long ends the episode, s', range=(0.0, 60.0))
    contact_threshold: float = param(0.2, 'normalized reading along z counted as contact', range=(0.0, 1.0))
    end_run: bool = param(False, 'when the episode is over, end the in-process run (vt-graph run, vt_sim.demo) '
                          '(NodeContext.request_shutdown)', read_only=True)
    stop_wait_s: float = param(2.0, 'end_run: wait this long at most for stop_episode to answer, s',
                               range=(0.0, 60.0))


@dataclasses.dataclass
class EpisodeResult:
    started: bool = False
    start_message: str = ''
    lifted: bool = False
    max_height_m: float = 0.0
    first_contact_s: float | None = None
    lifted_at_s: float | None = None
    duration_s: float = 0.0
    reason: str = ''
    peak_contact: float = 0.0


class DemoEpisodeNode:
    """See the module docstring."""

    def __init__(self, ctx: NodeContext) -> None:
        self._ctx = ctx
        self._log = ctx.get_logger()
        self.params = p = declare_params(ctx, Params)
        self.result = EpisodeResult()
        self.finished = threading.Event()
        self._seen: set[str] = set()
        self._height = 0.0
        self._table_z: float | None = None
        self._lift_since: int | None = None
        self._created_ns = ctx.now_ns()
        self._start_ns: int | None = None
        self._finished_ns: int | None = None
        self._stopping: Any = None
        self._state = 'waiting'
        ctx.create_subscription('sensor_msgs/msg/JointState', '/joint_states', lambda _m: self._seen.add('joints'),
                                SENSOR_DATA)
        ctx.create_subscription('sensor_msgs/msg/Image', p.overlay_topic, lambda _m: self._seen.add('overlay'),
                                SENSOR_DATA)
        ctx.create_subscription('vt_msgs/msg/TaxelArray', '/vt/taxels', self._on_taxels, SENSOR_DATA)
        ctx.create_subscription('geometry_msgs/msg/PoseStamped', '/vt_sim/object_pose', self._on_object, SENSOR_DATA)
        self._start = ctx.create_client('vt_msgs/srv/StartEpisode', '/vt/policy/start_episode')
        self._stop = ctx.create_client('std_srvs/srv/Trigger', '/vt/policy/stop_episode')
        self._timer = ctx.create_timer(0.1, self._tick)

    def _elapsed(self) -> float:
        return 0.0 if self._start_ns is None else (self._ctx.now_ns() - self._start_ns) / 1e9

    def _on_taxels(self, msg: Any) -> None:
        self._seen.add('taxels')
        if self._start_ns is None:
            return
        peak = float(np.max(np.abs(taxels_to_numpy(msg).readings[:, :, 2])))
        self.result.peak_contact = max(self.result.peak_contact, peak)
        if peak > self.params.contact_threshold and self.result.first_contact_s is None:
            self.result.first_contact_s = self._elapsed()

    def _on_object(self, msg: Any) -> None:
        z = float(msg.pose.position.z)
        if self._table_z is None:
            self._table_z = z  # resting at the start: its centre height is the reference
        self._height = z - self._table_z
        if self._start_ns is not None:
            self.result.max_height_m = max(self.result.max_height_m, self._height)

    def _tick(self) -> None:
        p, now = self.params, self._ctx.now_ns()
        if self._state == 'done':
            self._end_run_when_stopped(now)
        elif self._state == 'waiting':
            if {'joints', 'overlay', 'taxels'} <= self._seen and self._start.service_is_ready():
                self._state = 'starting'
                request = new_message('vt_msgs/srv/StartEpisode_Request')
                request.task = p.task
                self._start.call_async(request).add_done_callback(self._on_started)
            elif (now - self._created_ns) / 1e9 > p.ready_timeout_s:
                missing = sorted({'joints', 'overlay', 'taxels'} - self._seen)
                self._finish(f'the loop never became live: no {", ".join(missing) or "start_episode service"}')
        elif self._state == 'running':
            if self._height > p.lift_height_m:
                self._lift_since = self._lift_since or now
                if (now - self._lift_since) / 1e9 >= p.hold_s:
                    self.result.lifted = True
                    self.result.lifted_at_s = (self._lift_since - self._start_ns) / 1e9  # type: ignore[operator]
                    self._finish(f'object held {self._height * 100:.1f} cm above the table for {p.hold_s:g} s')
            else:
                self._lift_since = None
            if self._state == 'running' and self._elapsed() > p.episode_timeout_s:
                self._finish(f'timeout after {p.episode_timeout_s:g} s; object at most '
                             f'{self.result.max_height_m * 100:.1f} cm up')

    def _on_started(self, future: Any) -> None:
        try:
            response = future.result()
        except Exception as exc:  # noqa: BLE001 - a failed call ends the demo with its reason
            self._finish(f'start_episode failed: {type(exc).__name__}: {exc}')
            return
        self.result.started, self.result.start_message = bool(response.success), str(response.message)
        if not response.success:
            self._finish(f'start_episode refused: {response.message}')
            return
        self._start_ns = self._ctx.now_ns()
        self._state = 'running'
        self._log.info(f'episode started: {response.message}')

    def _finish(self, reason: str) -> None:
        if self._state == 'done':
            return
        self._state = 'done'
        self._finished_ns = self._ctx.now_ns()
        self.result.reason = reason
        self.result.duration_s = self._elapsed()
        if self._start_ns is not None and self._stop.service_is_ready():
            self._stopping = self._stop.call_async(new_message('std_srvs/srv/Trigger_Request'))
        self._log.info(f'episode finished: {reason}')
        if not self.params.end_run:
            self._timer.cancel()
        self.finished.set()

    def _end_run_when_stopped(self, now: int) -> None:
        """``end_run``: end the run once stop_episode answered or ``stop_wait_s`` passed."""
        waited = (now - (self._finished_ns or now)) / 1e9
        if self._stopping is not None and not self._stopping.done() and waited < self.params.stop_wait_s:
            return
        self._timer.cancel()
        self._log.info(f'ending the run: {self.result.reason}')
        self._ctx.request_shutdown(self.result.reason)
