"""Robot faults at node level: failing robot commands (the SDK's recording double answering a
non-zero code), a schema the backend cannot execute, xarm_ros2's disabled services and its joint
state rates (a test double of xarm_ros2's ``ufactory_driver`` publishing as the real one does)."""

from __future__ import annotations

import collections
import importlib.util
import logging
import re
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import vt_policy_bridge.backends.xarm_sdk as xarm_sdk
from vt_msgs_py.convert import dict_to_joint_state
from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.backends.dry_run import HOME_JOINTS
from vt_policy_bridge.backends.xarm_ros2 import register_xarm_services
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_runtime.context import RELIABLE, Future


def _sibling(name: str) -> ModuleType:
    """A test module next to this one (the suite runs with --import-mode=importlib: no sys.path entry)."""
    spec = importlib.util.spec_from_file_location(f'_vt_bridge_{name}', Path(__file__).with_name(f'{name}.py'))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_node_tests = _sibling('test_bridge_node')
_sdk_tests = _sibling('test_backend_xarm_sdk')
Graph, make_graph = _node_tests.Graph, _node_tests.make_graph  # the node graph and its fixture
RecordingXArmAPI, START_MM_AA = _sdk_tests.RecordingXArmAPI, _sdk_tests.START_MM_AA

#: the six gripper joints xarm_ros2 publishes (xarm_driver.cpp), in one message of their own
GRIPPER_JOINTS = ('drive_joint', 'left_finger_joint', 'left_inner_knuckle_joint', 'right_outer_knuckle_joint',
                  'right_finger_joint', 'right_inner_knuckle_joint')


class HomeXArmAPI(RecordingXArmAPI):
    """The recording double standing at the dry-run home joints, TCP offset set: its reported TCP
    pose (400, 0, 300) mm pointing down is FK(link_tcp) of its joints."""

    def __init__(self, ip: str, report_type: str = 'real') -> None:
        super().__init__(ip, report_type)
        self.report.angles = [HOME_JOINTS[n] for n in DEFAULT_ARM_JOINTS]

    def get_servo_angle(self, servo_id=None, is_radian=None, is_real=False):
        return self._record('get_servo_angle', is_radian=is_radian), [HOME_JOINTS[n] for n in DEFAULT_ARM_JOINTS]


def plus_x_then_close(obs, index):
    """+5 mm in x every step; the gripper closes from the second chunk on."""
    chunk = np.zeros((10, 7), np.float32)
    chunk[:, 0] = 0.005
    chunk[:, 6] = 1.0 if index >= 1 else -1.0
    return {'actions': chunk}


@pytest.fixture
def sdk_arm(monkeypatch):
    """The xArm the SDK backend opens is the recording double."""
    apis: list[HomeXArmAPI] = []

    def factory(ip: str, report_type: str = 'real') -> HomeXArmAPI:
        apis.append(HomeXArmAPI(ip, report_type))
        return apis[-1]

    monkeypatch.setattr(xarm_sdk, '_default_factory', factory)
    return apis


@pytest.mark.parametrize(('mode', 'failing'), [(1, 'set_gripper_position'), (7, 'set_position_aa')])
def test_a_failing_robot_command_is_counted_holds_and_aborts_the_episode(make_graph, sdk_arm, mode, failing):
    g = make_graph(zero_service='', policy=plus_x_then_close, execution_mode='sync', backend='xarm_sdk',
                   xarm_ip='192.168.1.185', xarm_mode=mode)
    assert g.node.backend.connected, g.node.backend_error
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 5, 5.0)
    api = sdk_arm[0]
    api.fail[failing] = 1  # the controller answers code 1 (an uncleared error) from now on
    if failing == 'set_gripper_position':
        assert g.ex.spin_until(lambda: episode.state.ended, 5.0)  # the gripper closes at step 10
    else:
        assert g.ex.spin_until(lambda: episode.state.ended, 2.0)
    steps = episode.steps_executed
    g.ex.spin_for(0.3)
    assert episode.state.value == 'aborted' and f'{failing}() returned code 1' in episode.reason
    assert '3 robot commands in a row failed' in episode.reason
    assert episode.steps_executed == steps and episode.safety.counts['backend_error'] == 3
    reasons = collections.Counter(m.reason for m in g.interventions)
    assert reasons['backend_error'] == 3
    last = g.status[-1]
    assert last.state == 'aborted' and failing in last.backend_error
    assert last.total_interventions[list(last.intervention_reasons).index('backend_error')] == 3
    level, _, values = g.node.diagnostics.statuses()['policy bridge']
    assert level == 2 and failing in values['backend_error']
    # the arm holds: no target moves after the abort
    poses = [c for c in api.calls if c[0] in ('set_servo_cartesian_aa', 'set_position_aa')]
    g.ex.spin_for(0.3)
    later = [c for c in api.calls if c[0] in ('set_servo_cartesian_aa', 'set_position_aa')][len(poses):]
    assert all(c[1][0] == poses[-1][1][0] for c in later)
    if mode == 1:  # the failing gripper went first: the arm did not take the step without its grasp
        # (it holds where it was last streamed: on the way to the last executed step's target, a few
        # 200 Hz setpoints short of it when the streaming thread ran late)
        reached = START_MM_AA[0] + 0.8 * 5.0 * steps
        assert reached - 0.8 * 5.0 <= poses[-1][1][0][0] <= reached + 0.5


