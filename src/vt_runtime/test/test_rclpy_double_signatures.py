"""The rclpy double keeps Jazzy's signatures for everything the adapter calls.

The table was written by hand from rclpy's Jazzy sources (ros2/rclpy, ``rclpy/rclpy/``):
``node.py`` at 32e4eae6 (the Jazzy line: ``create_timer(..., autostart=True)``,
``enable_logger_service``, no ``rosout_qos_profile``), ``__init__.py`` (``init(...) -> None``),
``utilities.py``, ``executors.py`` (docs.ros.org/en/jazzy/p/rclpy/rclpy.executors.html),
``qos.py``, ``parameter.py``, ``publisher.py``, ``client.py``, ``timer.py``,
``guard_condition.py``, ``clock.py``, ``task.py``, ``impl/rcutils_logger.py``. Constructors the
adapter never calls (``Publisher``, ``Subscription``, ``Timer``...) are not in it: rclpy builds
those itself and the double's differ on purpose.
"""

from __future__ import annotations

import inspect
from types import SimpleNamespace
from typing import Any

import pytest

JAZZY = {
    'rclpy.init': ['*', 'args=None', 'context=None', 'domain_id=None', 'signal_handler_options=None'],
    'rclpy.try_shutdown': ['*', 'context=None'],
    'rclpy.ok': ['*', 'context=None'],
    'rclpy.utilities.remove_ros_args': ['args=None'],
    'rclpy.node.Node.__init__': [
        'self', 'node_name', '*', 'context=None', 'cli_args=None', 'namespace=None', 'use_global_arguments=True',
        'enable_rosout=True', 'start_parameter_services=True', 'parameter_overrides=None',
        'allow_undeclared_parameters=False', 'automatically_declare_parameters_from_overrides=False',
        'enable_logger_service=False'],
    'rclpy.node.Node.get_name': ['self'],
    'rclpy.node.Node.get_namespace': ['self'],
    'rclpy.node.Node.get_clock': ['self'],
    'rclpy.node.Node.get_logger': ['self'],
    'rclpy.node.Node.resolve_topic_name': ['self', 'topic', '*', 'only_expand=False'],
    'rclpy.node.Node.declare_parameter': ['self', 'name', 'value=None', 'descriptor=None', 'ignore_override=False'],
    'rclpy.node.Node.get_parameter': ['self', 'name'],
    'rclpy.node.Node.describe_parameter': ['self', 'name'],
    'rclpy.node.Node.set_parameters': ['self', 'parameter_list'],
    'rclpy.node.Node.add_on_set_parameters_callback': ['self', 'callback'],
    'rclpy.node.Node.remove_on_set_parameters_callback': ['self', 'callback'],
    'rclpy.node.Node.create_publisher': [
        'self', 'msg_type', 'topic', 'qos_profile', '*', 'callback_group=None', 'event_callbacks=None',
        'qos_overriding_options=None', 'publisher_class=Publisher'],
    'rclpy.node.Node.create_subscription': [
        'self', 'msg_type', 'topic', 'callback', 'qos_profile', '*', 'callback_group=None', 'event_callbacks=None',
        'qos_overriding_options=None', 'raw=False'],
    'rclpy.node.Node.get_topic_names_and_types': ['self', 'no_demangle=False'],
    'rclpy.node.Node.get_publishers_info_by_topic': ['self', 'topic_name', 'no_mangle=False'],
    'rclpy.node.Node.create_client': [
        'self', 'srv_type', 'srv_name', '*', 'qos_profile=qos_profile_services_default', 'callback_group=None'],
    'rclpy.node.Node.create_service': [
        'self', 'srv_type', 'srv_name', 'callback', '*', 'qos_profile=qos_profile_services_default',
        'callback_group=None'],
    'rclpy.node.Node.create_timer': [
        'self', 'timer_period_sec', 'callback', 'callback_group=None', 'clock=None', 'autostart=True'],
    'rclpy.node.Node.create_guard_condition': ['self', 'callback', 'callback_group=None'],
    'rclpy.node.Node.destroy_node': ['self'],
    'rclpy.executors.Executor.__init__': ['self', '*', 'context=None'],
    'rclpy.callback_groups.ReentrantCallbackGroup.__init__': ['self'],
    'rclpy.executors.Executor.add_node': ['self', 'node'],
    'rclpy.executors.Executor.spin': ['self'],
    'rclpy.executors.Executor.spin_once': ['self', 'timeout_sec=None'],
    'rclpy.executors.Executor.create_task': ['self', 'callback', '*args', '**kwargs'],
    'rclpy.executors.Executor.shutdown': ['self', 'timeout_sec=None'],
    'rclpy.executors.SingleThreadedExecutor.__init__': ['self', '*', 'context=None'],
    'rclpy.executors.MultiThreadedExecutor.__init__': ['self', 'num_threads=None', '*', 'context=None'],
    'rclpy.qos.QoSProfile.__init__': ['self', '**kwargs'],
    'rclpy.parameter.Parameter.__init__': ['self', 'name', 'type_=None', 'value=None'],
    'rclpy.publisher.Publisher.publish': ['self', 'msg'],
    'rclpy.publisher.Publisher.get_subscription_count': ['self'],
    'rclpy.client.Client.call_async': ['self', 'request'],
    'rclpy.client.Client.service_is_ready': ['self'],
    'rclpy.client.Client.remove_pending_request': ['self', 'future'],
    'rclpy.timer.Timer.cancel': ['self'],
    'rclpy.guard_condition.GuardCondition.trigger': ['self'],
    'rclpy.clock.Clock.now': ['self'],
    'rclpy.task.Future.done': ['self'],
    'rclpy.task.Future.result': ['self'],
    'rclpy.task.Future.add_done_callback': ['self', 'callback'],
    'rclpy.impl.rcutils_logger.RcutilsLogger.info': ['self', 'message', '**kwargs'],
    'rclpy.impl.rcutils_logger.RcutilsLogger.warning': ['self', 'message', '**kwargs'],
    'rclpy.impl.rcutils_logger.RcutilsLogger.error': ['self', 'message', '**kwargs'],
}


