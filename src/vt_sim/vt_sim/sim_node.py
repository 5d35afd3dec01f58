"""The simulated rig as a node: physics in step with the node's clock, the rig's sensors out, commands in.

Publishes (rates are parameters):

* ``/joint_states`` (``sensor_msgs/JointState``, 100 Hz): joint1..joint7 and drive_joint, radians;
* per rig camera, its ``image_topic`` (``sensor_msgs/Image``, rgb8, 15 Hz) and ``info_topic``
  (``sensor_msgs/CameraInfo``, the rig file's intrinsics), frame ``<camera>_optical_frame``;
* the pads at 50 Hz: ``tactile_mode: pty`` writes ``vt1`` frames to a pty (``tactile_link``) for
  the real ``driver_node``; ``direct`` publishes ``/vt/taxels/raw`` and ``/vt/taxels`` itself;
* ``/vt_sim/object_pose`` (``geometry_msgs/PoseStamped``, camera rate): the object in ``link_base``;
* ``/diagnostics``: real-time factor, dropped backlog, render time, commands, object height.

Subscribes (the sim robot backend of vt_policy_bridge publishes these):

* ``/vt_sim/pose_target`` (``geometry_msgs/PoseStamped``): ``tool_frame`` pose in the base frame
  -> IK (Pinocchio, damped least squares) -> joint set-points blended over ``blend_s``;
* ``/vt_sim/joint_target`` (``sensor_msgs/JointState``): arm joint set-points by name;
* ``/vt_sim/gripper_target`` (``std_msgs/Float64``): closure 0 (open) .. 1 (closed);
* ``/vt_sim/hold`` (``std_msgs/Empty``): stay where the arm is.

Services: ``/vt_sim/reset`` (``std_srvs/Trigger``): arm to the start pose, object back on the table.

Every sample is stamped with the sim instant it describes, mapped onto the node clock
(``start + sim time``); on the wall clock the physics catches up in chunks of one timer period,
and a backlog beyond ``max_lag_s`` (a stalled CPU) is dropped and counted rather than run fast.
The pads' ``vt1`` device clock is the node clock since start (not the sim time, which falls behind
by what was dropped), so the driver's clock-offset estimate keeps the taxel stamps on the camera
stamps' clock through a stall.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from vt_msgs_py.convert import dict_to_joint_state
from vt_runtime.context import RELIABLE, SENSOR_DATA, NodeContext, Parameter, SetParametersResult
from vt_runtime.diagnostics import DiagnosticsPublisher
from vt_runtime.params import declare_params, param
from vt_sim.commander import ArmCommander
from vt_sim.direct_taxels import DirectTaxelPublisher
from vt_sim.paths import default_scale_file
from vt_sim.response import ResponseConfig
from vt_sim.scene import build_scene
from vt_sim.sim_outputs import CameraOutputs, pose_matrix_of, pose_stamped
from vt_sim.tactile_stream import PtyTactileLink, TactileSampler

POSE_TARGET = '/vt_sim/pose_target'
JOINT_TARGET = '/vt_sim/joint_target'
GRIPPER_TARGET = '/vt_sim/gripper_target'
HOLD = '/vt_sim/hold'
OBJECT_POSE = '/vt_sim/object_pose'
RESET_SERVICE = '/vt_sim/reset'


@dataclasses.dataclass(frozen=True)
class Params:
    """The sim node's parameters (declared on the node, rendered into the README)."""

    # the rig (URDF, pads, cameras)
    rig: str = param('', "rig file (empty: the checkout's config/rig/sim_xarm7.yaml)", read_only=True)
    # the commanded frame and where it starts
    tool_frame: str = param('link_tcp', 'URDF link that pose targets command', read_only=True)
    start_tool_xyz: list[float] = param([0.42, 0.0, 0.128], 'tool position at start and reset, m, base frame '
                                        '(pointing down; 12 cm above the grasp for the scripted policy)',
                                        read_only=True)
    object_xy: list[float] = param([0.42, 0.0], 'object centre on the table, m, base frame', read_only=True)
    # rates
    joint_state_rate_hz: float = param(100.0, 'joint state rate (also the physics catch-up period), Hz',
                                       range=(1.0, 500.0), read_only=True)
    camera_rate_hz: float = param(15.0, 'camera image rate, Hz', range=(0.1, 60.0), read_only=True)
    cameras: list[str] = param([], 'rig cameras to render (empty: all)', read_only=True)
    tactile_rate_hz: float = param(50.0, 'tactile sample rate, Hz', range=(1.0, 1000.0), read_only=True)
    # how the pads reach the graph
    tactile_mode: str = param('pty', 'pty: vt1 frames for driver_node; direct: publish TaxelArrays; off',
                              choices=('pty', 'direct', 'off'), read_only=True)
    tactile_link: str = param('/tmp/vt_sim_pads', "pty mode: symlink to the pads' pty (driver_node's port)",
                              read_only=True)
    scale_file: str = param('', "direct mode: per-channel scale YAML (empty: vt_sim's sim_scale.yaml)",
                            read_only=True)
    baseline_samples: int = param(25, 'direct mode: samples in the resting baseline', range=(0, 10000),
                                  read_only=True)
    seed: int = param(0, 'seed of the pads\' resting offsets and noise', range=(0, 2**31 - 1), read_only=True)
    # motion
    blend_s: float = param(0.1, 'a new target is blended in over this long, s', range=(0.0, 5.0))
    max_lag_s: float = param(0.1, 'wall clock: physics backlog beyond this is dropped (counted), s',
                             range=(0.001, 10.0))


