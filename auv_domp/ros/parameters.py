"""ROS parameters generated from the core schema (:mod:`auv_domp.params`).

Each node declares the parameters of the groups it uses (:data:`auv_domp.params.NODE_GROUPS`)
with descriptors (description with unit, range, read-only), reads them into a validated
:class:`~auv_domp.params.Config`, and validates runtime changes of the whole candidate
configuration before they are accepted. The values it was given for the other groups (the
shared params file) are kept, undeclared, for the rules that tie groups together.
"""

from __future__ import annotations

from typing import Any, Callable

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from auv_domp.config import (Config, config_from_flat, ConfigError, flatten, node_parameters,
                             ParamSpec, SPECS)

_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
          float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
          list: ParameterType.PARAMETER_DOUBLE_ARRAY}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ParameterDescriptor of one schema entry; ranges only where both ends are finite.

    One-sided and open bounds, list lengths and choices are stated in
    ``additional_constraints`` and enforced by the on-set validation of the whole config.
    """
    desc = ParameterDescriptor(name=spec.name, type=_TYPES[spec.kind],
                               description=spec.description, read_only=spec.read_only,
                               additional_constraints=f'allowed: {spec.range_text()}'
                               + (f', {spec.length} values' if spec.length else ''))
    if spec.low is not None and spec.high is not None and not spec.low_open:
        if spec.kind is int:
            desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                               step=0)]
        elif spec.kind is float:
            desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                            to_value=float(spec.high),
                                                            step=0.0)]
    return desc


def declare_config(node: Node, kind: str) -> Config:
    """Declare the parameters that node ``kind`` (``mpc_node``, ...) uses on ``node`` and
    return the validated Config.

    Raises
    ------
    ConfigError
        naming the parameter when a value from ``--params-file`` or ``-p`` is refused.
    """
    names = node_parameters(kind)
    # The other groups as given (params files, -p, parameter_overrides), never declared.
    given = {name: _value(p.value) for name, p in node._parameter_overrides.items()
             if name in SPECS and name not in names and p.value is not None}
    node._auv_domp_others = given
    values: dict[str, Any] = dict(given)
    for name in names:
        spec = SPECS[name]
        # rclpy cannot tell the type of an empty list: such parameters are declared by type
        # and stay uninitialised unless a params file or -p sets them.
        default = Parameter.Type.DOUBLE_ARRAY if spec.default == [] else spec.default
        try:
            param = node.declare_parameter(name, default, descriptor(spec))
        except ParameterException as err:
            raise ConfigError(_rclpy_reason(name, err)) from None
        values[name] = [] if param.value is None else _value(param.value)
    return config_from_flat(values)


def _get(node: Node, name: str) -> Any:
    try:
        return _value(node.get_parameter(name).value)
    except ParameterUninitializedException:
        return []


def _declared(node: Node) -> list[str]:
    return [name for name in SPECS if node.has_parameter(name)]


def current_config(node: Node) -> Config:
    """The node's present parameter values as a validated Config."""
    values = dict(getattr(node, '_auv_domp_others', {}))
    values.update({name: _get(node, name) for name in _declared(node)})
    return config_from_flat(values)


def add_validation(node: Node, on_change: Callable[[Config], None]) -> None:
    """Refuse any parameter change that makes the whole configuration invalid.

    ``on_change`` receives the new Config after a successful change; it must only record it
    (for example mark the solver for a rebuild between steps), not act at once.
    """
    validated: list[Config] = []  # the configuration the last accepted change makes

    def validate(params: list[Parameter]) -> SetParametersResult:
        candidate = dict(getattr(node, '_auv_domp_others', {}))
        candidate.update({name: _get(node, name) for name in _declared(node)})
        candidate.update({p.name: _value(p.value) for p in params if p.name in SPECS})
        try:
            config = config_from_flat(candidate)
        except ConfigError as err:
            return SetParametersResult(successful=False, reason=str(err))
        validated[:] = [config]
        return SetParametersResult(successful=True)

    def apply(params: list[Parameter]) -> None:
        # The configuration just validated is the one now set: not parsed a second time (a
        # storm of changes at 100 Hz spent 8 ms of the executor on each).
        if any(p.name in SPECS for p in params):
            on_change(validated.pop() if validated else current_config(node))

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(apply)


def overrides(config: Config) -> list[Parameter]:
    """Parameters reproducing ``config``, for ``Node(parameter_overrides=...)`` in tests.
    Empty lists are left out: rclpy would type them as byte arrays, and empty is the default."""
    return [Parameter(name, value=value) for name, value in flatten(config).items()
            if value != []]


def _value(value: Any) -> Any:
    return [float(v) for v in value] if hasattr(value, 'tolist') or isinstance(
        value, (list, tuple)) else value


def _rclpy_reason(name: str, err: Exception) -> str:
    spec = SPECS[name]
    return (f'{name}: {err} (allowed: {spec.range_text()}, type {spec.kind.__name__}; '
            f'{spec.description})')
