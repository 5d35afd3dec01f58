"""The policy bridge node: observations -> openpi policy server -> safe xArm commands.

Subscribes: the schema's image topics (``Image`` or ``.../compressed``), ``joint_states_topic``
(when the backend does not read the arm itself), the schema's taxel topic (Proprio preset),
``/robot_description`` (latched, when ``urdf_path`` is empty).

Publishes: ``/vt/policy/status`` (vt_msgs/BridgeStatus), ``/vt/policy/commanded_pose`` (PoseStamped),
``/vt/policy/intervention`` (vt_msgs/SafetyIntervention), ``joint_states_topic`` (the arm and gripper joints the
backend reads; not with ``xarm_ros2``), ``/diagnostics``.

Services: ``/vt/policy/start_episode`` (vt_msgs/StartEpisode: re-zeroes the tactile baseline
through ``zero_service`` and answers once the episode runs), ``/vt/policy/stop_episode``,
``/vt/policy/estop``, ``/vt/policy/reset``, ``/vt/policy/collision`` (std_srvs/Trigger),
``/vt/policy/score_trial`` (vt_msgs/ScoreTrial).

Parameters: :class:`Params` (the README's table is generated from it).
"""

from __future__ import annotations

import dataclasses
import datetime
from pathlib import Path
from typing import Any

from vt_msgs_py.errors import VtError
from vt_policy_bridge import node_setup
from vt_policy_bridge.backend_joints import BackendJoints
from vt_policy_bridge.backends.base import RobotBackend
from vt_policy_bridge.bridge_params import Params
from vt_policy_bridge.episode import Episode, EpisodeConfig, EpisodeState
from vt_policy_bridge.estop import answer_message, estop
from vt_policy_bridge.kinematics import EeKinematics
from vt_policy_bridge.messages import (
    BRIDGE_STATUS,
    JOINT_STATE,
    POSE_STAMPED,
    SAFETY_INTERVENTION,
    safety_intervention,
)
from vt_policy_bridge.node_setup import prepare_process
from vt_policy_bridge.observation import ObservationBuilder
from vt_policy_bridge.openpi.client import PolicyClient
from vt_policy_bridge.safety import Intervention, SafetyLayer
from vt_policy_bridge.status import BackendFaults, bridge_status, update_diagnostics
from vt_policy_bridge.tasks import load_tasks
from vt_policy_bridge.trials import TrialKeeper
from vt_policy_bridge.worker import WorkerPool
from vt_policy_bridge.zeroing import call_trigger
from vt_runtime.context import LATCHED, RELIABLE, SENSOR_DATA, NodeContext, SetParametersResult
from vt_runtime.log_throttle import KeyedThrottle
from vt_runtime.params import declare_params

__all__ = ['BridgeNode', 'Params', 'main', 'prepare_process']

STATUS_TOPIC = '/vt/policy/status'
COMMANDED_POSE_TOPIC = '/vt/policy/commanded_pose'
INTERVENTION_TOPIC = '/vt/policy/intervention'
TRIGGER = 'std_srvs/srv/Trigger'
#: a backend that :attr:`~vt_policy_bridge.backends.base.RobotBackend.retries_connect` is connected again
#: this often while it is not (xarm_ros2's services appear once ROS discovery has seen the driver)
CONNECT_RETRY_S = 2.0