def test_failing_streamed_setpoints_abort_the_episode(make_graph, sdk_arm):
    """Mode 1 streams set_servo_cartesian_aa from a thread: its failures never raise into the control
    tick, only grow health().failures; three ticks in a row with growth abort the episode."""
    g = make_graph(zero_service='', policy=plus_x_then_close, execution_mode='sync', backend='xarm_sdk',
                   xarm_ip='192.168.1.185', xarm_mode=1)
    assert g.node.backend.connected, g.node.backend_error
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 3, 5.0)
    sdk_arm[0].fail['set_servo_cartesian_aa'] = 1
    assert g.ex.spin_until(lambda: episode.state.ended, 2.0), episode.summary()
    assert episode.state.value == 'aborted' and '3 robot commands in a row failed' in episode.reason
    assert 'set_servo_cartesian_aa() returned code 1' in episode.reason
    assert episode.safety.counts['backend_error'] == 3 and episode.steps_executed < 10


def test_the_sdk_arm_is_published_with_the_gripper_in_messages_of_its_own_stamp(make_graph, sdk_arm):
    """The SDK backend reads the gripper (a Modbus command) every 0.1 s and the arm at the state
    rate (30 Hz): an arm reading newer than the gripper's goes out alone, and each gripper reading
    goes out once, with its own stamp, so that consumers merging by name never see it re-stamped."""
    g = make_graph(zero_service='', backend='xarm_sdk', xarm_ip='192.168.1.185', xarm_mode=1)
    assert g.node.backend.connected, g.node.backend_error
    seen: list[tuple[tuple[str, ...], int]] = []
    g.probe.create_subscription('sensor_msgs/msg/JointState', '/joint_states', lambda m: seen.append(
        (tuple(m.name), m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)), RELIABLE)
    g.ex.spin_for(1.0)
    arm = [stamp for names, stamp in seen if set(names) <= set(DEFAULT_ARM_JOINTS)]
    gripper = [stamp for names, stamp in seen if not set(names) & set(DEFAULT_ARM_JOINTS)]
    both = [stamp for names, stamp in seen if set(names) & set(DEFAULT_ARM_JOINTS) and set(names) - set(DEFAULT_ARM_JOINTS)]
    assert len(arm) + len(both) >= 20  # every state tick (30 Hz) publishes the arm
    readings = sorted(gripper + both)  # one message per gripper reading, arm with it or alone
    assert len(set(readings)) == len(readings) and 5 <= len(readings) <= 13  # one read every 0.1 s
    assert len(arm) > len(readings)  # most arm readings are newer than the gripper's


def test_a_schema_the_backend_cannot_execute_is_refused_at_start(tmp_path, urdf_path, sdk_arm):
    with pytest.raises(ConfigError, match="'droid' sends joint_velocity actions .* backend 'xarm_sdk' cannot"):
        Graph(tmp_path, urdf_path, zero_service='', schema='droid', backend='xarm_sdk', xarm_ip='192.168.1.185')


