"""The rclpy adapter, driven through the rclpy test double (test/rclpy_double).

The double mirrors Jazzy's rclpy API and the rosidl message classes' type checks, so these
tests fail if the adapter passes a dataclass where rclpy needs its own message, picks the
wrong QoS, fills a descriptor field wrongly or breaks the shutdown idiom. They do not prove
anything about a live ROS graph (there is none on this machine).
"""

from __future__ import annotations

import array
import dataclasses
import threading
import time
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from vt_msgs_py.convert import dict_to_joint_state, numpy_to_image, numpy_to_taxels
from vt_msgs_py.errors import ConfigError, ConversionError
from vt_msgs_py.typestore import new_message
from vt_runtime.context import LATCHED, RELIABLE, SENSOR_DATA, Future, SetParametersResult
from vt_runtime.params import declare_params, param


def _probe(ros: SimpleNamespace, msg_type: Any, topic: str, qos: Any) -> tuple[Any, list[Any]]:
    node = ros.rclpy.node.Node('probe')
    received: list[Any] = []
    node.create_subscription(msg_type, topic, received.append, qos)
    return node, received


def _spin(ros: SimpleNamespace, *nodes: Any, until: Any = None, rounds: int = 50, executor: Any = None) -> Any:
    if executor is None:
        executor = ros.rclpy.executors.SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
    for _ in range(rounds):
        if until is not None and until():
            break
        executor.spin_once(timeout_sec=0.01)
    return executor


def test_published_dataclass_arrives_as_the_rclpy_type_with_the_same_values(ros: SimpleNamespace) -> None:
    from sensor_msgs.msg import Image

    node = ros.rclpy.node.Node('camera', namespace='/cam')
    ctx = ros.adapter.RclpyContext(node)
    publisher = ctx.create_publisher('sensor_msgs/msg/Image', 'image', RELIABLE)
    probe, received = _probe(ros, Image, '/cam/image', ros.adapter.to_qos_profile(SENSOR_DATA))
    pixels = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    publisher.publish(numpy_to_image(pixels, 'rgb8', stamp_ns=1_700_000_000_123_456_789, frame_id='cam_optical'))
    _spin(ros, node, probe, until=lambda: received)
    (msg,) = received
    assert type(msg) is Image
    assert (msg.height, msg.width, msg.encoding, msg.step) == (4, 6, 'rgb8', 18)
    assert isinstance(msg.data, array.array) and msg.data.typecode == 'B'
    assert bytes(msg.data) == pixels.tobytes()
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_700_000_000, 123_456_789)
    assert msg.header.frame_id == 'cam_optical'
    assert publisher.topic_name == '/cam/image'
    assert publisher.get_subscription_count() == 1


def test_nested_sequences_fixed_arrays_and_byte_fields_convert(ros: SimpleNamespace) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import CameraInfo, JointState

    from vt_msgs.msg import TaxelArray

    convert = ros.adapter.to_rclpy
    joints = convert(dict_to_joint_state({'joint1': 0.5, 'joint2': -1.25}, stamp_ns=5), JointState)
    assert joints.name == ['joint1', 'joint2'] and list(joints.position) == [0.5, -1.25]
    assert joints.position.typecode == 'd'

    info = new_message('sensor_msgs/msg/CameraInfo', width=640, height=480, distortion_model='plumb_bob')
    info.k[:] = [600.0, 0, 320, 0, 600, 240, 0, 0, 1]
    info.d = np.array([0.1, -0.2, 0, 0, 0])
    out = convert(info, CameraInfo)
    assert out.k.dtype == np.float64 and out.k.shape == (9,) and out.k[0] == 600.0
    assert list(out.d) == [0.1, -0.2, 0, 0, 0] and out.roi.width == 0

    readings = np.arange(2 * 9 * 3, dtype=np.float64).reshape(2, 9, 3) / 100
    taxels = convert(numpy_to_taxels(readings, ['left', 'right'], True, stamp_ns=7), TaxelArray)
    assert taxels.pads == ['left', 'right'] and taxels.taxels_per_pad == 9 and len(taxels.taxels) == 18
    assert taxels.taxels[10].wrench.force.y == pytest.approx(readings[1, 1, 1])
    assert taxels.taxels[10].header.frame_id == 'right_pad'

    status = new_message('diagnostic_msgs/msg/DiagnosticStatus', level=2, name='drv: serial',
                         values=[new_message('diagnostic_msgs/msg/KeyValue', key='crc', value='3')])
    array_msg = convert(new_message('diagnostic_msgs/msg/DiagnosticArray', status=[status]), DiagnosticArray)
    assert array_msg.status[0].level == DiagnosticStatus.ERROR == b'\x02'
    assert array_msg.status[0].values[0].value == '3'


