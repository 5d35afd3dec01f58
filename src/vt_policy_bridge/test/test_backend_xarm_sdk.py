"""The SDK backend's exact command sequence, checked against a recording double of ``XArmAPI``
(the robot SDK is the one thing we may fake): setup, servo streaming with interpolation, mode 7,
the gripper, error codes, the e-stop."""

from __future__ import annotations

import logging
import math
import time

import numpy as np
import pytest

from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends.base import BackendOptions
from vt_policy_bridge.backends.xarm_sdk import XArmSdkBackend
from vt_policy_bridge.errors import BackendError, NotConnectedError
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.rotations import rotvec_to_matrix

START_MM_AA = [400.0, 0.0, 300.0, math.pi, 0.0, 0.0]


class RecordingXArmAPI:
    """Records every call as (name, args, kwargs); answers like the SDK (code, value) with is_radian=True."""

    def __init__(self, ip: str, report_type: str = 'rich') -> None:
        self.ip = ip
        self.report_type = report_type
        self.connected = True
        self.calls: list[tuple[str, tuple, dict]] = []
        self.fail: dict[str, int] = {}
        self.report = ReportCache()

    # the SDK's report-stream cache (read without a command): properties of XArmAPI
    @property
    def arm(self):
        return self.report

    @property
    def angles(self):
        return list(self.report.angles)

    @property
    def position(self):
        return list(self.report.position)

    def _record(self, name, *args, **kwargs):
        self.calls.append((name, args, kwargs))
        return self.fail.get(name, 0)

    def clean_warn(self): return self._record('clean_warn')
    def clean_error(self): return self._record('clean_error')
    def motion_enable(self, enable=True, servo_id=None): return self._record('motion_enable', enable=enable)
    def set_mode(self, mode=0, detection_param=0): return self._record('set_mode', mode)
    def set_state(self, state=0): return self._record('set_state', state=state)
    def set_gripper_mode(self, mode, **kw): return self._record('set_gripper_mode', mode)
    def set_gripper_enable(self, enable, **kw): return self._record('set_gripper_enable', enable)
    def set_gripper_speed(self, speed, **kw): return self._record('set_gripper_speed', speed)

    def set_gripper_position(self, pos, wait=False, speed=None, auto_enable=False, timeout=None, **kw):
        return self._record('set_gripper_position', pos, wait=wait)

    def set_servo_cartesian_aa(self, axis_angle_pose, speed=None, mvacc=None, is_radian=None, **kw):
        return self._record('set_servo_cartesian_aa', [round(v, 6) for v in axis_angle_pose], is_radian=is_radian)

    def set_position_aa(self, axis_angle_pose, speed=None, mvacc=None, mvtime=None, is_radian=None, wait=False, **kw):
        return self._record('set_position_aa', [round(v, 6) for v in axis_angle_pose], speed=round(speed, 6),
                            mvacc=mvacc, is_radian=is_radian, wait=wait)

    def get_position_aa(self, is_radian=None):
        return self._record('get_position_aa', is_radian=is_radian), list(START_MM_AA)

    def get_servo_angle(self, servo_id=None, is_radian=None, is_real=False):
        return self._record('get_servo_angle', is_radian=is_radian), [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]

    def get_gripper_position(self, **kw):
        return self._record('get_gripper_position'), 212.5

    def emergency_stop(self):
        self.calls.append(('emergency_stop', (), {}))

    def disconnect(self):
        self.calls.append(('disconnect', (), {}))


class ReportCache:
    """What the SDK's report thread keeps up to date (``XArm.reported``, ``angles``, ``position``)."""

    def __init__(self) -> None:
        self.reported = True
        self.angles = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
        self.position = [400.0, 0.0, 300.0, math.pi, 0.0, 0.0]  # mm, roll-pitch-yaw rad


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


UNBOUNDED = {'stream_limit': None}  # for the tests of the ramp itself, stepped slower than its rate


def make(mode: int = 1, thread: bool = False, rate: float = 200.0, kinematics=None, **options):
    apis: list[RecordingXArmAPI] = []
    clock = Clock()

    def factory(ip: str, report_type: str) -> RecordingXArmAPI:
        apis.append(RecordingXArmAPI(ip, report_type))
        return apis[-1]

    settings = {'ip': '192.168.1.185', 'mode': mode, 'api_factory': factory, 'stream_thread': thread,
                'servo_rate_hz': rate}
    if not thread:
        settings['clock'] = clock
    backend = XArmSdkBackend(BackendOptions(clock_ns=lambda: 7, arm_joints=DEFAULT_ARM_JOINTS, period_s=0.1,
                                            settings=settings, kinematics=kinematics, **options))
    return backend, apis, clock