class XArmDriver:
    """xarm_ros2's ufactory_driver as it publishes: the arm joints at ``arm_hz`` (joint_states_rate:
    5 Hz for report_type normal, 100 Hz for dev) and the six gripper joints every 500 ms, always the
    start-up reading (the set_gripper_position service publishes none)."""

    def __init__(self, g: Graph, arm_hz: float, enabled: tuple[str, ...], answer_after_s: float = 0.0) -> None:
        register_xarm_services()
        ctx = g.ex.create_context('ufactory_driver', namespace='xarm')
        self.ex = g.ex
        self.answer_after_s = answer_after_s  # the driver's answer latency (its round trip to the controller)
        self.requests: collections.Counter[str] = collections.Counter()
        self.ret: dict[str, int] = {}  # a non-zero ret per service
        self.refuse: dict[str, Callable[[int], bool]] = {}  # per service: which request (1, 2, ...) gets ret 1
        self.lose: dict[str, set[int]] = {}  # per service: requests never answered
        self.delay: dict[str, Callable[[int], float]] = {}  # per service: a request's answer latency, s
        self.setpoints: list[tuple[int, np.ndarray]] = []  # (ns, xyz mm) of every servo request
        types = {'set_servo_cartesian_aa': 'MoveCartesian', 'set_gripper_position': 'GripperMove',
                 'set_mode': 'SetInt16', 'set_state': 'SetInt16', 'motion_enable': 'SetInt16ById'}
        for name in enabled:
            ctx.create_service(f'xarm_msgs/srv/{types[name]}', name, self._handler(name))
        pub = ctx.create_publisher('sensor_msgs/msg/JointState', 'joint_states', RELIABLE)
        ctx.create_timer(1.0 / arm_hz, lambda: pub.publish(dict_to_joint_state(HOME_JOINTS, g.ex.now_ns())))
        ctx.create_timer(0.5, lambda: pub.publish(dict_to_joint_state(dict.fromkeys(GRIPPER_JOINTS, 0.0),
                                                                       g.ex.now_ns())))

    def _handler(self, name):
        async def handle(request, response):
            self.requests[name] += 1
            number = self.requests[name]
            if name == 'set_servo_cartesian_aa':
                self.setpoints.append((self.ex.now_ns(), np.array(request.pose[:3], dtype=float)))
            if number in self.lose.get(name, ()):
                await Future()  # never answered (a request lost in a driver restart, a hung callback)
            latency = self.delay[name](number) if name in self.delay else self.answer_after_s
            if latency:
                answered = Future()
                self.ex.schedule(self.ex.now_ns() + int(latency * 1e9), lambda: answered.set_result(None))
                await answered
            refused = self.refuse.get(name)
            response.ret = 1 if refused is not None and refused(number) else self.ret.get(name, 0)
            return response
        return handle


def states_seen() -> tuple[list[np.ndarray], Callable]:
    """plus_x_then_close, keeping every observation/state it was given (the observed grasp state)."""
    seen: list[np.ndarray] = []

    def policy(obs, index):
        seen.append(obs['observation/state'].copy())
        return plus_x_then_close(obs, index)
    return seen, policy


ROS2 = {'backend': 'xarm_ros2', 'joint_states_topic': '/xarm/joint_states', 'zero_service': '',
        'execution_mode': 'sync', 'control_rate_hz': 10.0}
ALL_SERVICES = ('set_servo_cartesian_aa', 'set_gripper_position', 'set_mode', 'set_state', 'motion_enable')


def test_xarm_ros2_gripper_rate_does_not_make_observations_stale_and_grasp_follows_the_command(make_graph):
    seen, policy = states_seen()
    g = make_graph(policy=policy, **ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    g.ex.spin_for(0.6)
    assert g.start(task='lift').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.state.ended, 8.0), episode.summary()
    assert episode.state.value == 'finished' and episode.steps_executed == 40
    assert episode.safety.counts['stale_observation'] == 0
    assert driver.requests['set_gripper_position'] == 2  # opened at the start, closed from the second chunk
    # the driver keeps publishing drive_joint 0 (open); the state follows what the bridge commanded
    assert seen[0][6] == -1.0 and all(s[6] == s[7] == 1.0 for s in seen[2:])


@pytest.mark.parametrize(('service', 'disabled'), [('set_servo_cartesian_aa', True), ('set_gripper_position', True),
                                                  ('set_servo_cartesian_aa', False), ('set_gripper_position', False)])
def test_xarm_ros2_refused_commands_abort_the_episode_and_the_grasp_is_not_faked(make_graph, service, disabled):
    """Both services are off in xarm_ros2's default xarm_user_params.yaml; or the driver answers every
    setpoint ret 1 (a controller error). Neither may let the episode run to its step budget as
    ``finished``; an unsent gripper command must not become the observed grasp state."""
    seen, policy = states_seen()
    g = make_graph(policy=policy, **ROS2)
    driver = XArmDriver(g, 100.0, tuple(s for s in ALL_SERVICES if not (disabled and s == service)))
    if not disabled:
        driver.ret[service] = 1
    g.ex.spin_for(0.6)
    assert g.start(task='lift').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.state.ended, 8.0), episode.summary()
    assert episode.state.value == 'aborted' and '3 robot commands in a row failed' in episode.reason
    assert f'/xarm/{service}' in episode.reason and episode.steps_executed < 40
    assert episode.safety.counts['backend_error'] == 3
    assert all(s[6] == s[7] == -1.0 for s in seen)  # open as measured: the close never went out or was refused
    g.ex.spin_for(0.5)
    assert episode.state.value == 'aborted' and episode.safety.counts['backend_error'] == 3