def test_a_message_that_does_not_fit_names_type_and_field(ros: SimpleNamespace) -> None:
    from sensor_msgs.msg import Image

    bad = numpy_to_image(np.zeros((2, 2), np.uint8), 'mono8')
    bad = dataclasses.replace(bad, height=-1)
    with pytest.raises(ConversionError, match=r'sensor_msgs\.msg\.Image\.height'):
        ros.adapter.to_rclpy(bad, Image)


def test_rclpy_messages_pass_through_unchanged(ros: SimpleNamespace) -> None:
    from std_msgs.msg import String

    node = ros.rclpy.node.Node('talker')
    ctx = ros.adapter.RclpyContext(node)
    got: list[Any] = []
    ctx.create_subscription('std_msgs/msg/String', '/chatter', got.append, SENSOR_DATA)
    publisher = ctx.create_publisher('std_msgs/msg/String', '/chatter', RELIABLE)
    original = String(data='hello')
    publisher.publish(original)
    _spin(ros, node, until=lambda: got)
    assert got == [original] and got[0] is original


def test_qos_follows_the_design(ros: SimpleNamespace) -> None:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    node = ros.rclpy.node.Node('overlay')
    ctx = ros.adapter.RclpyContext(node)
    sensor = ctx.create_subscription('sensor_msgs/msg/Image', '/camera/image_raw', lambda m: None, SENSOR_DATA)
    latched = ctx.create_subscription('std_msgs/msg/String', '/robot_description', lambda m: None, LATCHED)
    ours = ctx.create_publisher('sensor_msgs/msg/Image', '/camera/image_overlay', RELIABLE)
    assert (sensor.qos_profile.reliability, sensor.qos_profile.durability) == (
        ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    assert sensor.qos_profile.history == HistoryPolicy.KEEP_LAST and sensor.qos_profile.depth == 5
    assert latched.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert latched.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert ours._publisher.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert ours._publisher.qos_profile.depth == 5


def test_latched_description_reaches_a_late_subscriber_and_best_effort_matches_any(ros: SimpleNamespace) -> None:
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import String

    publisher_node = ros.rclpy.node.Node('robot_state_publisher')
    publisher_node.create_publisher(String, '/robot_description', ros.adapter.to_qos_profile(LATCHED)).publish(
        String(data='<robot name="xarm7"/>'))
    sensor_driver = ros.rclpy.node.Node('camera_driver')
    camera = sensor_driver.create_publisher(String, '/cam/status', qos_profile_sensor_data)  # a best-effort driver

    node = ros.rclpy.node.Node('overlay')
    ctx = ros.adapter.RclpyContext(node)
    descriptions: list[Any] = []
    statuses: list[Any] = []
    ctx.create_subscription('std_msgs/msg/String', '/robot_description', descriptions.append, LATCHED)
    ctx.create_subscription('std_msgs/msg/String', '/cam/status', statuses.append, SENSOR_DATA)
    camera.publish(String(data='streaming'))
    _spin(ros, node, until=lambda: descriptions and statuses)
    assert [m.data for m in descriptions] == ['<robot name="xarm7"/>']
    assert [m.data for m in statuses] == ['streaming']


@dataclasses.dataclass(frozen=True)
class _Params:
    port: str = param('/dev/ttyACM0', 'serial device', read_only=True)
    rate: int = param(100, 'poll rate in Hz', range=(1, 1000))
    alpha: float = param(0.8, 'overlay opacity', range=(0.0, 1.0))
    variant: str = param('avg_arrow', 'overlay variant', choices=('avg_arrow', 'multi_arrows'))
    topics: list[str] = param([], 'extra topics')


def test_parameters_are_declared_with_descriptors(ros: SimpleNamespace) -> None:
    from rclpy.parameter import Parameter

    node = ros.rclpy.node.Node('driver')
    ctx = ros.adapter.RclpyContext(node)
    values = declare_params(ctx, _Params)
    assert values == _Params()
    port = node.describe_parameter('port')
    assert port.read_only is True and port.description == 'serial device'
    assert port.type == Parameter.Type.STRING
    rate = node.describe_parameter('rate')
    assert rate.type == Parameter.Type.INTEGER
    assert (rate.integer_range[0].from_value, rate.integer_range[0].to_value, rate.integer_range[0].step) == (1, 1000, 0)
    assert rate.floating_point_range == []
    alpha = node.describe_parameter('alpha')
    assert (alpha.floating_point_range[0].from_value, alpha.floating_point_range[0].to_value) == (0.0, 1.0)
    assert node.describe_parameter('variant').additional_constraints == 'one of: avg_arrow, multi_arrows'
    assert node.describe_parameter('topics').dynamic_typing is True  # [] would otherwise be BYTE_ARRAY


def test_read_only_out_of_range_and_unknown_choice_sets_are_refused(ros: SimpleNamespace) -> None:
    from rclpy.parameter import Parameter

    node = ros.rclpy.node.Node('driver')
    ctx = ros.adapter.RclpyContext(node)
    declare_params(ctx, _Params)
    seen: list[list[Any]] = []

    def on_set(changes: list[Any]) -> SetParametersResult:
        seen.append(changes)
        return SetParametersResult(True)

    ctx.add_on_set_parameters_callback(on_set)
    (result,) = node.set_parameters([Parameter('port', value='/dev/ttyUSB1')])
    assert not result.successful and 'read-only' in result.reason
    (result,) = node.set_parameters([Parameter('rate', value=5000)])
    assert not result.successful and 'out of range' in result.reason
    (result,) = node.set_parameters([Parameter('alpha', value=1.5)])
    assert not result.successful and 'out of range' in result.reason
    (result,) = node.set_parameters([Parameter('variant', value='binbars')])
    assert not result.successful and 'not one of' in result.reason
    assert seen == []  # refused before the node's callback
    (result,) = node.set_parameters([Parameter('rate', value=250)])
    assert result.successful
    assert seen[-1][0].name == 'rate' and seen[-1][0].value == 250
    assert ctx.get_parameter('rate') == 250


def test_overrides_from_the_command_line_and_a_wrong_type_is_a_config_error(ros: SimpleNamespace) -> None:
    ros.rclpy.try_shutdown()
    ros.rclpy.init(args=['driver_node', '--ros-args', '-p', 'rate:=250', '-p', 'topics:=[a, b]'])
    ctx = ros.adapter.RclpyContext(ros.rclpy.node.Node('driver'))
    values = declare_params(ctx, _Params)
    assert values.rate == 250 and values.topics == ['a', 'b']

    ros.rclpy.try_shutdown()
    ros.rclpy.init(args=['driver_node', '--ros-args', '-p', 'alpha:=1'])  # int for a double: rclpy refuses
    ctx = ros.adapter.RclpyContext(ros.rclpy.node.Node('driver'))
    with pytest.raises(ConfigError, match="node 'driver' parameters: alpha"):
        declare_params(ctx, _Params)


def test_sync_and_async_services_and_a_client(ros: SimpleNamespace) -> None:
    server = ros.rclpy.node.Node('bridge')
    ctx = ros.adapter.RclpyContext(server)
    pending = Future()

    def trigger(request: Any, response: Any) -> Any:
        response.success, response.message = True, 'armed'
        return response

    async def slow(request: Any, response: Any) -> Any:
        response.message = await pending
        response.success = True
        return response

    ctx.create_service('std_srvs/srv/Trigger', 'arm', trigger)
    ctx.create_service('std_srvs/srv/Trigger', '~/wait', slow)
    client = ctx.create_client('std_srvs/srv/Trigger', 'arm')
    assert client.service_is_ready() and client.srv_name == '/arm'
    first = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    second = ctx.create_client('std_srvs/srv/Trigger', '/bridge/wait').call_async(
        new_message('std_srvs/srv/Trigger_Request'))
    executor = _spin(ros, server, until=first.done)  # one executor throughout: it holds the waiting service's task
    assert first.result().success and first.result().message == 'armed'
    assert not second.done()
    worker = threading.Thread(target=lambda: ctx.call_soon_threadsafe(lambda: pending.set_result('done waiting')))
    worker.start()
    worker.join()
    _spin(ros, server, until=second.done, rounds=200, executor=executor)
    assert second.result().message == 'done waiting' and second.result().success


def test_a_call_given_up_on_is_removed_from_the_rclpy_client_and_its_answer_dropped(ros: SimpleNamespace) -> None:
    """rclpy keeps a pending call until its answer: the adapter passes remove_pending_request on, so
    a caller that gives up stops the client's table from growing; the late answer reaches no one."""
    server = ros.rclpy.node.Node('driver')
    ctx = ros.adapter.RclpyContext(server)
    calls = []

    def trigger(request: Any, response: Any) -> Any:
        calls.append(request)
        response.success = True
        return response

    ctx.create_service('std_srvs/srv/Trigger', 'move', trigger)
    client = ctx.create_client('std_srvs/srv/Trigger', 'move')
    given_up = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    kept = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    rclpy_client = client._client
    assert len(rclpy_client._pending_requests) == 2
    client.remove_pending_request(given_up)
    assert list(rclpy_client._pending_requests.values()) == [kept]
    _spin(ros, server, until=kept.done)
    assert kept.result().success and len(calls) == 2  # the server answered both
    _spin(ros, server, rounds=5)
    assert not given_up.done() and not rclpy_client._pending_requests


def test_a_failing_callback_is_logged_and_counted_not_fatal(ros: SimpleNamespace) -> None:
    from std_msgs.msg import String

    node = ros.rclpy.node.Node('fragile')
    ctx = ros.adapter.RclpyContext(node)
    good: list[str] = []

    def callback(msg: Any) -> None:
        if msg.data == 'bad':
            raise ValueError('malformed frame')
        good.append(msg.data)

    ctx.create_subscription('std_msgs/msg/String', '/in', callback, SENSOR_DATA)
    publisher = node.create_publisher(String, '/in', 10)
    for text in ('bad', 'ok'):
        publisher.publish(String(data=text))
    _spin(ros, node, until=lambda: good)
    assert good == ['ok']
    assert [label for label, _ in ctx.callback_errors] == ['subscription /in']
    assert any('malformed frame' in text for severity, text in node.get_logger().records if severity == 'ERROR')


def test_timer_clock_and_names(ros: SimpleNamespace) -> None:
    node = ros.rclpy.node.Node('overlay', namespace='cam')
    ctx = ros.adapter.RclpyContext(node)
    ticks: list[int] = []
    node.get_clock().set_now_ns(42_000_000_123)
    ctx.create_timer(0.001, lambda: ticks.append(ctx.now_ns()))
    _spin(ros, node, until=lambda: len(ticks) >= 2, rounds=500)
    assert ticks[:2] == [42_000_000_123, 42_000_000_123]
    assert (ctx.name, ctx.namespace) == ('overlay', '/cam')
    assert ctx.resolve_topic_name('image') == '/cam/image'
    assert ctx.resolve_topic_name('~/debug') == '/cam/overlay/debug'
    with pytest.raises(ConfigError, match='not positive'):
        ctx.create_timer(0.0, lambda: None)


def test_unknown_interface_types_are_config_errors(ros: SimpleNamespace) -> None:
    with pytest.raises(ConfigError, match='ros-jazzy-nav-msgs'):
        ros.adapter.import_type('nav_msgs/msg/Odometry')
    with pytest.raises(ConfigError, match='expected an interface type'):
        ros.adapter.import_type('Image')
    assert ros.adapter.import_type('sensor_msgs/Image').__name__ == 'Image'


class _StopsItself:
    """A node whose timer ends the process the way Ctrl-C or `ros2 lifecycle` would."""

    instances: list[_StopsItself] = []

    def __init__(self, ctx: Any) -> None:
        self.ctx, self.stopped = ctx, False
        self.ticks = 0
        ctx.create_timer(0.001, self._tick)
        _StopsItself.instances.append(self)

    def _tick(self) -> None:
        self.ticks += 1
        if self.ticks == 3:
            self.on_third_tick()

    def on_third_tick(self) -> None:
        import rclpy

        rclpy.try_shutdown()  # external shutdown: spin raises ExternalShutdownException

    def shutdown(self) -> None:
        self.stopped = True


class _Interrupted(_StopsItself):
    def on_third_tick(self) -> None:
        raise KeyboardInterrupt


class _BadConfig:
    def __init__(self, ctx: Any) -> None:
        raise ConfigError('rig.yaml', 'cameras[1].parent', "'link_eef2' is not a URDF link")


@pytest.fixture
def watchdog(ros: SimpleNamespace) -> Any:
    """Shut the context down after 5 s, so a broken spin fails the test instead of hanging it."""
    timer = threading.Timer(5.0, lambda: ros.rclpy.try_shutdown())
    timer.start()
    yield timer
    timer.cancel()


@pytest.mark.parametrize('node_class', [_StopsItself, _Interrupted])
def test_spin_node_follows_the_jazzy_main_idiom(ros: SimpleNamespace, node_class: type, watchdog: Any) -> None:
    ros.rclpy.try_shutdown()
    _StopsItself.instances.clear()
    code = ros.adapter.spin_node(node_class, 'stopper', ['stopper_node', '--verbose', '--ros-args', '-p', 'x:=1'])
    (instance,) = _StopsItself.instances
    assert code == 0 and instance.ticks == 3 and instance.stopped
    assert instance.ctx.node.destroyed
    assert ('WARN', "ignoring arguments that are not ROS arguments: ['--verbose']") in \
        instance.ctx.node.get_logger().records
    assert not ros.rclpy.ok()


def test_spin_node_reports_a_bad_configuration_with_exit_code_1(ros: SimpleNamespace) -> None:
    ros.rclpy.try_shutdown()
    assert ros.adapter.spin_node(_BadConfig, 'bad', ['bad_node']) == 1
    assert not ros.rclpy.ok()


def test_multithreaded_executor_when_the_class_asks(ros: SimpleNamespace, monkeypatch: pytest.MonkeyPatch,
                                                   watchdog: Any) -> None:
    ros.rclpy.try_shutdown()
    used: list[str] = []
    original = ros.adapter.MultiThreadedExecutor

    class Recording(original):  # type: ignore[misc, valid-type]
        def spin(self) -> None:
            used.append(type(self).__name__)
            super().spin()

    monkeypatch.setattr(ros.adapter, 'MultiThreadedExecutor', Recording)
    threaded = type('Threaded', (_StopsItself,), {'multithreaded_executor': True})
    _StopsItself.instances.clear()
    assert ros.adapter.spin_node(threaded, 'threaded', ['threaded_node']) == 0
    assert used == ['Recording']


def test_request_shutdown_shuts_the_node_context_down(ros: SimpleNamespace) -> None:
    node = ros.rclpy.node.Node('episode')
    ctx = ros.adapter.RclpyContext(node)
    assert node.context.ok()
    ctx.request_shutdown('episode over')
    assert not node.context.ok()


def test_raw_subscription_gets_the_cdr_bytes_and_discovery_lists_topics(ros: SimpleNamespace) -> None:
    from vt_msgs_py.typestore import deserialize, serialize

    camera = ros.rclpy.node.Node('camera')
    ctx_camera = ros.adapter.RclpyContext(camera)
    publisher = ctx_camera.create_publisher('sensor_msgs/msg/JointState', '/joint_states', RELIABLE)
    taxels = ctx_camera.create_publisher('vt_msgs/msg/TaxelArray', '/vt/taxels/raw', RELIABLE)
    recorder = ros.rclpy.node.Node('recorder')
    ctx = ros.adapter.RclpyContext(recorder)
    assert ctx.get_topic_names_and_types() == [('/joint_states', ['sensor_msgs/msg/JointState']),
                                               ('/vt/taxels/raw', ['vt_msgs/msg/TaxelArray'])]
    assert ctx.publishers_qos('/joint_states') == [RELIABLE] and ctx.publishers_qos('/nobody') == []
    received: list[Any] = []
    ctx.create_subscription('sensor_msgs/msg/JointState', '/joint_states', received.append, SENSOR_DATA, raw=True)
    sent = dict_to_joint_state({'joint1': 0.25, 'drive_joint': 0.5}, stamp_ns=1_700_000_000_000_000_042)
    publisher.publish(sent)
    taxels.publish(numpy_to_taxels(np.zeros((2, 9, 3)), ['left', 'right'], False, 5))
    _spin(ros, camera, recorder, until=lambda: received)
    (data,) = received
    assert isinstance(data, bytes) and data == serialize(sent, 'sensor_msgs/msg/JointState')
    back = deserialize(data, 'sensor_msgs/msg/JointState')
    assert back.name == ['joint1', 'drive_joint'] and list(back.position) == [0.25, 0.5]
    assert back.header.stamp.nanosec == 42


def test_failures_are_throttled_per_callback_and_logged_first_with_the_traceback(ros: SimpleNamespace) -> None:
    from std_msgs.msg import String

    node = ros.rclpy.node.Node('fragile')
    ctx = ros.adapter.RclpyContext(node)
    seen: list[str] = []

    def image_callback(msg: Any) -> None:
        seen.append(msg.data)
        raise ValueError('malformed image')

    def taxel_callback(msg: Any) -> None:
        seen.append(msg.data)
        raise KeyError('pad')

    ctx.create_subscription('std_msgs/msg/String', '/image', image_callback, SENSOR_DATA)
    ctx.create_subscription('std_msgs/msg/String', '/taxels', taxel_callback, SENSOR_DATA)
    images = node.create_publisher(String, '/image', 10)
    taxels = node.create_publisher(String, '/taxels', 10)
    for k in range(5):
        images.publish(String(data=f'i{k}'))
    taxels.publish(String(data='t'))
    _spin(ros, node, until=lambda: len(seen) == 6)
    assert ctx.callback_errors.total == 6
    assert ctx.callback_errors.counts == {'subscription /image': 5, 'subscription /taxels': 1}
    errors = [text for severity, text in node.get_logger().records if severity == 'ERROR']
    # one line each: the taxel callback's failure is not hidden behind the image callback's
    assert len(errors) == 2
    image_line = next(text for text in errors if 'malformed image' in text)
    assert image_line.startswith('subscription /image failed: ValueError: malformed image\nTraceback')
    assert 'in image_callback' in image_line
    assert any(text.startswith("subscription /taxels failed: KeyError: 'pad'") for text in errors)


def test_an_async_service_waiting_does_not_block_the_nodes_timers_and_subscriptions(ros: SimpleNamespace) -> None:
    """The driver's /vt/zero shape: the service awaits a future that a timer completes (its timeout),
    while the node's subscriptions keep being served. In the node's default, mutually exclusive
    callback group rclpy would hold the group for the whole await and never answer."""
    from std_msgs.msg import String

    node = ros.rclpy.node.Node('driver')
    ctx = ros.adapter.RclpyContext(node)
    received: list[str] = []
    ctx.create_subscription('std_msgs/msg/String', '/status_in', lambda msg: received.append(msg.data), SENSOR_DATA)

    async def zero(request: Any, response: Any) -> Any:
        done = Future()
        timer = ctx.create_timer(0.02, lambda: done.set_result('timed out') if not done.done() else None)
        response.message = await done
        timer.cancel()
        return response

    ctx.create_service('std_srvs/srv/Trigger', '/vt/zero', zero)
    answer = ctx.create_client('std_srvs/srv/Trigger', '/vt/zero').call_async(new_message('std_srvs/srv/Trigger_Request'))
    executor = _spin(ros, node, rounds=3)  # the service has started waiting
    assert not answer.done()
    node.create_publisher(String, '/status_in', 10).publish(String(data='still served'))
    deadline = time.monotonic() + 5.0  # a waiting task makes spin_once return at once: spin on the clock
    while not (answer.done() and received) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    assert received == ['still served']
    assert answer.done() and answer.result().message == 'timed out'