def names(api, start=0):
    return [c[0] for c in api.calls[start:]]


def test_connect_sequence_in_servo_mode():
    backend, apis, _ = make()
    backend.connect()
    api = apis[0]
    assert api.ip == '192.168.1.185'
    assert api.calls == [
        ('clean_warn', (), {}), ('clean_error', (), {}), ('motion_enable', (), {'enable': True}),
        ('set_mode', (1,), {}), ('set_state', (), {'state': 0}),
        ('set_gripper_mode', (0,), {}), ('set_gripper_enable', (True,), {}), ('set_gripper_speed', (2000.0,), {}),
        ('get_position_aa', (), {'is_radian': True}), ('get_servo_angle', (), {'is_radian': True}),
    ]


def test_targets_are_interpolated_over_one_period_and_streamed():
    backend, apis, clock = make(**UNBOUNDED)
    backend.connect()
    api = apis[0]
    start = len(api.calls)
    target = Pose(np.array([0.41, 0.0, 0.29]), rotvec_to_matrix([math.pi, 0, 0]))
    backend.send_pose_target(target)
    sent = []
    for _ in range(5):  # the streamer's ticks, 5 ms apart at 200 Hz... over 20 ms
        backend.streamer.step()
        sent.append(api.calls[-1])
        clock.t += 0.025
    assert names(api, start) == ['set_servo_cartesian_aa'] * 5
    xs = [call[1][0][0] for call in sent]
    zs = [call[1][0][2] for call in sent]
    assert xs == pytest.approx([400.0, 402.5, 405.0, 407.5, 410.0])   # millimetres, linear in time
    assert zs == pytest.approx([300.0, 297.5, 295.0, 292.5, 290.0])
    assert all(call[2] == {'is_radian': True} for call in sent)
    assert sent[-1][1][0][3:] == pytest.approx([math.pi, 0, 0], abs=1e-6)
    clock.t += 0.5
    backend.streamer.step()
    assert api.calls[-1][1][0][:3] == pytest.approx([410.0, 0.0, 290.0])  # and then it stays at the target


