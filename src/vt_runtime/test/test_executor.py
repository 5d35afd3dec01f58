"""The in-process executor: ordering, clocks, remapping, parameters, services, latching, threads."""

from __future__ import annotations

import threading
import time

import pytest

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.typestore import new_message
from vt_runtime.context import (
    LATCHED,
    RELIABLE,
    SENSOR_DATA,
    Future,
    ParameterDescriptor,
    SetParametersResult,
)
from vt_runtime.executor import Executor

STRING = 'std_msgs/msg/String'


def _string(text: str):
    return new_message(STRING, data=text)


def test_messages_arrive_in_stamp_order_fifo_within_a_stamp():
    ex = Executor(start_ns=1_000)
    probe = ex.create_context('probe')
    got: list[str] = []
    probe.create_subscription(STRING, '/chatter', lambda m: got.append(m.data), SENSOR_DATA)
    ex.inject('/chatter', STRING, _string('late'), 5_000)
    ex.inject('/chatter', STRING, _string('early-a'), 2_000)
    ex.inject('/chatter', STRING, _string('early-b'), 2_000)
    ex.spin()
    assert got == ['early-a', 'early-b', 'late']
    assert ex.now_ns() == 5_000


def test_timer_fires_on_the_simulated_clock_without_drift():
    ex = Executor()
    ctx = ex.create_context('ticker')
    stamps: list[int] = []
    ctx.create_timer(0.02, lambda: stamps.append(ctx.now_ns()))
    ex.spin_for(0.1)
    assert stamps == [20_000_000, 40_000_000, 60_000_000, 80_000_000, 100_000_000]
    assert ex.now_ns() == 100_000_000


def test_publish_from_a_callback_is_delivered_at_its_publish_time():
    ex = Executor()
    relay = ex.create_context('relay', namespace='robot')
    out = relay.create_publisher(STRING, 'out', RELIABLE)
    relay.create_subscription(STRING, 'in', lambda m: out.publish(_string(m.data.upper())), SENSOR_DATA)
    probe = ex.create_context('probe')
    seen: list[tuple[str, int]] = []
    probe.create_subscription(STRING, '/robot/out', lambda m: seen.append((m.data, probe.now_ns())), SENSOR_DATA)
    ex.inject('/robot/in', STRING, _string('hi'), 7)
    ex.spin()
    assert seen == [('HI', 7)]
    assert out.get_subscription_count() == 1


def test_remapping_in_ros_syntax_and_private_names():
    ex = Executor()
    node = ex.create_context('overlay', namespace='cam',
                             remappings=['image:=/camera/color/image_raw', 'other:x:=/nope', 'overlay:y:=/yes'])
    assert node.resolve_topic_name('x') == '/cam/x'
    assert node.resolve_topic_name('y') == '/yes'
    assert node.resolve_topic_name('image') == '/camera/color/image_raw'
    assert node.resolve_topic_name('~/zero') == '/cam/overlay/zero'
    assert node.resolve_topic_name('/abs') == '/abs'
    assert node.resolve_topic_name('rel') == '/cam/rel'


def test_type_mismatch_on_one_topic_is_refused_with_the_topic_name():
    ex = Executor()
    ctx = ex.create_context('a')
    ctx.create_publisher(STRING, '/x', RELIABLE)
    with pytest.raises(ConfigError, match='/x'):
        ctx.create_subscription('sensor_msgs/msg/Image', '/x', lambda m: None, SENSOR_DATA)


def test_parameters_overrides_descriptors_and_callbacks():
    ex = Executor()
    ctx = ex.create_context('n', parameters={'rate': 20.0, 'gain': 2})
    ranged = ParameterDescriptor('rate', floating_point_range=(1.0, 100.0, 0.0))
    assert ctx.declare_parameter('rate', 10.0, ranged) == 20.0
    with pytest.raises(ConfigError, match='gain.*write 2.0'):
        ctx.declare_parameter('gain', 1.0, ParameterDescriptor('gain'))
    ctx.declare_parameter('port', '/dev/ttyUSB0', ParameterDescriptor('port', read_only=True))
    assert not ctx.set_parameters({'port': '/dev/ttyUSB1'}).successful
    assert 'outside' in ctx.set_parameters({'rate': 500.0}).reason
    assert not ctx.set_parameters({'rate': 'fast'}).successful
    seen = []
    ctx.add_on_set_parameters_callback(lambda ps: seen.extend(ps) or SetParametersResult(True))
    assert not ctx.set_parameters({'rate': 50}).successful
    assert ctx.set_parameters({'rate': 50.0}).successful
    assert ctx.get_parameter('rate') == 50.0 and seen[0].name == 'rate'