@pytest.mark.parametrize('answer_after_s', [0.0, 0.008, 0.04])
def test_xarm_ros2_isolated_refusals_from_a_slow_driver_do_not_add_up(make_graph, answer_after_s):
    """A real driver answers after its round trip to the controller, while the servo stream keeps a call
    in flight nearly all the time: a command counts as gone through once its own calls are answered,
    so one refused setpoint in 40 (each counted) never makes "3 in a row"."""
    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES, answer_after_s=answer_after_s)
    driver.refuse['set_servo_cartesian_aa'] = lambda n: n % 40 == 0
    g.ex.spin_for(0.6)
    assert g.start(task='lift').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.state.ended, 10.0), episode.summary()
    assert episode.state.value == 'finished' and episode.steps_executed == 40, episode.reason
    assert episode.safety.counts['backend_error'] >= 2  # each refusal is counted, none ends the episode


def test_xarm_ros2_setpoint_refusals_do_not_resend_the_slow_gripper(make_graph):
    """Each failure used to re-send the gripper command, whose answer (about 0.5 s: xarm_ros2 waits for
    the arm to stop) then kept every later command unconfirmed, so refusals 0.6 s apart added up to an
    abort. Only a failed gripper command is sent again."""
    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    driver.delay['set_gripper_position'] = lambda n: 0.55
    g.ex.spin_for(0.6)
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: driver.requests['set_gripper_position'] >= 2, 5.0)  # opened, then closed
    first = driver.requests['set_servo_cartesian_aa'] + 20
    refused = {first, first + 60, first + 120}  # 0.6 s apart at 100 Hz
    driver.refuse['set_servo_cartesian_aa'] = lambda n: n in refused
    g.ex.spin_for(2.5)
    assert episode.state.value == 'running', episode.reason
    assert episode.safety.counts['backend_error'] == 3 and driver.requests['set_gripper_position'] == 2


def test_xarm_ros2_a_lost_answer_is_counted_and_the_servo_stream_resumes(make_graph):
    """A servo call the driver never answers used to stop the stream for good, silently: the episode
    ended "finished" with the arm frozen. It is given up after ANSWER_TIMEOUT_S, counted, shown."""
    from vt_policy_bridge.backends.xarm_ros2 import ANSWER_TIMEOUT_S

    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    g.ex.spin_for(0.6)
    assert g.start(task='lift').success
    episode = g.node.episode
    driver.lose['set_servo_cartesian_aa'] = {driver.requests['set_servo_cartesian_aa'] + 20}
    g.ex.spin_for(0.3)
    lost_at = driver.requests['set_servo_cartesian_aa']
    g.ex.spin_for(ANSWER_TIMEOUT_S + 0.2)
    assert driver.requests['set_servo_cartesian_aa'] > lost_at + 10  # streaming again after the give-up
    assert episode.safety.counts['backend_error'] == 1
    g.node.publish_status()
    g.ex.spin_for(0.05)
    assert f'no answer within {ANSWER_TIMEOUT_S:g} s' in g.status[-1].backend_error
    assert g.ex.spin_until(lambda: episode.state.ended, 8.0) and episode.state.value == 'finished'


SHORT_LATE_WINDOW_S = 2.0  # LATE_ANSWER_WINDOW_S (10 s) shortened, to keep the tests short


def running_episode(make_graph, settle_s: float = 0.0) -> tuple[Graph, XArmDriver]:
    """An xarm_ros2 'long' episode running against the driver double for ``settle_s``."""
    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    g.ex.spin_for(0.6)
    assert g.start(task='long').success
    g.ex.spin_for(settle_s)
    return g, driver


def running_with_short_late_window(make_graph, monkeypatch) -> tuple[Graph, XArmDriver]:
    """:func:`running_episode`, late answers taken for SHORT_LATE_WINDOW_S."""
    from vt_policy_bridge.backends import xarm_ros2

    monkeypatch.setattr(xarm_ros2, 'LATE_ANSWER_WINDOW_S', SHORT_LATE_WINDOW_S)
    return running_episode(make_graph)


