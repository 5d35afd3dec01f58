"""The bridge node end to end in the in-process executor on the wall clock: the scripted openpi
server, the dry-run arm, synthetic cameras, and a probe serving the tactile zero service."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vt_msgs_py.bag import bag_info, open_bag
from vt_msgs_py.convert import numpy_to_image
from vt_msgs_py.typestore import new_message
from vt_policy_bridge.bridge_node import BridgeNode, Params
from vt_policy_bridge.messages import read_json
from vt_policy_bridge.openpi.scripted import scripted_server
from vt_runtime.context import RELIABLE, Future
from vt_runtime.executor import Executor
from vt_runtime.params import parameter_table

README = Path(__file__).resolve().parents[1] / 'README.md'
CAMERAS = ('/camera/external/color/image_overlay', '/camera/wrist/color/image_overlay')
TASKS = """
lift: {title: Lift, step_budget: 40, action_scale: 0.8, stages: [pick], prompt: pick up the cube}
long: {title: Long, step_budget: 2000, action_scale: 0.8, stages: [pick, place], prompt: keep going}
"""


class Graph:
    def __init__(self, tmp_path: Path, urdf: Path, zero_delay_s: float = 0.2, zero_ok: bool = True,
                 serve_zero: bool = True, **params) -> None:
        self.server = scripted_server(latency_ms=params.pop('latency_ms', 20)).start()
        self.ex = Executor(realtime=True)
        self.probe = self.ex.create_context('probe')
        self.zero_calls: list[int] = []
        self.zero_answers: list[int] = []
        self.zero_ok = zero_ok
        self.zero_delay_s = zero_delay_s
        if serve_zero:
            self.probe.create_service('std_srvs/srv/Trigger', '/vt/zero', self._zero)
        self.cameras_on = True
        self.publishers = [self.probe.create_publisher('sensor_msgs/msg/Image', t, RELIABLE) for t in CAMERAS]
        self.frame = np.zeros((240, 320, 3), dtype=np.uint8)
        self.probe.create_timer(1 / 30, self._publish_frames)
        self.poses: list[tuple[int, object]] = []
        self.status: list[dict] = []
        self.interventions: list[dict] = []
        self.joint_states = 0
        self.probe.create_subscription('geometry_msgs/msg/PoseStamped', '/vt/policy/commanded_pose',
                                       lambda m: self.poses.append((self.ex.now_ns(), m)), RELIABLE)
        self.probe.create_subscription('std_msgs/msg/String', '/vt/policy/status',
                                       lambda m: self.status.append(read_json(m)), RELIABLE)
        self.probe.create_subscription('std_msgs/msg/String', '/vt/policy/intervention',
                                       lambda m: self.interventions.append(read_json(m)), RELIABLE)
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
            for publisher in self.publishers:
                publisher.publish(numpy_to_image(self.frame, 'rgb8', stamp_ns=self.ex.now_ns()))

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
    graphs = []

    def make(**kwargs) -> Graph:
        graphs.append(Graph(tmp_path, urdf_path, **kwargs))
        return graphs[-1]

    yield make
    for graph in graphs:
        graph.close()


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
    assert g.status[-1]['episode']['state'] == 'finished' and g.status[-1]['policy']['connected']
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
    (header,) = [json.loads(m.decode().data) for m in open_bag(folder, topics=['/vt/policy/episode'])]
    assert (header['prompt'], header['task'], header['trial'], header['action_scale']) == (
        'lift the red cube', 'lift', 4, 0.8)
    (record,) = [json.loads(m.decode().data) for m in open_bag(folder, topics=['/vt/eval/trial'])]
    assert record['stage_success'] == {'pick': True} and record['steps'] == 40 and record['note'] == 'clean'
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
    lost = [i for i in g.interventions if i['reason'] == 'server_lost']
    assert lost and lost[-1]['step'] == executed
    assert g.commands('hold')
    assert g.status[-1]['state'] == 'running' and not g.status[-1]['policy']['connected']
    # the server comes back on the same port: the bridge reconnects and the episode goes on
    g.server = scripted_server(port=port).start()
    assert g.ex.spin_until(lambda: episode.steps_executed > executed + 5, 5.0)
    assert g.trigger('/vt/policy/stop_episode').success
    assert episode.state.value == 'stopped'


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
    detail = [i['detail'] for i in g.interventions if i['reason'] == 'stale_observation'][-1]
    assert detail.startswith('/camera/') and 'ms old, limit 200 ms' in detail
    g.cameras_on = True
    assert g.ex.spin_until(lambda: episode.steps_executed > executed, 5.0)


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
    assert g.status[-1]['state'] == 'estopped'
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
    (record,) = [json.loads(m.decode().data) for m in open_bag(folder, topics=['/vt/eval/trial'])]
    assert record['collision'] and record['stage_success'] == {'pick': False, 'place': False}
    assert record['outcome'] == 'failed' and record['trial'] == 7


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
    # 20 Hz: a 150 ms reply lands after the 3rd tick; sync holds for 3-4 ticks on each of its 4 chunks
    assert 12 <= waited['sync'] <= 18
    assert 3 <= waited['async'] <= 5
