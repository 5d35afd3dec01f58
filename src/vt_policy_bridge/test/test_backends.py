"""The dry-run backend closes the loop; the xarm_ros2 backend calls xarm_api's services (served
by a test double of the xArm driver in the in-process executor); the registry finds backends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vt_msgs_py.convert import dict_to_joint_state
from vt_msgs_py.errors import ConfigError
from vt_policy_bridge.actions import Pose
from vt_policy_bridge.backends import available_backends, backend_class, make_backend
from vt_policy_bridge.backends.base import BackendOptions
from vt_policy_bridge.backends.dry_run import HOME_JOINTS, DryRunBackend
from vt_policy_bridge.backends.xarm_ros2 import XArmRos2Backend
from vt_policy_bridge.errors import BackendError
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_policy_bridge.rotations import rotvec_to_matrix
from vt_runtime.context import RELIABLE
from vt_runtime.executor import Executor

DOWN = rotvec_to_matrix([math.pi, 0, 0])


def test_registry_lists_built_ins_and_explains_sim():
    assert {'dry_run', 'xarm_sdk', 'xarm_ros2'} <= set(available_backends())
    assert backend_class('dry_run') is DryRunBackend
    if 'sim' not in available_backends():
        with pytest.raises(ConfigError, match='comes with vt_sim'):
            backend_class('sim')


def test_dry_run_integrates_pose_targets_into_consistent_joint_states(kinematics):
    backend = make_backend('dry_run', BackendOptions(clock_ns=lambda: 42, arm_joints=DEFAULT_ARM_JOINTS,
                                                     kinematics=kinematics))
    with backend:
        start = backend.read_state()
        assert start.stamp_ns == 42 and start.gripper_closure == 0.0
        np.testing.assert_allclose(kinematics.pose(start.positions())[:3, 3], [0.4, 0.0, 0.3], atol=2e-4)
        target = Pose(np.array([0.42, 0.03, 0.25]), rotvec_to_matrix([0, 0, 0.1]) @ DOWN)
        backend.send_pose_target(target)
        backend.send_gripper(1.0)
        state = backend.read_state()
        reached = kinematics.pose(state.positions())
        np.testing.assert_allclose(reached[:3, 3], target.position, atol=1e-5)
        np.testing.assert_allclose(reached[:3, :3], target.rotation, atol=1e-4)
        assert state.gripper_closure == 1.0 and state.positions()['drive_joint'] == pytest.approx(0.85)
        assert [k for k, _, _ in backend.commands] == ['connect', 'pose', 'gripper']


def test_dry_run_joint_targets_and_estop(kinematics):
    backend = DryRunBackend(BackendOptions(clock_ns=lambda: 0, arm_joints=DEFAULT_ARM_JOINTS, kinematics=kinematics))
    backend.connect()
    backend.send_joint_target(dict(HOME_JOINTS, joint4=-5.0))
    assert backend.read_state().positions()['joint4'] == pytest.approx(-0.19198)  # clamped into the URDF limits
    backend.stop()
    with pytest.raises(BackendError, match='e-stopped'):
        backend.send_gripper(1.0)
    backend.clear_stop()
    backend.send_gripper(1.0)


class FakeXArmDriver:
    """A test double of xarm_ros2's ``ufactory_driver``: its services (as enabled for the bridge) and joint states."""

    def __init__(self, ex: Executor, enabled: tuple[str, ...]) -> None:
        self.ctx = ex.create_context('ufactory_driver', namespace='xarm')
        self.requests: list[tuple[str, object]] = []
        types = {'set_servo_cartesian_aa': 'MoveCartesian', 'set_servo_cartesian': 'MoveCartesian',
                 'set_gripper_position': 'GripperMove', 'set_mode': 'SetInt16', 'set_state': 'SetInt16',
                 'motion_enable': 'SetInt16ById'}
        for name in enabled:
            self.ctx.create_service(f'xarm_msgs/srv/{types[name]}', name, self._handler(name))
        self.joints = self.ctx.create_publisher('sensor_msgs/msg/JointState', 'joint_states', RELIABLE)

    def _handler(self, name):
        def handle(request, response):
            self.requests.append((name, request))
            response.ret = 0
            return response
        return handle

    def named(self, name):
        return [r for n, r in self.requests if n == name]