def test_xarm_ros2_calls_a_hung_driver_never_answers_are_dropped_from_the_client(make_graph, monkeypatch, caplog):
    """A driver that takes every setpoint and never answers (a hung callback; it is still discovered):
    each call is given up on after ANSWER_TIMEOUT_S, so the stream sends about two a second, and
    rclpy kept every one of them pending for as long as the bridge ran. Now a call is listened to
    for LATE_ANSWER_WINDOW_S after its give-up, then removed from the client."""
    from vt_policy_bridge.backends.xarm_ros2 import ANSWER_TIMEOUT_S

    g, driver = running_with_short_late_window(make_graph, monkeypatch)
    backend, client = g.node.backend, g.node.backend._pose_client
    driver.lose['set_servo_cartesian_aa'] = set(range(driver.requests['set_servo_cartesian_aa'] + 1, 10**6))
    hung_for = SHORT_LATE_WINDOW_S + 6.0
    with caplog.at_level(logging.WARNING, logger='vt.policy.xarm_ros2'):
        g.ex.spin_for(hung_for)
    gave_up = [r.getMessage() for r in caplog.records if 'no answer within' in r.getMessage()]
    assert 1 <= len(gave_up) <= hung_for + 1  # a line a second at most, not one per give-up
    sent = driver.requests['set_servo_cartesian_aa']
    assert sent >= hung_for / ANSWER_TIMEOUT_S - 2  # given up on one after another: the leak's rate
    bound = (ANSWER_TIMEOUT_S + SHORT_LATE_WINDOW_S) / ANSWER_TIMEOUT_S + 2
    assert len(client.pending) <= bound < sent / 1.5
    assert backend.forgotten >= (hung_for - SHORT_LATE_WINDOW_S - 1.0) / ANSWER_TIMEOUT_S - 2


def test_xarm_ros2_an_answer_rclpy_had_taken_before_its_call_was_dropped_changes_nothing(make_graph, monkeypatch):
    """Under rclpy a future's done callbacks run as executor tasks: a response taken just before its
    call is dropped from the client still reaches the backend. The drop stands: that answer is not
    counted, and its refusal does not become the error shown. (The removal is made to keep the call
    here, as rclpy's taken response does.)"""
    from vt_policy_bridge.backends.xarm_ros2 import ANSWER_TIMEOUT_S

    g, driver = running_with_short_late_window(make_graph, monkeypatch)
    backend = g.node.backend
    monkeypatch.setattr(backend._pose_client, 'remove_pending_request', lambda future: None)
    late = driver.requests['set_servo_cartesian_aa'] + 1
    driver.delay['set_servo_cartesian_aa'] = lambda n: ANSWER_TIMEOUT_S + SHORT_LATE_WINDOW_S + 1.0 if n == late else 0.0
    driver.refuse['set_servo_cartesian_aa'] = lambda n: n == late
    g.ex.spin_for(ANSWER_TIMEOUT_S + SHORT_LATE_WINDOW_S + 0.5)
    assert backend.forgotten == 1
    answered, failures = backend.answered, backend.failures
    g.ex.spin_for(1.0)  # the refusal arrives
    assert backend.last_error.endswith(f'no answer within {ANSWER_TIMEOUT_S:g} s')
    assert backend.failures == failures and backend.answered > answered  # the others' answers, not this one's


def test_xarm_ros2_every_client_is_emptied_when_the_whole_driver_hangs(make_graph, monkeypatch):
    """Every service hangs (setpoints, the gripper, then the e-stop's set_state): each client ends up
    with nothing pending once the late-answer window has passed, not only the servo one."""
    from vt_policy_bridge.backends import xarm_ros2

    monkeypatch.setattr(xarm_ros2, 'GRIPPER_ANSWER_TIMEOUT_S', 1.0)
    g, driver = running_with_short_late_window(make_graph, monkeypatch)
    for name in ALL_SERVICES:
        driver.lose[name] = set(range(driver.requests[name] + 1, 10**6))
    g.ex.spin_for(3.0)
    assert g.trigger('/vt/policy/estop') is not None
    g.ex.spin_for(SHORT_LATE_WINDOW_S + 5.0)
    backend = g.node.backend
    clients = [backend._pose_client, backend._gripper_client, backend._mode_client, backend._state_client,
               backend._enable_client]
    assert driver.requests['set_gripper_position'] >= 2 and driver.requests['set_state'] >= 2  # hung calls made
    assert [len(c.pending) for c in clients] == [0] * 5
    assert backend.forgotten >= driver.requests['set_gripper_position'] - 1


