"""The bridge node end to end in the in-process executor on the wall clock: the scripted openpi
server, the dry-run arm, synthetic cameras, and a probe serving the tactile zero service."""

from __future__ import annotations

import dataclasses
import gc
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import numpy_to_compressed, numpy_to_image, stamp_to_ns
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.bridge_node import BridgeNode, Params
from vt_policy_bridge.openpi.scripted import scripted_chunk, scripted_server
from vt_policy_bridge.openpi.server import PolicyServer
from vt_runtime.context import RELIABLE, Future
from vt_runtime.executor import Executor
from vt_runtime.params import parameter_table

README = Path(__file__).resolve().parents[1] / 'README.md'
#: the default schema's topics: the rig's wrist camera (and so its overlay) is compressed
CAMERAS = ('/camera/external/color/image_overlay', '/camera/wrist/color/image_overlay/compressed')
TASKS = """
lift: {title: Lift, step_budget: 40, action_scale: 0.8, stages: [pick], prompt: pick up the cube}
long: {title: Long, step_budget: 2000, action_scale: 0.8, stages: [pick, place], prompt: keep going}
"""


class Graph:
    def __init__(self, tmp_path: Path, urdf: Path, zero_delay_s: float = 0.2, zero_ok: bool = True,
                 serve_zero: bool = True, policy=None, **params) -> None:
        latency_ms = params.pop('latency_ms', 20)
        self.server = (scripted_server(latency_ms=latency_ms) if policy is None else
                       PolicyServer(policy, latency_s=latency_ms / 1000.0)).start()
        self.ex = Executor(realtime=True)
        self.probe = self.ex.create_context('probe')
        self.zero_calls: list[int] = []
        self.zero_answers: list[int] = []
        self.zero_ok = zero_ok
        self.zero_delay_s = zero_delay_s
        if serve_zero:
            self.probe.create_service('std_srvs/srv/Trigger', '/vt/zero', self._zero)
        self.cameras_on = True
        self.depth = False  # publish 16UC1 frames, an encoding no policy image takes
        self.publishers = [self.probe.create_publisher(
            'sensor_msgs/msg/CompressedImage' if t.endswith('/compressed') else 'sensor_msgs/msg/Image', t, RELIABLE)
            for t in CAMERAS]
        self.frame = np.zeros((240, 320, 3), dtype=np.uint8)
        self.probe.create_timer(1 / 30, self._publish_frames)
        self.poses: list[tuple[int, object]] = []
        self.status: list = []          # vt_msgs/BridgeStatus
        self.interventions: list = []   # vt_msgs/SafetyIntervention
        self.joint_states = 0
        self.probe.create_subscription('geometry_msgs/msg/PoseStamped', '/vt/policy/commanded_pose',
                                       lambda m: self.poses.append((self.ex.now_ns(), m)), RELIABLE)
        self.probe.create_subscription('vt_msgs/msg/BridgeStatus', '/vt/policy/status', self.status.append, RELIABLE)
        self.probe.create_subscription('vt_msgs/msg/SafetyIntervention', '/vt/policy/intervention',
                                       self.interventions.append, RELIABLE)
        self.probe.create_subscription('sensor_msgs/msg/JointState', '/joint_states', self._count_joints, RELIABLE)
        tasks = tmp_path / 'tasks.yaml'
        tasks.write_text(TASKS)
        self.record_dir = tmp_path / 'episodes'
        parameters = {'urdf_path': str(urdf), 'policy_port': self.server.port, 'record_dir': str(self.record_dir),
                      'tasks_file': str(tasks), 'control_rate_hz': 20.0, 'status_rate_hz': 10.0,
                      'connect_timeout_s': 1.0, 'infer_timeout_s': 0.5, 'backoff_max_s': 0.2, 'max_hold_s': 0.0}
        parameters.update(params)
        self.node = self.ex.spawn(BridgeNode, 'bridge_node', parameters=parameters)
        self.ex.spin_for(0.2)

    def _count_joints(self, msg) -> None:
        self.joint_states += 1

    def _publish_frames(self) -> None:
        if self.cameras_on:
            for topic, publisher in zip(CAMERAS, self.publishers, strict=True):
                if topic.endswith('/compressed'):
                    frame = numpy_to_compressed(self.frame, 'jpeg', stamp_ns=self.ex.now_ns())
                elif self.depth:
                    frame = numpy_to_image(np.zeros((240, 320), np.uint16), '16UC1', stamp_ns=self.ex.now_ns())
                else:
                    frame = numpy_to_image(self.frame, 'rgb8', stamp_ns=self.ex.now_ns())
                publisher.publish(frame)

    async def _zero(self, request, response):
        self.zero_calls.append(self.ex.now_ns())
        done = Future()
        timer = []

        def answer():
            timer[0].cancel()
            done.set_result(None)

        timer.append(self.probe.create_timer(self.zero_delay_s, answer))
        await done
        self.zero_answers.append(self.ex.now_ns())
        response.success, response.message = self.zero_ok, 'baseline re-recorded' if self.zero_ok else 'no samples'
        return response

    def call(self, srv_type: str, name: str, timeout_s: float = 5.0, **fields):
        client = self.probe.create_client(srv_type, name)
        future = client.call_async(new_message(f'{srv_type}_Request', **fields))
        assert self.ex.spin_until(future.done, timeout_s), f'{name} did not answer'
        return future.result()

    def start(self, **fields):
        fields.setdefault('task', 'lift')
        return self.call('vt_msgs/srv/StartEpisode', '/vt/policy/start_episode', **fields)

    def trigger(self, name: str):
        return self.call('std_srvs/srv/Trigger', name)

    def commands(self, kind: str) -> list:
        return [c for c in self.node.backend.commands if c[0] == kind]

    def close(self) -> None:
        self.ex.shutdown()
        self.server.stop()