def test_async_service_answers_only_when_its_future_completes():
    ex = Executor()
    server = ex.create_context('driver')
    pending: list[Future] = []

    async def zero(request, response):
        done = Future()
        pending.append(done)
        response.message = await done
        response.success = True
        return response

    server.create_service('std_srvs/srv/Trigger', '/vt/zero', zero)
    client = ex.create_context('bridge').create_client('std_srvs/srv/Trigger', '/vt/zero')
    assert client.service_is_ready()
    answer = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    server.create_timer(0.5, lambda: pending and pending[0].set_result('baseline ready'))
    assert not ex.spin_until(answer.done, timeout_s=0.2)
    assert ex.spin_until(answer.done, timeout_s=1.0)
    assert answer.result().success and answer.result().message == 'baseline ready'


def test_a_removed_call_gets_no_answer_and_leaves_the_client_as_in_rclpy():
    """In process as under rclpy: remove_pending_request drops a call's answer (its done callbacks
    never run) and its bookkeeping; the client's other calls are answered as before."""
    ex = Executor()
    answers: list[Future] = []

    async def move(request, response):
        done = Future()
        answers.append(done)
        await done
        response.success = True
        return response

    ex.create_context('driver').create_service('std_srvs/srv/Trigger', '/move', move)
    client = ex.create_context('bridge').create_client('std_srvs/srv/Trigger', '/move')
    given_up = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    kept = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    seen: list[Future] = []
    given_up.add_done_callback(seen.append)
    ex.spin_until(lambda: len(answers) == 2, 1.0)
    client.remove_pending_request(given_up)
    assert client.pending == {kept}
    for answer in answers:
        answer.set_result(None)
    assert ex.spin_until(kept.done, 1.0) and kept.result().success
    ex.spin_for(0.1)
    assert not given_up.done() and not seen and not client.pending


def test_missing_service_fails_the_future():
    ex = Executor()
    client = ex.create_context('c').create_client('std_srvs/srv/Trigger', '/nobody')
    answer = client.call_async(new_message('std_srvs/srv/Trigger_Request'))
    ex.spin_until(answer.done, 1.0)
    with pytest.raises(ConfigError, match='/nobody'):
        answer.result()


def test_latched_topic_reaches_a_late_transient_local_subscriber():
    ex = Executor()
    publisher = ex.create_context('state').create_publisher(STRING, '/robot_description', LATCHED)
    publisher.publish(_string('<robot/>'))
    ex.spin()
    got = []
    ex.create_context('late').create_subscription(STRING, '/robot_description', lambda m: got.append(m.data), LATCHED)
    ex.spin()
    assert got == ['<robot/>']


def test_failing_callback_is_counted_and_the_graph_goes_on():
    ex = Executor()
    ctx = ex.create_context('n')
    got = []
    ctx.create_subscription(STRING, '/t', lambda m: 1 / 0, SENSOR_DATA)
    ctx.create_subscription(STRING, '/t', lambda m: got.append(m.data), SENSOR_DATA)
    ex.inject('/t', STRING, _string('x'), 1)
    ex.spin()
    assert got == ['x'] and len(ex.callback_errors) == 1
    assert isinstance(ex.callback_errors[0][1], ZeroDivisionError)


def test_taps_see_every_delivered_message():
    ex = Executor()
    seen = []
    ex.add_tap(lambda topic, msg_type, msg, stamp: seen.append((topic, msg_type, stamp)))
    ex.inject('/a', STRING, _string('1'), 3)
    ex.spin()
    assert seen == [('/a', STRING, 3)]