def test_xarm_ros2_a_late_answer_counts_within_the_window_and_is_dropped_after_it(make_graph, monkeypatch):
    """An answer after the give-up is still taken (a late refusal is still reported), for
    LATE_ANSWER_WINDOW_S (shortened here); one later than that reaches nobody: its call was dropped
    from the client."""
    from vt_policy_bridge.backends.xarm_ros2 import ANSWER_TIMEOUT_S

    g, driver = running_with_short_late_window(make_graph, monkeypatch)
    backend = g.node.backend
    first = driver.requests['set_servo_cartesian_aa'] + 1
    late = {first: ANSWER_TIMEOUT_S + 1.0, first + 200: ANSWER_TIMEOUT_S + SHORT_LATE_WINDOW_S + 1.0}
    driver.delay['set_servo_cartesian_aa'] = lambda n: late.get(n, 0.0)
    driver.refuse['set_servo_cartesian_aa'] = lambda n: n in late
    g.ex.spin_for(ANSWER_TIMEOUT_S + 1.5)
    assert backend.last_error == '/xarm/set_servo_cartesian_aa: ret 1'  # the first: late, still reported
    answered = backend.answered
    g.ex.spin_for(2.0 + ANSWER_TIMEOUT_S + SHORT_LATE_WINDOW_S + 1.5)
    assert backend.forgotten == 1  # the second one: given up on, then dropped before its answer came
    assert backend.last_error.endswith(f'no answer within {ANSWER_TIMEOUT_S:g} s')  # its refusal never arrived
    assert backend.answered > answered


def test_xarm_ros2_a_driver_gone_mid_episode_aborts_it_and_is_logged_once_not_at_100_hz(make_graph, caplog):
    """The driver's services vanish (it crashed): every servo tick's call still fails and counts (the
    episode aborts), but the backend warned at each one, 100 lines a second for as long as the bridge
    ran. It warns when a service goes away, and says when it is back (the stream reaches it again)."""
    g, driver = running_episode(make_graph, settle_s=0.3)
    episode = g.node.episode
    services = {name: g.ex.bus_services.pop(name) for name in list(g.ex.bus_services) if name.startswith('/xarm/')}
    failures = g.node.backend.failures
    with caplog.at_level(logging.INFO, logger='vt.policy.xarm_ros2'):
        g.ex.spin_for(2.0)
        assert episode.state.value == 'aborted' and '3 robot commands in a row failed' in episode.reason
        assert g.node.backend.failures - failures >= 150  # every 10 ms servo call failed, counted
        gone = [r for r in caplog.records if r.name == 'vt.policy.xarm_ros2' and 'is not available' in r.getMessage()]
        assert [r.getMessage().split(' ')[0] for r in gone] == ['/xarm/set_servo_cartesian_aa']
        sent = driver.requests['set_servo_cartesian_aa']
        g.ex.bus_services.update(services)
        g.ex.spin_for(0.2)
    assert driver.requests['set_servo_cartesian_aa'] > sent  # the held pose is streamed to it again
    back = [r.getMessage() for r in caplog.records if 'is available again' in r.getMessage()]
    assert len(back) == 1 and back[0].startswith('/xarm/set_servo_cartesian_aa is available again (')


def test_xarm_ros2_an_arm_refusing_every_setpoint_is_warned_of_once_a_second(make_graph, caplog):
    """An arm in an error state answers every setpoint ret != 0: each refusal counts (the episode
    aborts), but was warned of at the 100 Hz servo rate; now at the start of the streak and then once
    a second, and once more when setpoints go through again."""
    g, driver = running_episode(make_graph, settle_s=0.3)
    episode = g.node.episode
    driver.ret['set_servo_cartesian_aa'] = 1
    with caplog.at_level(logging.INFO, logger='vt.policy.xarm_ros2'):
        g.ex.spin_for(2.5)
        refused = driver.requests['set_servo_cartesian_aa']
        driver.ret.clear()
        g.ex.spin_for(0.1)
    assert episode.state.value == 'aborted' and refused > 200  # the hold keeps streaming, every call refused
    lines = [r for r in caplog.records if r.name == 'vt.policy.xarm_ros2']
    warned = [r.getMessage() for r in lines if r.levelno == logging.WARNING]
    assert 2 <= len(warned) <= 3 and warned[0].startswith('/xarm/set_servo_cartesian_aa failed (1 in a row): ')
    assert [r.getMessage().split(',')[0] for r in lines if r.levelno == logging.INFO] == [
        '/xarm/set_servo_cartesian_aa goes through again']