@pytest.fixture
def make_graph(tmp_path, urdf_path):
    # The suite's process holds ~200k objects from earlier tests; a full garbage collection then
    # stalls these wall-clock runs for 65-165 ms (a bridge process on the robot, with its small
    # heap, does not see that). Freezing what exists leaves collections only this test's objects.
    gc.collect()
    gc.freeze()
    graphs = []

    def make(**kwargs) -> Graph:
        graphs.append(Graph(tmp_path, urdf_path, **kwargs))
        return graphs[-1]

    yield make
    for graph in graphs:
        graph.close()
    gc.unfreeze()


def test_episode_zeroes_first_then_runs_the_chunks_and_records_everything(make_graph):
    g = make_graph(zero_delay_s=0.3, condition='multi_arrows', execution_mode='sync')
    answer = g.start(prompt='lift the red cube', trial=4)
    assert answer.success, answer.message
    assert len(g.zero_calls) == 1 and len(g.zero_answers) == 1
    # the start service answered only after the zero service did, and no action went out before
    assert g.zero_answers[0] - g.zero_calls[0] >= 0.29e9
    assert g.commands('pose') == []
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.state.ended, 10.0)
    g.ex.spin_for(0.05)  # deliver the last publications
    assert episode.state.value == 'finished' and episode.steps_executed == 40
    first_pose_ns = g.poses[0][0]
    assert first_pose_ns > g.zero_answers[0]
    zs = np.array([m.pose.position.z for _, m in g.poses])
    # sync, 10 steps per chunk: script steps 0-39, i.e. 30 approach steps of -4 mm scaled by 0.8, then 10 of grasp
    expected = 0.3 - 0.0032 * np.minimum(np.arange(1, 41), 30)
    np.testing.assert_allclose(zs, expected, atol=2e-4)
    assert g.commands('gripper')[0][2] == 0.0 and g.commands('gripper')[-1][2] == 1.0  # opened, then grasped
    assert g.joint_states > 10
    last = g.status[-1]
    assert (last.state, last.episode_id, last.step, last.step_budget) == ('finished', answer.episode_id, 40, 40)
    assert last.policy_connections_open == 1 and last.round_trip_ms >= 20 and last.chunks >= 4
    # scoring closes the recording with the trial record
    scored = g.call('vt_msgs/srv/ScoreTrial', '/vt/policy/score_trial', stages=np.array([True]), note='clean')
    assert scored.success, scored.message
    (folder,) = g.record_dir.iterdir()
    assert folder.name == answer.episode_id and folder.name.endswith('_lift_multi_arrows_t4')
    info = bag_info(folder)
    assert info.topics['/vt/policy/action'].count == 40
    assert info.topics['/vt/policy/commanded_pose'].count == 40
    assert info.topics['/vt/policy/chunk'].count >= 4
    assert info.topics['/joint_states'].count > 10
    assert info.custom_data['prompt'] == 'lift the red cube' and info.custom_data['condition'] == 'multi_arrows'
    (header,) = [m.decode() for m in open_bag(folder, topics=['/vt/policy/episode'])]
    assert (header.prompt, header.task, header.trial, header.action_scale, header.schema) == (
        'lift the red cube', 'lift', 4, 0.8, 'visible_touch_xarm')
    assert (header.step_budget, header.execution_mode, list(header.stages)) == (40, 'sync', ['pick'])
    (record,) = [m.decode() for m in open_bag(folder, topics=['/vt/eval/trial'])]
    assert list(record.stages) == ['pick'] and list(record.stage_success) == [True]
    assert (record.steps, record.note, record.outcome, record.scored) == (40, 'clean', 'finished', True)
    chunks = [m.decode() for m in open_bag(folder, topics=['/vt/policy/chunk'])]
    assert [c.request_index for c in chunks] == list(range(len(chunks)))  # one connection, in order
    for k, chunk in enumerate(chunks):
        assert (chunk.horizon, chunk.dim, chunk.used, chunk.connection) == (10, 7, True, 0)
        np.testing.assert_array_equal(chunk.actions.reshape(10, 7), scripted_chunk(k))
        assert chunk.round_trip_ms >= 20 and chunk.infer_ms >= 20  # the server's 20 ms latency
        assert chunk.observation_ns < stamp_to_ns(chunk.header.stamp)
        assert chunk.episode_id == answer.episode_id
    statuses = [m.decode() for m in open_bag(folder, topics=['/vt/policy/status'])]
    assert statuses and statuses[-1].episode_id == answer.episode_id
    first_action = next(iter(open_bag(folder, topics=['/vt/policy/action']))).decode()
    np.testing.assert_allclose(first_action.data, [0, 0, -0.004, 0, 0, 0, -1], atol=1e-7)