def _resolve(dotted: str) -> Any:
    import importlib

    parts = dotted.split('.')
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module('.'.join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise LookupError(dotted)


def _default(value: Any) -> str:
    import rclpy.qos

    if isinstance(value, type):
        return value.__name__
    for name in ('qos_profile_services_default', 'qos_profile_sensor_data'):
        if value is getattr(rclpy.qos, name):
            return name
    return repr(value)


def _render(func: Any) -> list[str]:
    out: list[str] = []
    star_done = False
    for p in inspect.signature(func).parameters.values():
        if p.kind is p.KEYWORD_ONLY and not star_done:
            out.append('*')
            star_done = True
        if p.kind is p.VAR_POSITIONAL:
            out.append(f'*{p.name}')
            star_done = True
        elif p.kind is p.VAR_KEYWORD:
            out.append(f'**{p.name}')
        elif p.default is p.empty:
            out.append(p.name)
        else:
            out.append(f'{p.name}={_default(p.default)}')
    return out


@pytest.mark.parametrize('dotted', sorted(JAZZY))
def test_double_signature_matches_jazzy(ros_modules: SimpleNamespace, dotted: str) -> None:
    assert _render(_resolve(dotted)) == JAZZY[dotted]


def test_the_adapter_uses_nothing_of_rclpy_outside_the_table(ros_modules: SimpleNamespace) -> None:
    """Every rclpy attribute the adapter module names is in the table (or is a class/enum it uses)."""
    import ast
    from pathlib import Path

    source = Path(ros_modules.adapter.__file__).read_text()
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split('.')[0] == 'rclpy':
            imported.update(f'{node.module}.{alias.name}' for alias in node.names)
    allowed_values = {'rclpy.qos.DurabilityPolicy', 'rclpy.qos.HistoryPolicy', 'rclpy.qos.ReliabilityPolicy',
                      'rclpy.exceptions.InvalidParameterTypeException',
                      'rclpy.exceptions.InvalidParameterValueException',
                      'rclpy.executors.ExternalShutdownException'}
    covered = {name.rsplit('.', 1)[0] if name.endswith('__init__') else name for name in JAZZY}
    missing = {name for name in imported if name not in allowed_values and not any(
        c == name or c.startswith(name + '.') for c in covered)}
    assert missing == set()