@pytest.fixture
def ros2(kinematics):
    from vt_policy_bridge.backends.xarm_ros2 import register_xarm_services

    register_xarm_services()
    ex = Executor(realtime=False, start_ns=1_000_000_000)
    driver = FakeXArmDriver(ex, ('set_servo_cartesian_aa', 'set_gripper_position', 'set_mode', 'set_state',
                                 'motion_enable'))
    ctx = ex.create_context('bridge_node')
    backend = XArmRos2Backend(BackendOptions(clock_ns=ctx.now_ns, arm_joints=DEFAULT_ARM_JOINTS, period_s=0.1,
                                             kinematics=kinematics, ctx=ctx, settings={'servo_rate_hz': 100.0}))
    yield ex, driver, backend
    ex.shutdown()


def test_xarm_ros2_connect_puts_the_arm_in_servo_mode(ros2):
    ex, driver, backend = ros2
    backend.connect()
    ex.spin_for(0.01)
    assert [n for n, _ in driver.requests] == ['motion_enable', 'set_mode', 'set_state']
    enable, mode, state = (r for _, r in driver.requests)
    assert (enable.id, enable.data, mode.data, state.data) == (8, 1, 1, 0)


def test_xarm_ros2_streams_interpolated_targets_in_mm_and_radians(ros2):
    ex, driver, backend = ros2
    backend.connect()
    arm = dict(HOME_JOINTS)
    driver.joints.publish(dict_to_joint_state(arm, ex.now_ns()))  # the arm part
    driver.joints.publish(dict_to_joint_state({'drive_joint': 0.0}, ex.now_ns()))  # the gripper, separately
    ex.spin_for(0.005)
    state = backend.read_state()
    assert state.joint_names == (*DEFAULT_ARM_JOINTS, 'drive_joint') and state.gripper_closure == 0.0
    target = Pose(np.array([0.41, 0.0, 0.29]), DOWN)
    backend.send_pose_target(target)
    ex.spin_for(0.2)
    poses = [np.asarray(r.pose, dtype=float) for r in driver.named('set_servo_cartesian_aa')]
    assert 18 <= len(poses) <= 21  # 100 Hz for 0.2 s
    np.testing.assert_allclose(poses[-1][:3], [410.0, 0.0, 290.0], atol=1e-3)   # float32 millimetres
    np.testing.assert_allclose(np.abs(poses[-1][3]), math.pi, atol=1e-5)
    xs = np.array([p[0] for p in poses[:12]])
    steps = np.diff(xs[:10])
    assert 400.0 < xs[0] < 401.5 and np.allclose(steps, 1.0, atol=0.01)  # 1 mm per 10 ms: a 100 ms ramp
    assert xs[11] == pytest.approx(410.0, abs=1e-3)
    backend.send_gripper(1.0)
    ex.spin_for(0.01)
    (grip,) = driver.named('set_gripper_position')
    assert grip.pos == 0.0 and grip.wait is False
    backend.stop()
    ex.spin_for(0.05)
    assert driver.named('set_state')[-1].data == 4
    count = len(driver.named('set_servo_cartesian_aa'))
    ex.spin_for(0.1)
    assert len(driver.named('set_servo_cartesian_aa')) == count  # nothing streams after the stop
    with pytest.raises(BackendError, match='stopped'):
        backend.send_pose_target(target)