def test_zero_failure_or_absence_refuses_the_episode(make_graph):
    g = make_graph(zero_ok=False)
    answer = g.start()
    assert not answer.success and 'refused: no samples' in answer.message
    assert g.node.episode.state.value == 'failed' and g.commands('pose') == []
    g2 = make_graph(serve_zero=False, zero_timeout_s=0.4)
    answer = g2.start()
    assert not answer.success and '/vt/zero is not available' in answer.message


def test_zero_service_that_never_answers_times_out(make_graph):
    g = make_graph(zero_delay_s=30.0, zero_timeout_s=0.3)
    answer = g.start()
    assert not answer.success and 'did not answer within 0.3 s' in answer.message
    assert not g.node.zero_client.pending  # the call given up on is dropped from the client (rclpy kept it)


def test_arm_holds_when_the_server_is_killed_and_resumes_when_it_returns(make_graph):
    g = make_graph(zero_service='')
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 15, 5.0)
    port = g.server.port
    g.server.stop()
    g.ex.spin_until(lambda: episode.safety.counts['server_lost'] >= 10, 5.0)
    executed = episode.steps_executed
    g.ex.spin_for(0.5)
    assert episode.steps_executed == executed, 'no action may go out while the server is gone'
    assert episode.safety.counts['server_lost'] >= 10
    lost = [i for i in g.interventions if i.reason == 'server_lost']
    assert lost and lost[-1].step == executed and lost[-1].episode_id == episode.config.episode_id
    assert g.commands('hold')
    assert g.status[-1].state == 'running' and g.status[-1].policy_connections_open == 0
    reasons = list(g.status[-1].intervention_reasons)
    assert g.status[-1].episode_interventions[reasons.index('server_lost')] >= 10
    assert g.status[-1].policy_last_error
    # the server comes back on the same port: the bridge reconnects and the episode goes on
    g.server = scripted_server(port=port).start()
    assert g.ex.spin_until(lambda: episode.steps_executed > executed + 5, 5.0)
    assert g.trigger('/vt/policy/stop_episode').success
    assert episode.state.value == 'stopped'
    # the recording (closed when the episode ended) holds every intervention, as published
    g.ex.spin_for(0.05)  # deliver the last publications
    (folder,) = g.record_dir.iterdir()
    recorded = [m.decode() for m in open_bag(folder, topics=['/vt/policy/intervention'])]
    assert [r.reason for r in recorded] == [i.reason for i in g.interventions]
    assert sum(r.reason == 'server_lost' for r in recorded) == episode.safety.counts['server_lost']