class BridgeNode:
    """See the module docstring. Construct with a :class:`~vt_runtime.context.NodeContext`."""

    def __init__(self, ctx: NodeContext) -> None:
        self.ctx = ctx
        self.log = ctx.get_logger()
        self._throttle = KeyedThrottle(ctx.now_ns)  # safety lines, per reason
        self.p = p = declare_params(ctx, Params)
        self.schema = node_setup.build_schema(p.schema, p.image_topics)
        node_setup.check_backend_takes(self.schema, p.backend)
        self.tasks = load_tasks(p.tasks_file or None)
        node_setup.safety_limits(p)  # fail at start, not at the first episode
        rate = p.control_rate_hz or self.schema.control_rate_hz
        self.period_s = 1.0 / rate
        self.kinematics: EeKinematics | None = None
        self.backend: RobotBackend | None = None
        self.builder: ObservationBuilder | None = None
        self.safety: SafetyLayer | None = None
        self.episode: Episode | None = None
        self.backend_error = ''
        self._connect_pending = False  # the first state tick connects: a constructor does no I/O (vt-graph check)
        self._connect_tried_ns: int | None = None
        self.faults = BackendFaults()
        self.lifetime_interventions: dict[str, int] = {}
        self.worker = WorkerPool([PolicyClient(c) for c in node_setup.client_configs(p)], ctx.now_ns)
        self.trials = TrialKeeper(p.record_dir, self)
        self.status_pub = ctx.create_publisher(BRIDGE_STATUS, STATUS_TOPIC, RELIABLE)
        self.pose_pub = ctx.create_publisher(POSE_STAMPED, COMMANDED_POSE_TOPIC, RELIABLE)
        self.intervention_pub = ctx.create_publisher(SAFETY_INTERVENTION, INTERVENTION_TOPIC, RELIABLE)
        self.backend_joints: BackendJoints | None = None  # when the backend reads the arm itself
        self.zero_client = ctx.create_client(TRIGGER, p.zero_service) if p.zero_service else None
        for topic in sorted({slot.topic for slot in self.schema.images}):
            msgtype = 'sensor_msgs/msg/CompressedImage' if topic.endswith('/compressed') else 'sensor_msgs/msg/Image'
            ctx.create_subscription(msgtype, topic, lambda m, t=topic: self._on_image(t, m), SENSOR_DATA)
        if self.schema.contact is not None:
            ctx.create_subscription('vt_msgs/msg/TaxelArray', self.schema.contact.topic, self._on_taxels, SENSOR_DATA)
        ctx.create_service('vt_msgs/srv/StartEpisode', '/vt/policy/start_episode', self._on_start)
        ctx.create_service(TRIGGER, '/vt/policy/stop_episode', self._on_stop)
        ctx.create_service(TRIGGER, '/vt/policy/estop', self._on_estop)
        ctx.create_service(TRIGGER, '/vt/policy/reset', self._on_reset)
        ctx.create_service(TRIGGER, '/vt/policy/collision', self._on_collision)
        ctx.create_service('vt_msgs/srv/ScoreTrial', '/vt/policy/score_trial', self.trials.on_score)
        self.diagnostics = _diagnostics(ctx, p.backend)
        if p.urdf_path:
            path = Path(p.urdf_path)
            self._setup_robot(path.read_text(), path.name)
        else:
            ctx.create_subscription('std_msgs/msg/String', '/robot_description', self._on_robot_description, LATCHED)
        ctx.add_on_set_parameters_callback(self._on_set_parameters)
        self.worker.start()
        ctx.create_timer(self.period_s, self._on_control_tick)
        ctx.create_timer(1.0 / p.state_rate_hz, self._on_state_tick)
        ctx.create_timer(1.0 / p.status_rate_hz, self.publish_status)
        servers = sorted({w.client.config.uri for w in self.worker.workers})
        self.log.info(f'bridge: schema {self.schema.name} at {rate:g} Hz, {p.execution_mode} chunks, backend '
                      f'{p.backend}, policy {", ".join(servers)} ({self.worker.size} connection(s)), images '
                      + ', '.join(ctx.resolve_topic_name(s.topic) for s in self.schema.images))

    def _on_set_parameters(self, changes: list[Any]) -> SetParametersResult:
        """Runtime changes of the non-read-only parameters (limits, task, condition, ...), validated."""
        mine = {c.name: c.value for c in changes if c.name in Params.__dataclass_fields__}
        if not mine:
            return SetParametersResult(True)
        updated = dataclasses.replace(self.p, **{k: list(v) if isinstance(v, tuple) else v for k, v in mine.items()})
        try:
            limits = node_setup.safety_limits(updated)
        except VtError as exc:
            return SetParametersResult(False, str(exc))
        if updated.task not in self.tasks:
            return SetParametersResult(False, f'task {updated.task!r} is not one of {", ".join(self.tasks)}')
        self.p = updated
        if self.safety is not None:
            self.safety.limits = limits
        return SetParametersResult(True)

    # --- robot ---------------------------------------------------------------------------------------
    def _on_robot_description(self, msg: Any) -> None:
        if self.kinematics is None:
            self._setup_robot(msg.data, '/robot_description')

    def _setup_robot(self, urdf_text: str, source: str) -> None:
        p = self.p
        self.kinematics = node_setup.build_kinematics(urdf_text, source, p)
        self.backend = node_setup.build_backend(p, self.period_s, self.ctx.now_ns, self.kinematics, self.ctx)
        self.builder = ObservationBuilder(self.schema, self.kinematics, p.arm_joints, p.gripper_joint,
                                          p.gripper_closed_position, p.gripper_max_age_ms,
                                          commanded_gripper=not self.backend.reports_gripper)
        if not self.backend.reports_gripper:  # the grasp state: what the controller accepted
            builder = self.builder
            self.backend.gripper_listener = lambda closure: builder.gripper_commanded(closure, self.ctx.now_ns())
        self.safety = SafetyLayer(self.backend, node_setup.safety_limits(p), self.kinematics.limits, self.kinematics,
                                  self._on_intervention)
        if self.backend.publishes_joint_states:
            publisher = self.ctx.create_publisher(JOINT_STATE, p.joint_states_topic, RELIABLE)
            self.backend_joints = BackendJoints(self.backend, self.builder, publisher, p.joint_states_topic,
                                                p.arm_joints, self.trials.record)
        else:
            self.ctx.create_subscription(JOINT_STATE, p.joint_states_topic, self._on_joint_state, SENSOR_DATA)
        self._connect_pending = True

    def _connect_backend(self) -> bool:
        if self.backend is None:
            return False
        if self.backend.connected:
            return True
        try:
            self.backend.connect()
        except VtError as exc:
            self.backend_error = str(exc)
            self.log.error(f'backend {self.p.backend}: {exc}', throttle_duration_sec=5.0)
            return False
        self.backend_error = ''
        self.faults.clear(self.backend)
        return True

    def _read_backend(self) -> None:
        joints = self.backend_joints
        if joints is None or not joints.backend.connected:
            return
        try:
            joints.read()
        except VtError as exc:
            self.backend_error = str(exc)
            self.log.warning(f'reading the robot failed: {exc}', throttle_duration_sec=2.0)

    # --- inputs and timers -----------------------------------------------------------------------------
    def _on_image(self, topic: str, msg: Any) -> None:
        if self.builder is not None:
            self.builder.on_image(topic, msg, self.ctx.now_ns())

    def _on_joint_state(self, msg: Any) -> None:
        if self.builder is None:
            return
        self.builder.on_joint_state(msg, self.ctx.now_ns())
        if slow := self.builder.slow_joint_states():
            self.log.warning(f'{self.p.joint_states_topic}: {slow}', throttle_duration_sec=10.0)

    def _on_taxels(self, msg: Any) -> None:
        if self.builder is not None:
            self.builder.on_taxels(msg, self.ctx.now_ns())

    def _on_state_tick(self) -> None:
        now = self.ctx.now_ns()
        backend = self.backend
        if self._connect_pending:  # once, after construction
            self._connect_pending = False
            self._connect_tried_ns = now
            self._connect_backend()
        elif (backend is not None and not backend.connected and backend.retries_connect and self.state != 'estopped'
              and self._connect_tried_ns is not None and now - self._connect_tried_ns >= CONNECT_RETRY_S * 1e9):
            self._connect_tried_ns = now
            if self._connect_backend():
                self.log.info(f'backend {self.p.backend}: connected')
        self._read_backend()

    def _on_control_tick(self) -> None:
        episode = self.episode
        if episode is None or episode.state is not EpisodeState.RUNNING:
            return
        self._read_backend()
        episode.tick(self.ctx.now_ns())

    # --- safety and status ------------------------------------------------------------------------------
    def _on_intervention(self, event: Intervention) -> None:
        self.lifetime_interventions[event.reason] = self.lifetime_interventions.get(event.reason, 0) + 1
        if event.reason == 'backend_error':
            self.backend_error = event.detail
        episode = self.episode
        step = episode.steps_executed if episode is not None else -1
        episode_id = episode.config.episode_id if episode is not None else ''
        msg = safety_intervention(event.reason, event.detail, step, episode_id, event.stamp_ns)
        self.intervention_pub.publish(msg)
        self.trials.record(INTERVENTION_TOPIC, SAFETY_INTERVENTION, msg, event.stamp_ns)
        if self._throttle.due(event.reason, 1.0):  # per reason: rclpy's throttle is per call site
            self.log.warning(f'safety: {event.reason}: {event.detail}')

    @property
    def state(self) -> str:
        """idle, the episode's state, or estopped while the e-stop is latched."""
        if self.safety is not None and self.safety.estopped:
            return 'estopped'
        return 'idle' if self.episode is None else self.episode.state.value

    def status(self) -> Any:
        """The ``vt_msgs/BridgeStatus`` of now."""
        return bridge_status(self.ctx.now_ns(), self.state, self.schema.name, self.p.backend,
                             bool(self.backend is not None and self.backend.connected), self.faults.shown(self.backend_error, self.backend, self.ctx.now_ns()),
                             self.episode.summary() if self.episode is not None else {},
                             self.lifetime_interventions, self.worker)

    def publish_status(self) -> None:
        msg = self.status()
        self.status_pub.publish(msg)
        self.trials.record(STATUS_TOPIC, BRIDGE_STATUS, msg, self.ctx.now_ns())
        if self.diagnostics is not None:
            failures = self.backend.health().failures if self.backend is not None else 0
            update_diagnostics(self.diagnostics, msg, failures, sum(self.lifetime_interventions.values()))

    # --- services ---------------------------------------------------------------------------------------
    async def _on_start(self, request: Any, response: Any) -> Any:
        problem = self._start_problem(request)
        if problem:
            response.success, response.message = False, problem
            return response
        task = self.tasks[request.task or self.p.task]
        prompt = request.prompt or task.prompt
        stamp = datetime.datetime.fromtimestamp(self.ctx.now_ns() / 1e9, tz=datetime.UTC)
        condition = request.condition or self.p.condition
        episode_id = self.trials.unique_id(f'{stamp:%Y%m%d_%H%M%S}_{task.name}'
                                           + (f'_{condition}_t{request.trial}' if condition else ''))
        assert self.builder is not None and self.safety is not None
        episode = node_setup.build_episode(
            self.p, EpisodeConfig(episode_id, prompt, task, condition, int(request.trial),
                                  node_setup.delta_reference(self.p.delta_reference, self.schema.action.kind),
                                  self.p.max_hold_s),
            self.schema, self.period_s, self.builder, self.safety, self.worker, self.trials)
        try:
            self.trials.open(episode)
        except VtError as exc:
            response.success, response.message = False, f'cannot record the episode: {exc}'
            return response
        self.episode = episode
        response.episode_id = episode_id
        self.publish_status()
        zero_problem = await self._zero()
        if self.episode is None or self.episode.config.episode_id != episode_id or self.episode.state.ended:
            response.success, response.message = False, f'episode {episode_id} ended while zeroing'
            return response
        if zero_problem:
            self.episode.end(EpisodeState.FAILED, zero_problem, self.ctx.now_ns())
            response.success, response.message = False, zero_problem
            return response
        self.episode.begin(self.ctx.now_ns())
        self.backend_error = ''  # a new episode starts from a connected, working backend
        self.publish_status()
        response.success = True
        response.message = f'episode {episode_id} running: task {task.name}, {task.step_budget} steps, prompt {prompt!r}'
        return response

    def _start_problem(self, request: Any) -> str:
        if self.episode is not None and not self.episode.state.ended:
            return f'episode {self.episode.config.episode_id} is still {self.episode.state.value}'
        if self.safety is not None and self.safety.estopped:
            return 'the e-stop is latched: call /vt/policy/reset first'
        task = request.task or self.p.task
        if task not in self.tasks:
            return f'unknown task {task!r} (one of {", ".join(self.tasks)})'
        if self.kinematics is None:
            return 'no URDF yet (urdf_path or /robot_description)'
        if not self._connect_backend():
            return f'backend {self.p.backend} not connected: {self.backend_error}'
        return ''

    async def _zero(self) -> str:
        """Re-zero the tactile baseline and wait (bounded) for the driver's answer; '' on success."""
        if self.zero_client is None:
            return ''
        return await call_trigger(self.ctx, self.zero_client, self.p.zero_timeout_s, 'tactile zero service')

    def _on_stop(self, request: Any, response: Any) -> Any:
        if self.episode is None or self.episode.state.ended:
            response.success, response.message = False, 'no episode is running'
            return response
        self.episode.end(EpisodeState.STOPPED, 'stopped by request', self.ctx.now_ns())
        response.success, response.message = True, f'episode {self.episode.config.episode_id} stopped'
        return response

    async def _on_estop(self, request: Any, response: Any) -> Any:
        """Latch and stop at once; ``success: False`` (still latched) when the stop is not known to have arrived."""
        if self.safety is None:
            response.success, response.message = False, 'no backend yet'
            return response
        episode = self.episode
        problem = await estop(self.ctx, self.safety, 'e-stop service', lambda: episode is not None and episode.end(
            EpisodeState.ESTOPPED, 'e-stop', self.ctx.now_ns()))
        self.backend_error = problem or self.backend_error
        self.publish_status()
        response.success, response.message = not problem, answer_message(problem)
        return response

    def _on_reset(self, request: Any, response: Any) -> Any:
        now = self.ctx.now_ns()
        if self.episode is not None:
            self.episode.end(EpisodeState.STOPPED, 'reset', now)
        self.trials.close()
        self.episode = None
        if self.safety is not None:
            try:
                self.safety.reset_estop()
            except VtError as exc:
                self.backend_error = str(exc)
                response.success, response.message = False, f'cannot re-enable the arm: {exc}'
                return response
        self.backend_error = ''
        self.publish_status()
        response.success, response.message = True, 'idle'
        return response

    def _on_collision(self, request: Any, response: Any) -> Any:
        """The operator saw a collision: the trial ends at once, failed."""
        episode = self.episode
        if episode is None:
            response.success, response.message = False, 'no episode'
            return response
        episode.end(EpisodeState.FAILED, 'collision reported by the operator', self.ctx.now_ns())
        self.trials.score([], collision=True, note='collision service')
        response.success, response.message = True, f'trial {episode.config.episode_id} failed (collision)'
        return response

    # --- shutdown -----------------------------------------------------------------------------------------
    def shutdown(self) -> None:
        now = self.ctx.now_ns()
        if self.episode is not None:
            self.episode.end(EpisodeState.STOPPED, 'node shutdown', now)
        self.trials.close()
        self.worker.stop()
        if self.backend is not None:
            self.backend.disconnect()


def _diagnostics(ctx: NodeContext, hardware_id: str) -> Any:
    from vt_runtime.diagnostics import DiagnosticsPublisher

    return DiagnosticsPublisher(ctx, hardware_id)


def main(args: list[str] | None = None) -> int:
    """``ros2 run vt_policy_bridge bridge_node`` (after :func:`prepare_process`)."""
    from vt_runtime.ros_adapter import spin_node

    prepare_process()
    return spin_node(BridgeNode, 'bridge_node', args)