def test_realtime_accepts_publishes_from_other_threads():
    ex = Executor(realtime=True)
    pub = ex.create_context('thread').create_publisher(STRING, '/t', RELIABLE)
    got = []
    ex.create_context('probe').create_subscription(STRING, '/t', lambda m: got.append(m.data), SENSOR_DATA)

    def worker():
        for i in range(5):
            pub.publish(_string(str(i)))
            time.sleep(0.005)

    thread = threading.Thread(target=worker)
    started = time.monotonic()
    thread.start()
    assert ex.spin_until(lambda: len(got) == 5, timeout_s=2.0)
    thread.join()
    assert got == ['0', '1', '2', '3', '4']
    assert time.monotonic() - started < 1.0


def test_realtime_timer_period_is_kept_on_the_wall_clock():
    ex = Executor(realtime=True)
    ctx = ex.create_context('ticker')
    ticks: list[int] = []
    ctx.create_timer(0.01, lambda: ticks.append(time.monotonic_ns()))
    ex.spin_for(0.105)
    # a stall of the machine skips periods (never caught up in a burst), so only these bounds hold
    # under load: no more ticks than periods, and never closer on average than the period
    assert 5 <= len(ticks) <= 11, ticks
    assert (ticks[-1] - ticks[0]) / (len(ticks) - 1) >= 9_500_000, ticks


def test_shutdown_calls_node_shutdown_and_stops_timers():
    class Node:
        def __init__(self, ctx):
            self.ticks = 0
            self.closed = False
            ctx.create_timer(0.1, self.tick)

        def tick(self):
            self.ticks += 1

        def shutdown(self):
            self.closed = True

    ex = Executor()
    node = ex.spawn(Node, 'n')
    ex.spin_for(0.35)
    ex.shutdown()
    ex.spin_for(1.0)
    assert node.closed and node.ticks == 3


def test_a_node_can_end_the_run_with_a_reason():
    ex = Executor()
    ctx = ex.create_context('judge')
    ticks: list[int] = []

    def tick():
        ticks.append(ctx.now_ns())
        if len(ticks) == 3:
            ctx.request_shutdown('episode over')

    ctx.create_timer(0.1, tick)
    ex.spin_for(10.0)
    assert len(ticks) == 3 and ex.shutdown_requested
    assert ex.shutdown_reason == '/judge: episode over'
    assert ex.now_ns() == 300_000_000


def test_raw_subscription_gets_cdr_bytes_and_discovery_lists_every_endpoint():
    from vt_msgs_py.typestore import deserialize, serialize

    ex = Executor(start_ns=1_000)
    talker = ex.create_context('talker')
    talker.create_publisher(STRING, '/chatter', RELIABLE)
    listener = ex.create_context('listener', namespace='/ns')
    decoded: list[str] = []
    raw: list[bytes] = []
    listener.create_subscription(STRING, 'heard', lambda m: decoded.append(m.data), SENSOR_DATA)
    listener.create_subscription(STRING, '/chatter', raw.append, SENSOR_DATA, raw=True)
    assert listener.get_topic_names_and_types() == [('/chatter', [STRING]), ('/ns/heard', [STRING])]
    assert listener.publishers_qos('/chatter') == [RELIABLE] and listener.publishers_qos('heard') == []
    ex.inject('/chatter', STRING, _string('hello'), 2_000)
    ex.spin()
    assert raw == [serialize(_string('hello'), STRING)]
    assert deserialize(raw[0], STRING).data == 'hello' and decoded == []


def test_a_parameter_may_carry_a_name_its_field_cannot():
    import dataclasses

    from vt_runtime.params import declare_params, field_names, param, parameter_table

    @dataclasses.dataclass(frozen=True)
    class Params:
        lambda_: float = param(0.02, 'arrow length per unit reading, metres', range=(0.0, 1.0), name='lambda')
        sigma: float = param(1.0, 'grid scale')

    ex = Executor()
    ctx = ex.create_context('overlay', parameters={'lambda': 0.5})
    values = declare_params(ctx, Params)
    assert values.lambda_ == 0.5 and ctx.get_parameter('lambda') == 0.5
    assert field_names(Params) == {'lambda': 'lambda_', 'sigma': 'sigma'}
    assert '| `lambda` | float | `0.02` | [0, 1] |' in parameter_table(Params)
    with pytest.raises(ConfigError, match='lambda'):
        declare_params(ex.create_context('bad', parameters={'lambda': 5.0}), Params)