def test_stale_camera_holds_with_the_topic_and_age(make_graph):
    g = make_graph(zero_service='')
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 5, 5.0)
    g.cameras_on = False
    assert g.ex.spin_until(lambda: episode.safety.counts['stale_observation'] >= 3, 5.0)
    executed = episode.steps_executed
    g.ex.spin_for(0.3)
    assert episode.steps_executed == executed
    detail = [i.detail for i in g.interventions if i.reason == 'stale_observation'][-1]
    assert detail.startswith('/camera/') and 'ms old, limit 200 ms' in detail
    g.cameras_on = True
    assert g.ex.spin_until(lambda: episode.steps_executed > executed, 5.0)


def test_an_image_no_policy_can_take_holds_the_arm_and_is_counted(make_graph):
    g = make_graph(zero_service='')
    g.depth = True
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.observation_errors >= 3, 5.0)
    assert episode.steps_executed == 0 and g.commands('pose') == []
    assert "'16UC1' cannot feed a policy image" in episode.last_hold
    assert g.ex.spin_until(lambda: g.status and g.status[-1].observation_errors >= 3, 2.0)
    g.depth = False
    assert g.ex.spin_until(lambda: episode.steps_executed > 0, 5.0)


def test_estop_stops_at_once_and_latches_until_reset(make_graph):
    g = make_graph(zero_service='', execution_mode='sync')
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 5, 5.0)
    assert g.trigger('/vt/policy/estop').success
    assert g.node.backend.commands[-1][0] == 'stop' and episode.state.value == 'estopped'
    poses = len(g.commands('pose'))
    g.ex.spin_for(0.3)
    assert len(g.commands('pose')) == poses
    refused = g.start(task='lift')
    assert not refused.success and 'e-stop is latched' in refused.message
    assert g.status[-1].state == 'estopped'
    assert g.trigger('/vt/policy/reset').success
    assert g.node.backend.commands[-1][0] == 'clear_stop'
    assert g.start(task='lift').success


def test_collision_ends_the_trial_failed_and_records_it(make_graph):
    g = make_graph(zero_service='', condition='baseline')
    assert g.start(task='long', trial=7).success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 5, 5.0)
    assert g.trigger('/vt/policy/collision').success
    assert episode.state.value == 'failed'
    late = g.call('vt_msgs/srv/ScoreTrial', '/vt/policy/score_trial', stages=np.array([True, True]))
    assert not late.success and 'already scored' in late.message
    (folder,) = g.record_dir.iterdir()
    g.trigger('/vt/policy/reset')
    (record,) = [m.decode() for m in open_bag(folder, topics=['/vt/eval/trial'])]
    assert record.collision and list(record.stages) == ['pick', 'place'] and list(record.stage_success) == [False, False]
    assert record.outcome == 'failed' and record.trial == 7


def test_start_is_refused_while_running_and_for_unknown_tasks(make_graph):
    g = make_graph(zero_service='')
    assert g.start(task='long').success
    busy = g.start(task='lift')
    assert not busy.success and 'is still running' in busy.message
    assert g.trigger('/vt/policy/stop_episode').success
    unknown = g.start(task='stack')
    assert not unknown.success and "unknown task 'stack'" in unknown.message