class SimNode:
    """The simulated rig (see the module docstring).

    :param ctx: the node context (rclpy adapter or in-process executor).
    :raises ConfigError: for a bad rig file or parameter; :raises SimModelError: for an unusable scene.
    """

    def __init__(self, ctx: NodeContext) -> None:
        self._ctx = ctx
        self._log = ctx.get_logger()
        self.params = p = declare_params(ctx, Params)
        self.sim, ik = build_scene(p.rig, p.tool_frame, p.start_tool_xyz, p.object_xy)
        self.commander = ArmCommander(self.sim, ik, p.blend_s)
        self._max_lag_s = p.max_lag_s
        ctx.add_on_set_parameters_callback(self._on_set_parameters)
        self._dt = self.sim.config.timestep
        self._joint_pub = ctx.create_publisher('sensor_msgs/msg/JointState', '/joint_states', RELIABLE)
        self._object_pub = ctx.create_publisher('geometry_msgs/msg/PoseStamped', OBJECT_POSE, RELIABLE)
        self.cameras = CameraOutputs(ctx, self.sim, list(p.cameras) or None)
        self.sampler = TactileSampler(self.sim, ResponseConfig(seed=p.seed))
        self.link: PtyTactileLink | None = None
        self.direct: DirectTaxelPublisher | None = None
        taxels = self.sim.rig.sensor.taxels_per_pad
        if p.tactile_mode == 'pty':
            self.link = PtyTactileLink(len(self.sim.pad_names), taxels, p.tactile_link)
            self.link.open()
        elif p.tactile_mode == 'direct':
            scale = p.scale_file or str(default_scale_file())
            self.direct = DirectTaxelPublisher(ctx, self.sim.pad_names, taxels,
                                               1.0 / self.sampler.response.config.counts_per_microtesla,
                                               p.baseline_samples, scale)
        ctx.create_subscription('geometry_msgs/msg/PoseStamped', POSE_TARGET, self._on_pose, SENSOR_DATA)
        ctx.create_subscription('sensor_msgs/msg/JointState', JOINT_TARGET, self._on_joints, SENSOR_DATA)
        ctx.create_subscription('std_msgs/msg/Float64', GRIPPER_TARGET, self._on_gripper, SENSOR_DATA)
        ctx.create_subscription('std_msgs/msg/Empty', HOLD, lambda _msg: self.commander.hold(), SENSOR_DATA)
        ctx.create_service('std_srvs/srv/Trigger', RESET_SERVICE, self._on_reset)
        self._diagnostics = DiagnosticsPublisher(ctx, hardware_id='vt_sim', period_s=1.0)
        self._tactile_period = 1.0 / p.tactile_rate_hz
        self._camera_period = 1.0 / p.camera_rate_hz
        self._start_ns = ctx.now_ns()
        self._origin_ns = self._start_ns  # the pads' device clock counts from here, on the node clock
        self._next_tactile = 0.0
        self._next_camera = 0.0
        self.dropped_s = 0.0
        self.tactile_samples = 0
        self._timer = ctx.create_timer(1.0 / p.joint_state_rate_hz, self._tick)
        self._status_timer = ctx.create_timer(1.0, self._update_status)
        self._publish_joint_states()
        tactile = {'pty': f'vt1 frames on {self.link.path if self.link else ""}',
                   'direct': 'TaxelArrays on /vt/taxels/raw and /vt/taxels', 'off': 'no tactile output'}
        self._log.info(f'sim of {self.sim.rig.source.name}: publishing /joint_states, '
                       f'{", ".join(self.cameras.topics())}; tactile: {tactile[p.tactile_mode]}; '
                       f'commands on {ctx.resolve_topic_name(POSE_TARGET)} ({p.tool_frame})')

    # --- clock ------------------------------------------------------------------------------
    def stamp_ns(self) -> int:
        """The node-clock stamp of the current sim instant."""
        return self._start_ns + int(round(self.sim.time * 1e9))

    def _tick(self) -> None:
        sim = self.sim
        target = (self._ctx.now_ns() - self._start_ns) / 1e9
        backlog = target - sim.time
        if backlog > self._max_lag_s:  # the CPU stalled: drop the excess instead of running fast
            excess = backlog - self._max_lag_s
            self._start_ns += int(excess * 1e9)
            self.dropped_s += excess
            target -= excess
        captured = []  # camera frames go out after this tick's joint states (see CameraOutputs.capture)
        while sim.time + self._dt / 2 < target:
            next_event = min(self._next_tactile, self._next_camera, target)
            steps = max(1, int(round((next_event - sim.time) / self._dt)))
            self.commander.update()
            sim.step(steps)
            now = sim.time + self._dt / 2
            if now >= self._next_tactile:
                self._sample_tactile()
                self._next_tactile += self._tactile_period
            if now >= self._next_camera:
                captured += self.cameras.capture(self.stamp_ns())
                captured.append((self._object_pub, pose_stamped(sim.object_pose(), self.stamp_ns(),
                                                                sim.rig.robot.base_frame)))
                self._next_camera += self._camera_period
        self._publish_joint_states()
        for publisher, msg in captured:
            publisher.publish(msg)

    def _sample_tactile(self) -> None:
        if self.link is None and self.direct is None:
            return
        sample = self.sampler.sample()
        self.tactile_samples += 1
        if self.link is not None:
            # device clock = node clock since start: it keeps pace with the camera stamps when a
            # stalled CPU makes the node drop physics backlog (the sim clock would fall behind)
            self.link.send(sample, (self.stamp_ns() - self._origin_ns) / 1e9)
        if self.direct is not None:
            self.direct.publish(sample, self.stamp_ns())

    def _publish_joint_states(self) -> None:
        self._joint_pub.publish(dict_to_joint_state(self.sim.joint_positions(), self.stamp_ns(),
                                                    velocities=self.sim.joint_velocities()))

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """Runtime changes of ``blend_s`` and ``max_lag_s`` (ranges are checked by the context)."""
        for change in changes:
            if change.name == 'blend_s':
                self.commander.blend_s = float(change.value)
            elif change.name == 'max_lag_s':
                self._max_lag_s = float(change.value)
        return SetParametersResult(True)

    # --- commands ---------------------------------------------------------------------------
    def _on_pose(self, msg: Any) -> None:
        if not self.commander.set_pose_target(pose_matrix_of(msg.pose)):
            self._log.warning(f'pose target refused: {self.commander.stats.last_refusal}', throttle_duration_sec=2.0)

    def _on_joints(self, msg: Any) -> None:
        positions = dict(zip(msg.name, (float(v) for v in msg.position), strict=False))
        if not self.commander.set_joint_target(positions):
            self._log.warning(f'joint target refused: {self.commander.stats.last_refusal}', throttle_duration_sec=2.0)

    def _on_gripper(self, msg: Any) -> None:
        if not self.commander.set_gripper_closure(float(msg.data)):
            self._log.warning(f'gripper target refused: {self.commander.stats.last_refusal}',
                              throttle_duration_sec=2.0)

    def _on_reset(self, request: Any, response: Any) -> Any:
        stamp = self.stamp_ns()
        self.sim.reset()
        self._start_ns = stamp  # sim time restarts at 0; stamps keep running forwards
        self._next_tactile = self._next_camera = 0.0
        self.commander.reset()
        response.success, response.message = True, 'arm at the start pose, object back on the table'
        self._log.info('reset: ' + response.message)
        return response

    def _update_status(self) -> None:
        stats = self.commander.stats
        values = {'sim_time_s': self.sim.time, 'dropped_backlog_s': self.dropped_s,
                  'object_height_m': self.sim.object_height(), 'tactile_samples': self.tactile_samples,
                  'frames_rendered': self.cameras.frames, 'render_ms_mean': self.cameras.mean_render_ms(),
                  'pose_targets': stats.pose_targets, 'refused_targets': stats.refused,
                  'last_ik_error_mm': stats.last_ik_error_m * 1000}
        if self.link is not None:
            values.update(pty=self.link.path, frames_sent=self.link.frames_sent, frames_short=self.link.frames_short)
        level, message = 'OK', f'sim at {self.sim.time:.1f} s'
        if self.dropped_s > 0.5:
            level, message = 'WARN', f'{self.dropped_s:.2f} s of physics dropped (slower than real time)'
        if stats.refused:
            level, message = 'WARN', f'{stats.refused} targets refused; last: {stats.last_refusal}'
        self._diagnostics.update('physics', level, message, values)

    def shutdown(self) -> None:
        """Stop the timers, close the pty (the driver sees the device vanish) and the renderers."""
        self._timer.cancel()
        self._status_timer.cancel()
        self._diagnostics.cancel()
        if self.link is not None:
            self.link.close()
        self.cameras.close()


def main(args: list[str] | None = None) -> None:
    """``ros2 run vt_sim sim_node`` (rclpy is imported only here)."""
    from vt_runtime.ros_adapter import spin_node

    spin_node(SimNode, 'sim_node', args)


__all__ = ['Params', 'SimNode', 'main']
