"""rclpy/rclpy/node.py (ros2/rclpy@32e4eae6, Jazzy): the Node subset the adapter uses.

Signatures are Jazzy's. The parameter path follows node.py: ``declare_parameter`` ->
``declare_parameters`` (type inferred from the default unless ``dynamic_typing``; an override
replaces the value) -> ``_set_parameters_atomically_common`` -> ``_apply_descriptor`` (read-only
refused on set, not on declare; type must match the descriptor; ``_apply_integer_range`` /
``_apply_floating_point_range`` with their edge and step rules) -> the on-set callbacks, newest
first (``add_on_set_parameters_callback`` inserts at index 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import yaml
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult

from rclpy.callback_groups import CallbackGroup, MutuallyExclusiveCallbackGroup
from rclpy.client import Client
from rclpy.clock import Clock, ROSClock
from rclpy.context import Context
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    NotInitializedException,
    ParameterAlreadyDeclaredException,
    ParameterNotDeclaredException,
)
from rclpy.guard_condition import GuardCondition
from rclpy.logging import get_logger
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, qos_profile_services_default
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rclpy.utilities import get_default_context, ros_arguments


class Node:
    PARAM_REL_TOL = 1e-6

    def __init__(
        self,
        node_name: str,
        *,
        context: Context | None = None,
        cli_args: list[str] | None = None,
        namespace: str | None = None,
        use_global_arguments: bool = True,
        enable_rosout: bool = True,
        start_parameter_services: bool = True,
        parameter_overrides: list[Parameter] | None = None,
        allow_undeclared_parameters: bool = False,
        automatically_declare_parameters_from_overrides: bool = False,
        enable_logger_service: bool = False,
    ) -> None:
        self._context = get_default_context() if context is None else context
        if not self._context.ok():
            raise NotInitializedException('cannot create node')
        namespace = namespace or ''
        self._name = node_name
        self._namespace = '/' + namespace.strip('/') if namespace.strip('/') else '/'
        args = (list(self._context.args) if use_global_arguments else []) + list(cli_args or [])
        remaps, params = ros_arguments(args)
        self._remaps = [rule.split(':=', 1) for rule in remaps]
        self._parameters: dict[str, Parameter] = {}
        self._descriptors: dict[str, ParameterDescriptor] = {}
        self._on_set_parameters_callbacks: list[Callable[[list[Parameter]], SetParametersResult]] = []
        self._parameter_overrides = {name: Parameter(name, value=yaml.safe_load(text)) for name, text in params.items()}
        self._parameter_overrides.update({p.name: p for p in parameter_overrides or []})
        self._allow_undeclared_parameters = allow_undeclared_parameters
        self._logger = get_logger(node_name)
        self._clock = ROSClock()
        self._graph = self._context._graph
        self._default_callback_group = MutuallyExclusiveCallbackGroup()
        self.publishers_: list[Publisher] = []
        self.subscriptions_: list[Subscription] = []
        self.services_: list[Service] = []
        self.clients_: list[Client] = []
        self.timers_: list[Timer] = []
        self.guards_: list[GuardCondition] = []
        self.destroyed = False
        self.executor: Any = None

    # node.py: @property def context(self) -> Context  ("Get the context associated with the node.")
    @property
    def context(self) -> Context:
        return self._context

    # --- identity, clock, logger, names --------------------------------------------------------
    def get_name(self) -> str:
        return self._name

    def get_namespace(self) -> str:
        return self._namespace

    def get_clock(self) -> Clock:
        return self._clock

    def get_logger(self) -> Any:
        return self._logger

    def resolve_topic_name(self, topic: str, *, only_expand: bool = False) -> str:
        """node.py -> rcl_node_resolve_name: expand (``~``, relative, absolute), then remap exact FQNs."""
        prefix = '' if self._namespace == '/' else self._namespace
        if topic.startswith('~'):
            expanded = f'{prefix}/{self._name}{topic[1:]}'
        elif topic.startswith('/'):
            expanded = topic
        else:
            expanded = f'{prefix}/{topic}'
        if only_expand:
            return expanded
        for src, dst in self._remaps:
            if self.resolve_topic_name(src, only_expand=True) == expanded:
                return self.resolve_topic_name(dst, only_expand=True)
        return expanded

    # --- parameters (node.py: declare_parameter .. _apply_floating_point_range) ----------------
    def declare_parameter(self, name: str, value: Any = None, descriptor: ParameterDescriptor | None = None,
                          ignore_override: bool = False) -> Parameter:
        descriptor = ParameterDescriptor() if descriptor is None else descriptor
        if name in self._parameters:
            raise ParameterAlreadyDeclaredException([name])
        if not descriptor.dynamic_typing:
            descriptor.type = Parameter.Type.from_parameter_value(value).value
            if descriptor.type == ParameterType.PARAMETER_NOT_SET:
                raise ValueError('Cannot declare a statically typed parameter with default value '
                                 'of type PARAMETER_NOT_SET')
        if not ignore_override and name in self._parameter_overrides:
            value = self._parameter_overrides[name].value
        parameter = Parameter(name, value=value)
        result = self._set_parameters_atomically_common([parameter], {name: descriptor})
        if not result.successful:
            if result.reason.startswith('Wrong parameter type'):
                raise InvalidParameterTypeException(parameter, Parameter.Type(descriptor.type).name)
            raise InvalidParameterValueException(name, value, result.reason)
        return self._parameters[name]

    def get_parameter(self, name: str) -> Parameter:
        if name in self._parameters:
            return self._parameters[name]
        raise ParameterNotDeclaredException(name)

    def describe_parameter(self, name: str) -> ParameterDescriptor:
        try:
            return self._descriptors[name]
        except KeyError:
            raise ParameterNotDeclaredException(name) from None

    def set_parameters(self, parameter_list: list[Parameter]) -> list[SetParametersResult]:
        """What ``ros2 param set`` ends in: one atomic set per parameter, read-only checked."""
        results = []
        for parameter in parameter_list:
            if parameter.name not in self._parameters and not self._allow_undeclared_parameters:
                raise ParameterNotDeclaredException([parameter.name])
            results.append(self._set_parameters_atomically_common([parameter]))
        return results

    def add_on_set_parameters_callback(
            self, callback: Callable[[list[Parameter]], SetParametersResult]) -> None:
        self._on_set_parameters_callbacks.insert(0, callback)

    def remove_on_set_parameters_callback(
            self, callback: Callable[[list[Parameter]], SetParametersResult]) -> None:
        self._on_set_parameters_callbacks.remove(callback)

    def _set_parameters_atomically_common(self, parameter_list: list[Parameter],
                                          descriptors: dict[str, ParameterDescriptor] | None = None
                                          ) -> SetParametersResult:
        for parameter in parameter_list:
            if descriptors is not None:
                result = self._apply_descriptor(parameter, descriptors[parameter.name], False)
            else:
                result = self._apply_descriptor(parameter, self._descriptors[parameter.name], True)
            if not result.successful:
                return result
        for callback in self._on_set_parameters_callbacks:
            result = callback(parameter_list)
            if not result.successful:
                return result
        for parameter in parameter_list:
            if descriptors is not None:
                self._descriptors[parameter.name] = descriptors[parameter.name]
            self._parameters[parameter.name] = parameter
        return SetParametersResult(successful=True)

    def _apply_descriptor(self, parameter: Parameter, descriptor: ParameterDescriptor,
                          check_read_only: bool = True) -> SetParametersResult:
        descriptor.name = parameter.name
        if check_read_only and descriptor.read_only:
            return SetParametersResult(successful=False,
                                       reason=f'Trying to set a read-only parameter: {parameter.name}.')
        if descriptor.dynamic_typing:
            descriptor.type = parameter.type_.value
        elif parameter.type_ != Parameter.Type.NOT_SET and parameter.type_.value != descriptor.type:
            return SetParametersResult(successful=False, reason=(
                f"Wrong parameter type, expected '{Parameter.Type(descriptor.type)}' got '{parameter.type_}'"))
        if parameter.type_ == Parameter.Type.INTEGER and descriptor.integer_range:
            return self._apply_integer_range(parameter, descriptor.integer_range[0])
        if parameter.type_ == Parameter.Type.DOUBLE and descriptor.floating_point_range:
            return self._apply_floating_point_range(parameter, descriptor.floating_point_range[0])
        return SetParametersResult(successful=True)

    def _apply_integer_range(self, parameter: Parameter, integer_range: Any) -> SetParametersResult:
        low = min(integer_range.from_value, integer_range.to_value)
        high = max(integer_range.from_value, integer_range.to_value)
        if parameter.value in (low, high):
            return SetParametersResult(successful=True)
        if not low < parameter.value < high:
            return SetParametersResult(successful=False, reason=(
                f'Parameter {parameter.name} out of range. Min: {low}, Max: {high}, value: {parameter.value}'))
        if integer_range.step != 0 and (parameter.value - low) % integer_range.step != 0:
            return SetParametersResult(successful=False, reason=(
                f'The parameter value for {parameter.name} is not a valid step. Min: {low}, max: {high}, '
                f'value: {parameter.value}, step: {integer_range.step}'))
        return SetParametersResult(successful=True)

    def _apply_floating_point_range(self, parameter: Parameter, fp_range: Any) -> SetParametersResult:
        low, high = min(fp_range.from_value, fp_range.to_value), max(fp_range.from_value, fp_range.to_value)
        if math.isclose(parameter.value, low, rel_tol=self.PARAM_REL_TOL) or \
                math.isclose(parameter.value, high, rel_tol=self.PARAM_REL_TOL):
            return SetParametersResult(successful=True)
        if not low < parameter.value < high:
            return SetParametersResult(successful=False, reason=(
                f'Parameter {parameter.name} out of range Min: {low}, Max: {high}, value: {parameter.value}'))
        if fp_range.step != 0.0:
            steps = round((parameter.value - low) / fp_range.step)
            if not math.isclose(low + steps * fp_range.step, parameter.value, rel_tol=self.PARAM_REL_TOL):
                return SetParametersResult(successful=False, reason=(
                    f'The parameter value for {parameter.name} is not close enough to a valid step.'))
        return SetParametersResult(successful=True)

    # --- entities ------------------------------------------------------------------------------
    @staticmethod
    def _validate_qos_or_depth_parameter(qos_or_depth: QoSProfile | int) -> QoSProfile:
        if isinstance(qos_or_depth, QoSProfile):
            return qos_or_depth
        if isinstance(qos_or_depth, int):
            return QoSProfile(depth=qos_or_depth)
        raise TypeError(f'Expected QoSProfile or int, but received {type(qos_or_depth)!r}')

    @property
    def default_callback_group(self) -> CallbackGroup:
        """node.py: the group of every entity created without one (mutually exclusive)."""
        return self._default_callback_group

    def _in_group(self, entity: Any, callback_group: CallbackGroup | None) -> Any:
        """node.py: ``callback_group = callback_group or self.default_callback_group``, ``add_entity``."""
        group = self.default_callback_group if callback_group is None else callback_group
        entity.callback_group = group
        group.add_entity(entity)
        return entity

    def create_publisher(self, msg_type: Any, topic: str, qos_profile: QoSProfile | int, *,
                         callback_group: Any = None, event_callbacks: Any = None,
                         qos_overriding_options: Any = None, publisher_class: type = Publisher) -> Publisher:
        publisher = publisher_class(self._graph, msg_type, self.resolve_topic_name(topic),
                                    self._validate_qos_or_depth_parameter(qos_profile))
        self._graph.add_publisher(publisher)
        self.publishers_.append(publisher)
        return publisher

    def create_subscription(self, msg_type: Any, topic: str, callback: Callable[[Any], None],
                            qos_profile: QoSProfile | int, *, callback_group: Any = None,
                            event_callbacks: Any = None, qos_overriding_options: Any = None,
                            raw: bool = False) -> Subscription:
        subscription = Subscription(self._graph, msg_type, self.resolve_topic_name(topic), callback,
                                    self._validate_qos_or_depth_parameter(qos_profile), raw=raw)
        self._in_group(subscription, callback_group)
        self.subscriptions_.append(subscription)
        self._graph.add_subscription(subscription)
        return subscription

    def get_topic_names_and_types(self, no_demangle: bool = False) -> list[tuple[str, list[str]]]:
        return self._graph.topic_names_and_types()

    def get_publishers_info_by_topic(self, topic_name: str, no_mangle: bool = False) -> list[TopicEndpointInfo]:
        topic = self.resolve_topic_name(topic_name)
        with self._graph.lock:
            return [TopicEndpointInfo(p.topic_name, p.qos_profile) for p in self._graph.publishers
                    if p.topic_name == topic]

    def create_client(self, srv_type: Any, srv_name: str, *, qos_profile: QoSProfile = qos_profile_services_default,
                      callback_group: Any = None) -> Client:
        client = Client(self._graph, srv_type, self.resolve_topic_name(srv_name), qos_profile)
        self._in_group(client, callback_group)
        self.clients_.append(client)
        return client

    def create_service(self, srv_type: Any, srv_name: str, callback: Callable[[Any, Any], Any], *,
                       qos_profile: QoSProfile = qos_profile_services_default,
                       callback_group: Any = None) -> Service:
        service = Service(self._graph, srv_type, self.resolve_topic_name(srv_name), callback, qos_profile)
        self._in_group(service, callback_group)
        self._graph.services[service.srv_name] = service
        self.services_.append(service)
        return service

    def create_timer(self, timer_period_sec: float, callback: Callable[[], Any] | None,
                     callback_group: Any = None, clock: Clock | None = None, autostart: bool = True) -> Timer:
        timer = Timer(callback, callback_group, int(float(timer_period_sec) * 1_000_000_000),
                      clock or self._clock, context=self._context, autostart=autostart)
        self._in_group(timer, callback_group)
        self.timers_.append(timer)
        return timer

    def create_guard_condition(self, callback: Callable[[], Any], callback_group: Any = None) -> GuardCondition:
        guard = GuardCondition(callback, callback_group, context=self._context)
        self._in_group(guard, callback_group)
        self.guards_.append(guard)
        return guard

    def destroy_node(self) -> None:
        for entity in [*self.publishers_, *self.subscriptions_, *self.services_, *self.clients_,
                       *self.timers_, *self.guards_]:
            entity.destroy()
        self.publishers_.clear()
        self.subscriptions_.clear()
        self.services_.clear()
        self.timers_.clear()
        self.destroyed = True