def test_xarm_ros2_missing_service_is_counted_and_named(kinematics):
    from vt_policy_bridge.backends.xarm_ros2 import register_xarm_services

    register_xarm_services()
    with Executor(realtime=False) as ex:
        FakeXArmDriver(ex, ('set_mode', 'set_state', 'motion_enable'))  # set_servo_cartesian_aa not enabled
        ctx = ex.create_context('bridge_node')
        backend = XArmRos2Backend(BackendOptions(clock_ns=ctx.now_ns, arm_joints=DEFAULT_ARM_JOINTS, ctx=ctx))
        backend.connect()
        backend.send_pose_target(Pose(np.array([0.4, 0.0, 0.3]), DOWN))
        ex.spin_for(0.05)
        assert backend.failures >= 1 and 'xarm_user_params.yaml' in backend.last_error
        assert '/xarm/set_servo_cartesian_aa' in backend.last_error
        with pytest.raises(BackendError, match='no /xarm/joint_states'):
            backend.read_state()


def test_xarm_ros2_connect_fails_naming_the_missing_setup_services_and_sends_none(kinematics):
    """Without motion_enable and set_mode the arm never enters servo mode: connect must not succeed
    (the bridge puts the error into its status); once the driver serves them, a retry connects."""
    from vt_policy_bridge.backends.xarm_ros2 import register_xarm_services

    register_xarm_services()
    with Executor(realtime=False) as ex:
        driver = FakeXArmDriver(ex, ('set_servo_cartesian_aa', 'set_gripper_position', 'set_state'))
        ctx = ex.create_context('bridge_node')
        backend = XArmRos2Backend(BackendOptions(clock_ns=ctx.now_ns, arm_joints=DEFAULT_ARM_JOINTS, ctx=ctx))
        with pytest.raises(BackendError, match='/xarm/motion_enable, /xarm/set_mode are not available') as error:
            backend.connect()
        assert '/xarm/set_state' not in str(error.value)
        ex.spin_for(0.05)
        assert not backend.connected and driver.requests == []  # not even set_state(0) alone
        assert backend.health().failures == 2 and backend.health().last_error == str(error.value)
        for _ in range(5):  # the bridge retries every 2 s while it waits for the driver
            with pytest.raises(BackendError):
                backend.connect()
        assert backend.health().failures == 2  # the same two missing services, counted once
        with pytest.raises(BackendError, match='not connected'):
            backend.send_pose_target(Pose(np.array([0.4, 0.0, 0.3]), DOWN))
        late = FakeXArmDriver(ex, ('set_mode', 'motion_enable'))  # the driver's other services come up
        backend.connect()
        ex.spin_for(0.05)
        assert backend.connected
        assert [n for n, _ in late.requests] == ['motion_enable', 'set_mode'] and len(driver.named('set_state')) == 1


def test_the_default_stream_bound_follows_the_period_also_through_replace():
    """Without a ``stream_limit`` the bound is the safety defaults over ``period_s``, worked out per
    options: a ``dataclasses.replace`` with another period used to keep the first one's bound."""
    import copy
    import dataclasses
    import pickle
    import time

    from vt_policy_bridge.backends.streaming import StreamLimit

    options = BackendOptions(clock_ns=lambda: 0, arm_joints=DEFAULT_ARM_JOINTS, period_s=0.1)
    assert options.stream_bound == StreamLimit.from_steps(0.03, 0.15, 0.1)
    faster = dataclasses.replace(options, period_s=0.02)
    assert faster.stream_bound == StreamLimit.from_steps(0.03, 0.15, 0.02)
    assert dataclasses.replace(options, stream_limit=None).stream_bound is None
    for copied in (copy.deepcopy(options), pickle.loads(pickle.dumps(dataclasses.replace(options, clock_ns=time.monotonic_ns)))):
        assert copied.stream_bound == StreamLimit.from_steps(0.03, 0.15, 0.1)  # the default survives copies
    with pytest.raises(ValueError, match='period_s must be positive'):
        BackendOptions(clock_ns=lambda: 0, arm_joints=DEFAULT_ARM_JOINTS, period_s=0.0)