def test_readme_contains_the_parameter_table():
    assert parameter_table(Params) in README.read_text()


def test_under_150_ms_latency_sync_waits_every_chunk_async_only_for_the_first(make_graph):
    waited = {}
    for mode in ('sync', 'async'):
        g = make_graph(zero_service='', execution_mode=mode, latency_ms=150)
        assert g.start(task='lift').success
        episode = g.node.episode
        assert g.ex.spin_until(lambda e=episode: e.state.ended, 10.0)
        assert episode.steps_executed == 40 and episode.safety.total_interventions == 0
        waited[mode] = episode.summary()['steps_waited']
        g.close()
    # 20 Hz: a 150 ms reply lands after the 3rd tick; sync holds for 3-4 ticks on each of its 4
    # chunks, async only for the first. A loaded machine adds waits to both, so only the lower
    # bounds and the difference are asserted (unloaded: sync 12-16, async 3-4)
    assert waited['sync'] >= 12 and waited['async'] >= 3, waited
    assert waited['sync'] >= waited['async'] + 6, waited


def test_parallel_connections_remove_the_waits_single_connection_async_cannot(make_graph):
    """20 Hz, 10-step chunks (500 ms), replies after 250 ms: one request in flight must wait for every
    chunk (two replies do not fit in one chunk); three connections to a server answering them in
    parallel (the scripted peer runs each connection on its own thread) wait only for the first."""
    waited = {}
    for connections in (1, 3):
        g = make_graph(zero_service='', latency_ms=250, policy_connections=connections)
        assert g.start(task='lift').success
        episode = g.node.episode
        assert g.ex.spin_until(lambda e=episode: e.state.ended, 15.0)
        assert episode.steps_executed == 40
        waited[connections] = episode.summary()['steps_waited']
        assert g.status[-1].policy_connections == connections
        assert g.server.connections == connections
        g.close()
    first = 6  # a 250 ms reply lands just after the 5th tick of 50 ms
    assert waited[3] <= first + 3, waited  # three connections: only the first reply is waited for
    assert waited[1] >= waited[3] + 3, waited  # one connection: later chunks wait too


def test_connections_are_spread_over_the_endpoints_and_need_async():
    from vt_msgs_py.errors import ConfigError
    from vt_policy_bridge.node_setup import client_configs

    p = dataclasses.replace(Params(), policy_connections=3, policy_endpoints=['gpu2:8001', 'ws://gpu3:9000'])
    assert [c.uri for c in client_configs(p)] == ['ws://127.0.0.1:8000', 'ws://gpu2:8001', 'ws://gpu3:9000']
    with pytest.raises(ConfigError, match="policy_endpoints: 'gpu2' is not host:port"):
        client_configs(dataclasses.replace(p, policy_endpoints=['gpu2']))
    with pytest.raises(ConfigError, match='policy_connections: 2 connections need execution_mode async'):
        client_configs(dataclasses.replace(p, execution_mode='sync', policy_connections=2))


@pytest.mark.parametrize(('reply', 'problem'), [
    ({'actions': np.zeros((10, 8), np.float32)}, "'actions' has shape (10, 8), expected (horizon, 7)"),
    ({'action': np.zeros((10, 7), np.float32)}, "reply has no array under 'actions' (keys: action)"),
])
def test_a_reply_of_the_wrong_shape_never_moves_the_arm(make_graph, reply, problem):
    g = make_graph(zero_service='', policy=lambda obs, index: dict(reply))
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.server_errors >= 3, 5.0)
    assert episode.steps_executed == 0 and g.commands('pose') == []
    assert problem in episode.last_server_error
    assert episode.safety.counts['server_lost'] >= 1