def test_a_new_target_ramps_from_the_current_setpoint_not_the_old_target():
    backend, apis, clock = make(**UNBOUNDED)
    backend.connect()
    backend.send_pose_target(Pose(np.array([0.42, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    clock.t += 0.05  # halfway to 420 mm
    backend.send_pose_target(Pose(np.array([0.42, 0.02, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    backend.streamer.step()
    assert apis[0].calls[-1][1][0][:2] == pytest.approx([410.0, 0.0])


def test_rotation_is_interpolated_geodesically():
    backend, apis, clock = make(**UNBOUNDED)
    backend.connect()
    target = Pose(np.array([0.4, 0.0, 0.3]), rotvec_to_matrix([0, 0, 0.2]) @ rotvec_to_matrix([math.pi, 0, 0]))
    backend.send_pose_target(target)
    clock.t += 0.05
    backend.streamer.step()
    sent = np.array(apis[0].calls[-1][1][0][3:])
    halfway = rotvec_to_matrix([0, 0, 0.1]) @ rotvec_to_matrix([math.pi, 0, 0])
    np.testing.assert_allclose(rotvec_to_matrix(sent), halfway, atol=1e-5)


def test_hold_freezes_the_setpoint():
    backend, apis, clock = make(**UNBOUNDED)
    backend.connect()
    backend.send_pose_target(Pose(np.array([0.42, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    clock.t += 0.05
    backend.streamer.step()  # halfway (the thread streams at 200 Hz)
    backend.hold()
    for _ in range(3):
        clock.t += 0.05
        backend.streamer.step()
        assert apis[0].calls[-1][1][0][0] == pytest.approx(410.0)


def test_a_blocked_send_neither_lunges_nor_moves_on_after_a_hold():
    """A setpoint send that blocked 0.3 s (a slow link) left the ramp ahead of the arm; sent as is, the
    arm jumped ~90 mm in one servo step. Setpoints stay within the safety limits' speed of the last
    one sent, and a hold stands where the arm was last sent, not where the ramp had got to. A backend
    built without naming a bound (a script, not the bridge) gets the safety layer's default one."""
    from vt_policy_bridge.backends.streaming import StreamLimit

    backend, apis, clock = make()
    assert backend.streamer.limit == StreamLimit.from_steps(0.03, 0.15, 0.1)  # the safety defaults: 0.375 m/s
    backend.connect()
    dt = backend.streamer.period_s

    def sent_x() -> float:
        return apis[0].calls[-1][1][0][0]

    backend.send_pose_target(Pose(np.array([0.43, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    clock.t += dt
    backend.streamer.step()
    before = sent_x()
    clock.t += 0.3  # the next send comes 0.3 s late: the ramp has reached the target meanwhile
    backend.streamer.step()
    assert sent_x() - before <= 375.0 * dt * 1.001  # mm: one step at the speed bound, not the 27 mm left
    backend.hold()
    held = sent_x()
    for _ in range(5):
        clock.t += dt
        backend.streamer.step()
        assert sent_x() == pytest.approx(held)


def test_streaming_thread_runs_at_the_configured_rate():
    backend, apis, _ = make(thread=True, rate=200.0)
    begin = time.monotonic()
    backend.connect()

    def sent() -> int:
        return names(apis[0]).count('set_servo_cartesian_aa')

    try:
        backend.send_pose_target(Pose(np.array([0.41, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
        while sent() < 100 and time.monotonic() - begin < 10.0:  # a loaded machine only makes it slower
            time.sleep(0.01)
        count, elapsed = sent(), time.monotonic() - begin
    finally:
        backend.disconnect()
    assert count >= 100, f'{count} servo commands in {elapsed:.1f} s'
    # never faster than the rate: after a stall the streamer restarts its grid instead of bursting
    assert count <= 200.0 * elapsed * 1.05 + 2, f'{count} servo commands in {elapsed:.3f} s at 200 Hz'
    assert names(apis[0])[-3:] == ['set_mode', 'set_state', 'disconnect']
    assert apis[0].calls[-3] == ('set_mode', (0,), {})


def test_servo_rate_below_100_hz_is_refused():
    with pytest.raises(ValueError, match='>= 100 Hz'):
        make(rate=50.0)


def test_mode_7_sends_one_online_planned_target_per_step():
    backend, apis, _ = make(mode=7)
    backend.connect()
    api = apis[0]
    assert ('set_mode', (7,), {}) in api.calls
    backend.send_pose_target(Pose(np.array([0.41, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    backend.send_pose_target(Pose(np.array([0.42, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    planned = [c for c in api.calls if c[0] == 'set_position_aa']
    assert planned[0][1][0][:3] == pytest.approx([410.0, 0.0, 300.0])
    assert planned[1][2] == {'speed': pytest.approx(100.0), 'mvacc': 1000.0, 'is_radian': True, 'wait': False}
    assert 'set_servo_cartesian_aa' not in names(api)


def test_gripper_closure_maps_to_pulses_850_open():
    backend, apis, _ = make()
    backend.connect()
    backend.send_gripper(1.0)
    backend.send_gripper(0.0)
    backend.send_gripper(0.25)
    assert [c[1][0] for c in apis[0].calls if c[0] == 'set_gripper_position'] == [0.0, 850.0, 637.5]


def test_read_state_reports_arm_gripper_and_pose():
    backend, apis, _ = make()
    backend.connect()
    assert apis[0].report_type == 'real'  # the 100 Hz real-time report (port 30003)
    state = backend.read_state()
    assert state.joint_names == (*DEFAULT_ARM_JOINTS, 'drive_joint')
    np.testing.assert_allclose(state.joint_positions[:7], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7])
    assert state.gripper_closure == pytest.approx(0.75)  # 212.5 of 850 pulses: 3/4 closed
    assert state.joint_positions[7] == pytest.approx(0.75 * 0.85)
    np.testing.assert_allclose(state.ee_pose.position, [0.4, 0.0, 0.3])
    np.testing.assert_allclose(state.ee_pose.rotation, rotvec_to_matrix([math.pi, 0, 0]), atol=1e-12)


def test_reading_the_arm_sends_no_command_so_the_setpoint_stream_never_waits_for_it():
    """The SDK sends every command over one socket under one lock: a read command would delay the
    next servo setpoint by its round trip. Arm joints come from the report cache; the gripper (a
    Modbus command) is read once per gripper_read_period_s and carries its own stamp."""
    stamps = iter(range(1_000, 10**9, 1_000))
    backend, apis, clock = make()
    backend.options = BackendOptions(clock_ns=lambda: next(stamps), arm_joints=DEFAULT_ARM_JOINTS, period_s=0.1)
    backend.connect()
    api = apis[0]
    start = len(api.calls)
    states = []
    for _ in range(10):  # 10 reads over 90 ms at the bridge's 30 Hz + per-tick reads
        states.append(backend.read_state())
        clock.t += 0.01
    assert names(api, start) == ['get_gripper_position']
    assert all(s.gripper_stamp_ns == states[0].stamp_ns for s in states)
    assert states[-1].stamp_ns > states[0].stamp_ns
    api.report.angles = [0.0] * 7
    clock.t += 0.02  # a period after the first read
    state = backend.read_state()
    assert names(api, start) == ['get_gripper_position'] * 2 and state.gripper_stamp_ns == state.stamp_ns
    assert state.joint_positions[:7].tolist() == [0.0] * 7


def test_the_report_cache_is_trusted_only_once_it_agrees_with_a_command_read():
    """Before its first report the SDK's cache holds defaults (zeros): never take those for the arm."""
    backend, apis, _ = make()
    backend.connect()
    api = apis[0]
    api.report.angles = [0.0] * 7  # the SDK's initial cache, the report thread not through yet
    start = len(api.calls)
    state = backend.read_state()
    assert names(api, start)[0] == 'get_servo_angle' and state.joint_positions[0] == pytest.approx(0.1)
    api.report.angles = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]  # the first report arrived
    start = len(api.calls)
    backend.read_state()
    api.report.angles = [0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]  # from now on the cache is followed
    assert backend.read_state().joint_positions[0] == pytest.approx(0.15)
    assert 'get_servo_angle' not in names(api, start)


def test_while_the_report_socket_is_down_the_arm_is_read_by_command():
    backend, apis, _ = make()
    backend.connect()
    apis[0].report.reported = False
    start = len(apis[0].calls)
    state = backend.read_state()
    assert names(apis[0], start) == ['get_servo_angle', 'get_gripper_position'] and state.ee_pose is None
    np.testing.assert_allclose(state.joint_positions[:7], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7])


def test_setup_error_code_names_the_call():
    backend, apis, _ = make()

    def failing(ip, report_type):
        api = RecordingXArmAPI(ip, report_type)
        api.fail['set_mode'] = 9
        apis.append(api)
        return api

    backend._factory = failing
    with pytest.raises(BackendError, match=r'set_mode\(\) returned code 9'):
        backend.connect()


def test_failing_setpoints_are_counted_not_raised():
    backend, apis, _ = make()
    backend.connect()
    apis[0].fail['set_servo_cartesian_aa'] = 1
    assert backend.streamer.step() is None
    assert backend.streamer.stats.send_errors == 1 and 'code 1' in backend.streamer.stats.last_error


def test_an_arm_refusing_every_setpoint_is_logged_once_a_second_not_at_the_stream_rate(caplog):
    """An arm in an error state refuses every setpoint: each one is counted, but the streamer warned
    at each, 200 lines a second. It warns at the first of a streak and then once a second, and says
    when setpoints go through again."""
    from vt_policy_bridge.failure_log import FAILURE_LOG_PERIOD_S

    backend, apis, clock = make()
    backend.connect()
    backend.send_pose_target(Pose(np.array([0.41, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    apis[0].fail['set_servo_cartesian_aa'] = 1
    period = backend.streamer.period_s
    with caplog.at_level(logging.INFO, logger='vt.policy.streaming'):
        for _ in range(int(2.5 * FAILURE_LOG_PERIOD_S / period)):  # 2.5 s of the 200 Hz stream
            backend.streamer.step()
            clock.t += period
        apis[0].fail.clear()
        assert backend.streamer.step() is not None
    assert backend.streamer.stats.send_errors == int(2.5 * FAILURE_LOG_PERIOD_S / period)  # every one counted
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warned) == 3 and warned[0].startswith('servo setpoint failed (1 in a row')
    assert [r.getMessage() for r in caplog.records if r.levelno == logging.INFO] == [
        'servo setpoint goes through again, after 500 failed in a row']


def test_estop_then_clear_stop():
    backend, apis, _ = make()
    backend.connect()
    api = apis[0]
    backend.stop()
    assert api.calls[-1][0] == 'emergency_stop'
    assert backend.streamer.step() is None  # paused: nothing streams to a stopped arm
    start = len(api.calls)
    backend.clear_stop()
    assert names(api, start) == ['clean_warn', 'clean_error', 'motion_enable', 'set_mode', 'set_state',
                                 'get_position_aa', 'get_servo_angle']  # the TCP pose is checked against FK
    assert backend.streamer.step() is not None


def test_commands_before_connect_are_refused():
    backend, _, _ = make()
    with pytest.raises(NotConnectedError):
        backend.send_pose_target(Pose(np.zeros(3), np.eye(3)))
    with pytest.raises(BackendError, match='no robot ip'):
        XArmSdkBackend(BackendOptions(clock_ns=lambda: 0, arm_joints=DEFAULT_ARM_JOINTS)).connect()


def test_the_recording_double_matches_the_real_sdk_signatures():
    """Every method the double offers exists on the real ``XArmAPI`` and takes parameters of the same
    names in the same order, so a call the backend makes against the double binds against the SDK."""
    import inspect

    from xarm.wrapper import XArmAPI

    # the report cache the backend reads, on the real SDK (built without connecting)
    real = XArmAPI('192.0.2.1', is_radian=True, report_type='real', do_not_open=True)
    assert real.arm._report_type == 'real' and real.arm.reported is False
    assert len(real.angles) == 7 and len(real.position) == 6
    for name in ('arm', 'angles', 'position'):
        assert isinstance(getattr(XArmAPI, name), property), name
    for name, method in inspect.getmembers(RecordingXArmAPI, inspect.isfunction):
        if name.startswith('_'):
            continue
        assert hasattr(XArmAPI, name), f'XArmAPI has no {name}'
        real = [p for p in inspect.signature(getattr(XArmAPI, name)).parameters.values()
                if p.kind is not p.VAR_KEYWORD]
        ours = [p for p in inspect.signature(method).parameters.values() if p.kind is not p.VAR_KEYWORD]
        real_names = [p.name for p in real]
        our_names = [p.name for p in ours]
        assert set(our_names) <= set(real_names), (name, our_names, real_names)
        # the parameters the double takes appear in the same order in the SDK
        assert sorted(our_names, key=real_names.index) == our_names, (name, our_names, real_names)


def test_a_controller_tcp_offset_other_than_ee_frame_is_refused_at_connect_and_clear_stop(urdf_path, kinematics):
    """UFACTORY's default TCP offset (0) reports the flange: 172 mm short of link_tcp, which the
    first servo ramp would cover in one period. Connect compares the controller's TCP pose with
    FK(ee_frame) of its joints and refuses before anything moves."""
    from vt_policy_bridge.backends.dry_run import HOME_JOINTS
    from vt_policy_bridge.backends.streaming import pose_to_mm_aa
    from vt_policy_bridge.kinematics import EeKinematics

    home = [HOME_JOINTS[n] for n in DEFAULT_ARM_JOINTS]
    flange = pose_to_mm_aa(Pose.from_matrix(EeKinematics.from_file(urdf_path, ee_frame='link_eef').pose(
        dict(zip(DEFAULT_ARM_JOINTS, home, strict=True)))))
    reported = {'pose': flange}

    class Arm(RecordingXArmAPI):
        def get_position_aa(self, is_radian=None):
            return self._record('get_position_aa', is_radian=is_radian), list(reported['pose'])

        def get_servo_angle(self, servo_id=None, is_radian=None, is_real=False):
            return self._record('get_servo_angle', is_radian=is_radian), list(home)

    backend, apis, _ = make(kinematics=kinematics)
    backend._factory = lambda ip, report_type: apis.append(Arm(ip, report_type)) or apis[-1]
    with pytest.raises(BackendError, match=r'FK\(link_tcp\) of its joints is \[400\.0, .*: 172\.0 mm and 0\.000 rad'
                                           r' apart .*TCP offset'):
        backend.connect()
    assert not backend.connected and apis[0].calls[-1][0] == 'disconnect'
    assert 'set_servo_cartesian_aa' not in names(apis[0])
    reported['pose'] = list(START_MM_AA)  # TCP offset set: FK(link_tcp) of the home joints, within 0.2 mm
    backend.connect()
    assert backend.connected
    backend.stop()
    reported['pose'] = flange  # someone reset the TCP offset while the arm was stopped
    with pytest.raises(BackendError, match='172.0 mm'):
        backend.clear_stop()
    assert backend.streamer.step() is None  # still paused: nothing streams


def test_setpoints_refused_right_before_the_backend_disconnects_are_told(caplog):
    """Half a second of refused setpoints and then the bridge shuts down: the once-a-second line
    never came, so stopping the stream tells them."""
    backend, apis, clock = make()
    backend.connect()
    backend.send_pose_target(Pose(np.array([0.41, 0.0, 0.3]), rotvec_to_matrix([math.pi, 0, 0])))
    apis[0].fail['set_servo_cartesian_aa'] = 1
    with caplog.at_level(logging.WARNING, logger='vt.policy.streaming'):
        for _ in range(100):  # 0.5 s of the 200 Hz stream
            backend.streamer.step()
            clock.t += backend.streamer.period_s
        backend.disconnect()
    warned = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert warned[0].startswith('servo setpoint failed (1 in a row')
    assert warned[-1].startswith('servo setpoint failed 99 more time(s) since the last line, before it stopped')