def test_xarm_ros2_refusals_after_the_last_line_are_told_when_the_bridge_shuts_down(make_graph, caplog):
    """Half a second of refused setpoints and then the bridge stops: no later call brings the line
    that says how many more were refused, so the backend's disconnect tells them."""
    g, driver = running_episode(make_graph, settle_s=0.3)
    driver.ret['set_servo_cartesian_aa'] = 1
    with caplog.at_level(logging.WARNING, logger='vt.policy.xarm_ros2'):
        g.ex.spin_for(0.5)
        g.node.shutdown()
    warned = [r.getMessage() for r in caplog.records if r.name == 'vt.policy.xarm_ros2']
    assert warned[0].startswith('/xarm/set_servo_cartesian_aa failed (1 in a row): ')
    assert warned[-1].startswith('/xarm/set_servo_cartesian_aa failed ')
    assert 'more time(s) since the last line, before it stopped: ret 1 x' in warned[-1]


def test_xarm_ros2_a_gripper_answered_after_the_arm_stopped_is_waited_for(make_graph):
    """xarm_ros2 answers set_gripper_position only after the SDK has waited for the arm to stop (about
    0.5 s even at rest): that is no failure, and the grasp state follows once ret 0 arrives."""
    seen, policy = states_seen()
    g = make_graph(policy=policy, **ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    driver.delay['set_gripper_position'] = lambda n: 0.55
    g.ex.spin_for(0.6)
    assert g.start(task='lift').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.state.ended, 10.0), episode.summary()
    assert episode.state.value == 'finished' and episode.steps_executed == 40, episode.reason
    assert episode.safety.counts['backend_error'] == 0
    assert seen[0][6] == -1.0 and seen[-1][6] == 1.0  # closed once the driver said so


def _servo_steps(make_graph, stall_s: float) -> tuple[np.ndarray, int]:
    """mm per servo step of a 'long' episode whose 30th setpoint after step 5 is answered ``stall_s`` late."""
    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    g.ex.spin_for(0.6)
    assert g.start(task='long').success
    episode = g.node.episode
    assert g.ex.spin_until(lambda: episode.steps_executed >= 5, 5.0)
    slow = driver.requests['set_servo_cartesian_aa'] + 30
    driver.delay['set_servo_cartesian_aa'] = lambda n: stall_s if n == slow else 0.0
    g.ex.spin_for(1.5)
    assert episode.state.value == 'running' and episode.safety.counts['backend_error'] == 0
    stamps = np.array([t for t, _ in driver.setpoints])
    assert (stamps[slow] - stamps[slow - 1]) / 1e9 >= stall_s  # request k is setpoints[k - 1]
    xyz = np.array([p for _, p in driver.setpoints])
    return np.linalg.norm(np.diff(xyz, axis=0), axis=1), slow  # steps[k - 1]: request k -> k + 1


def test_xarm_ros2_the_servo_stream_catches_up_after_a_stall_without_a_jump(make_graph):
    """One setpoint answered 0.3 s late: the interpolated setpoint kept moving meanwhile, and sending it
    as is made the arm jump 10-30 mm in one 10 ms servo step. After the stall the stream catches up at
    the speed the same episode moves at without one."""
    stalled, slow = _servo_steps(make_graph, 0.3)
    smooth, _ = _servo_steps(make_graph, 0.0)
    window = slice(slow - 1, slow + 60)
    assert stalled[window].max() <= 1.5 * smooth[slow - 40 : slow + 60].max() + 0.1, (
        stalled[window].max(), smooth[slow - 40 : slow + 60].max())


def test_xarm_ros2_slow_joint_states_are_warned_about(make_graph, caplog):
    g = make_graph(**ROS2)
    XArmDriver(g, 4.0, ALL_SERVICES)  # slower than the 200 ms age limit
    with caplog.at_level(logging.WARNING):
        g.ex.spin_for(1.5)
    # the period is measured on the wall clock: a loaded machine delays the 4 Hz timer a little
    periods = [int(m.group(1)) for r in caplog.records if 'report_type:=dev' in r.getMessage()
               and (m := re.search(r'arrive every (\d+) ms, over the 200 ms age limit', r.getMessage()))]
    assert periods and all(240 <= p <= 400 for p in periods), [r.getMessage() for r in caplog.records]


def test_xarm_ros2_disabled_servo_service_reaches_status_and_diagnostics(make_graph):
    g = make_graph(**ROS2)
    XArmDriver(g, 100.0, ('set_gripper_position', 'set_mode', 'set_state', 'motion_enable'))
    g.ex.spin_for(0.6)
    assert g.start(task='lift').success
    g.ex.spin_for(0.8)
    g.node.publish_status()
    g.ex.spin_for(0.05)
    last = g.status[-1]
    assert '/xarm/set_servo_cartesian_aa is not available' in last.backend_error
    level, _, values = g.node.diagnostics.statuses()['policy bridge']
    assert level == 2 and 'set_servo_cartesian_aa' in values['backend_error'] and int(values['backend_failures']) > 10