def test_droid_preset_sends_its_keys_and_executes_8_of_15_joint_steps(make_graph):
    seen = []

    def droid_policy(obs, index):
        seen.append({k: (v.shape, str(v.dtype)) if isinstance(v, np.ndarray) else v for k, v in obs.items()})
        chunk = np.zeros((15, 8), np.float32)
        chunk[:, 0] = 0.1 * np.arange(1, 16)   # joint1 velocity: the row number / 10 (normalized)
        chunk[:, 7] = 1.0                      # gripper closed
        return {'actions': chunk}

    g = make_graph(zero_service='', policy=droid_policy, schema='droid', execution_mode='sync',
                   image_topics=[f'observation/exterior_image_1_left={CAMERAS[0]}',
                                 f'observation/wrist_image_left={CAMERAS[1]}'])
    assert g.start(task='lift').success
    episode = g.node.episode
    assert episode.config.delta_reference == 'measured'  # the default 'auto', as DROID (measured joints + delta)
    assert g.ex.spin_until(lambda: episode.state.ended, 10.0) and episode.steps_executed == 40
    assert seen[0] == {'observation/exterior_image_1_left': ((224, 224, 3), 'uint8'),
                       'observation/wrist_image_left': ((224, 224, 3), 'uint8'),
                       'observation/joint_position': ((7,), 'float64'),
                       'observation/gripper_position': ((1,), 'float64'), 'prompt': 'pick up the cube'}
    assert len(seen) == 5  # 40 steps, 8 per chunk
    joints = [c[2] for c in g.commands('joints')]
    steps = np.diff([j['joint1'] for j in joints])
    # 0.8 (lift's action scale) * row/10 * 0.2 rad: rows 2..8, then the next chunk starts over at row 1
    np.testing.assert_allclose(steps[:7], 0.8 * 0.2 * 0.1 * np.arange(2, 9), atol=2e-5)  # recorded to 10 µrad
    assert steps[7] == pytest.approx(0.8 * 0.2 * 0.1 * 1, abs=2e-5)


def test_each_safety_reason_is_warned_of_and_each_is_throttled_on_its_own(make_graph, caplog):
    """Every step is clamped for two reasons at once (a 0.4 m and 0.4 rad step): both are named in
    the log, then each at most once a second, while every clamp is still counted. (rclpy throttles
    per call site: one throttled line for all reasons named only the first.)"""
    import logging

    def lunging_policy(obs, index):
        chunk = np.zeros((10, 7), np.float32)
        chunk[:, 0] = 0.5  # Δx 0.4 m after the task's 0.8 action scale: above max_step_translation_m
        chunk[:, 3] = 0.5  # Δrotation 0.4 rad: above max_step_rotation_rad
        chunk[:, 6] = -1.0
        return {'actions': chunk}

    g = make_graph(zero_service='', policy=lunging_policy)
    with caplog.at_level(logging.WARNING, logger=g.node.log.name):
        assert g.start(task='long').success
        episode = g.node.episode
        assert g.ex.spin_until(lambda: episode.safety.counts['step_translation'] >= 15, 5.0)
    warned = [r.getMessage().split(':')[1].strip() for r in caplog.records if r.getMessage().startswith('safety: ')]
    assert 'step_translation' in warned and 'step_rotation' in warned
    assert warned.count('step_translation') <= 2 and warned.count('step_rotation') <= 2  # in about a second
    assert episode.safety.counts['step_rotation'] >= 15


def test_limits_changed_at_runtime_are_what_the_next_steps_are_clamped_to(make_graph):
    """``ros2 param set /bridge_node max_step_translation_m 0.002`` during an episode: the scripted
    approach (3.2 mm a step) is clamped to 2 mm from then on; an invalid limit is refused and changes nothing."""
    g = make_graph(zero_service='')
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 5, 5.0)
    assert episode.safety.counts['step_translation'] == 0
    assert g.node.ctx.set_parameters({'max_step_translation_m': 0.002}).successful
    assert g.ex.spin_until(lambda: episode.safety.counts['step_translation'] >= 3, 5.0)
    clamped = [i.detail for i in g.interventions if i.reason == 'step_translation']
    assert clamped[-1].startswith('3.2 mm step clamped to 2.0 mm')
    result = g.node.ctx.set_parameters({'workspace_min': [0.9, 0.0, 0.0]})  # above workspace_max: refused
    assert not result.successful and 'workspace_min' in result.reason
    assert episode.safety.limits.max_step_translation_m == 0.002 and episode.safety.limits.workspace_min[0] == 0.15