def test_xarm_ros2_without_set_mode_does_not_connect_and_the_status_names_it(make_graph):
    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ('set_servo_cartesian_aa', 'set_gripper_position', 'set_state', 'motion_enable'))
    g.ex.spin_for(0.3)
    refused = g.start(task='lift')
    assert not refused.success and 'backend xarm_ros2 not connected' in refused.message
    assert '/xarm/set_mode is not available' in refused.message
    g.node.publish_status()
    g.ex.spin_for(0.05)
    assert '/xarm/set_mode is not available' in g.status[-1].backend_error
    assert driver.requests == {}  # neither motion_enable nor set_state(0) went out alone


def test_xarm_ros2_connects_by_itself_once_the_driver_services_appear(make_graph):
    """On ROS the driver's services are discovered a while after both nodes start: the first state tick
    finds none, and the bridge tries again every CONNECT_RETRY_S, so no start is needed to connect."""
    from vt_policy_bridge.bridge_node import CONNECT_RETRY_S

    g = make_graph(**ROS2)
    g.ex.spin_for(0.5)
    assert not g.node.backend.connected and 'are not available' in g.node.backend_error
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    appeared = g.ex.now_ns()
    assert g.ex.spin_until(lambda: g.node.backend.connected, CONNECT_RETRY_S + 1.0)
    assert (g.ex.now_ns() - appeared) / 1e9 <= CONNECT_RETRY_S + 0.2 and g.node.backend_error == ''
    g.ex.spin_for(0.1)  # the setup calls are answered
    assert driver.requests == {'motion_enable': 1, 'set_mode': 1, 'set_state': 1}
    g.node.publish_status()
    g.ex.spin_for(0.05)
    assert g.status[-1].backend_connected and g.status[-1].backend_error == ''
    assert g.start(task='lift').success


def test_xarm_ros2_estop_without_set_state_answers_false_but_latches(make_graph):
    g = make_graph(**ROS2)  # no driver: /xarm/set_state does not exist
    answer = g.trigger('/vt/policy/estop')
    assert not answer.success and 'e-stop latched' in answer.message and '/xarm/set_state' in answer.message
    assert g.node.state == 'estopped' and '/xarm/set_state' in g.status[-1].backend_error
    refused = g.start(task='lift')
    assert not refused.success and 'e-stop is latched' in refused.message


def test_xarm_ros2_estop_answers_what_the_driver_answered(make_graph):
    g = make_graph(**ROS2)
    driver = XArmDriver(g, 100.0, ALL_SERVICES)
    g.ex.spin_for(0.3)
    answer = g.trigger('/vt/policy/estop')
    assert answer.success, answer.message
    assert driver.requests['set_state'] == 1  # the stop (the bridge connected before the driver was up)
    assert g.trigger('/vt/policy/reset').success
    driver.ret['set_state'] = 1
    answer = g.trigger('/vt/policy/estop')
    assert not answer.success and 'answered the stop with ret 1' in answer.message and g.node.state == 'estopped'


def test_construction_does_no_robot_io_and_an_unreachable_arm_is_a_status_not_a_traceback() -> None:
    """``vt-graph check`` constructs every node without spinning: the bridge must not dial the arm
    there. Spinning, the real SDK's connect to an address where no xArm listens (it raises a bare
    ``Exception``) becomes the status's ``backend_error``."""
    import socket

    from vt_policy_bridge.bridge_node import BridgeNode
    from vt_runtime.executor import Executor

    ex = Executor(realtime=True)
    with socket.socket() as probe:  # a local port nothing listens on
        probe.bind(('127.0.0.1', 0))
        free_port = probe.getsockname()[1]
    node = ex.spawn(BridgeNode, 'bridge', parameters={
        'backend': 'xarm_sdk', 'xarm_ip': '127.0.0.1', 'urdf_path': str(Path(__file__).resolve().parents[3]
                                                                          / 'config' / 'urdf' / 'xarm7_vt.urdf'),
        'policy_port': free_port, 'zero_service': ''})
    try:
        # built, not dialled: no connection attempt, so no error yet
        assert node.backend is not None and node.backend.api is None and node.backend_error == ''
        assert ex.spin_until(lambda: node.backend_error != '', timeout_s=20.0)
        assert 'xarm_sdk backend: cannot connect to the xArm at 127.0.0.1' in node.backend_error
        assert not node.backend.connected and not ex.callback_errors
    finally:
        ex.shutdown()
