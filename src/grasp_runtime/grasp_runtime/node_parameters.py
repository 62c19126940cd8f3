"""Declare a node's parameter table on the node, and keep its values checked (ROS shell).

One implementation for every node of the workspace:

* each :class:`~grasp_runtime.parameter_spec.ParameterSpec` is declared with a descriptor
  (description, read-only, the range as ``FloatingPointRange`` / ``IntegerRange``, the
  choices as ``additional_constraints``), so ``ros2 param describe`` shows it;
* integers are accepted for floats at start-up (``-p max_pressure_pa:=200000``, a YAML
  ``200000``) and at run time (``ros2 param set /driver max_pressure_pa 200000``), through
  rclpy's public API only: a pre-set callback turns them into doubles at run time, and a
  start-up override of the wrong type is read through a dynamically typed declaration,
  coerced and declared again;
* a bad start-up value is logged and replaced by the default (``strict=False``), or raises
  :class:`ParameterError` (``strict=True``, for the driver: a valve driver does not start on
  a configuration it cannot honour);
* every run-time change is checked in one on-set callback: each value against its spec,
  then the whole set with the node's ``check`` (only problems that the change introduces
  are refused, so a bad start-up configuration can be fixed one parameter at a time), then
  the node's ``refuse`` (e.g. "not while a run is active"); accepted changes reach the
  node's ``apply`` after they are set.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
import functools
from typing import Any
import weakref

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from grasp_runtime.parameter_spec import ParameterSpec

_TYPES = {
    'bool': ParameterType.PARAMETER_BOOL,
    'int': ParameterType.PARAMETER_INTEGER,
    'float': ParameterType.PARAMETER_DOUBLE,
    'str': ParameterType.PARAMETER_STRING,
    'str_list': ParameterType.PARAMETER_STRING_ARRAY,
    'int_list': ParameterType.PARAMETER_INTEGER_ARRAY,
    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
}
_RCLPY_TYPES = {
    'bool': Parameter.Type.BOOL,
    'int': Parameter.Type.INTEGER,
    'float': Parameter.Type.DOUBLE,
    'str': Parameter.Type.STRING,
    'str_list': Parameter.Type.STRING_ARRAY,
    'int_list': Parameter.Type.INTEGER_ARRAY,
    'float_list': Parameter.Type.DOUBLE_ARRAY,
}


# The float specs of every table declared on a node, for its one pre-set callback.
_FLOAT_SPECS: weakref.WeakKeyDictionary[Node, dict[str, ParameterSpec]] = \
    weakref.WeakKeyDictionary()


class ParameterError(ValueError):
    """A start-up value the node refuses to run with (``strict``); the message says which."""


def descriptor_of(spec: ParameterSpec) -> ParameterDescriptor:
    """What ``ros2 param describe`` shows of ``spec``."""
    descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.kind == 'any':
        descriptor.dynamic_typing = True
        return descriptor
    descriptor.type = _TYPES[spec.kind]
    if spec.low is not None and spec.high is not None:
        if spec.kind in ('float', 'float_list'):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
        elif spec.kind in ('int', 'int_list'):
            descriptor.integer_range = [IntegerRange(
                from_value=int(spec.low), to_value=int(spec.high), step=1)]
    if spec.choices:
        descriptor.additional_constraints = f'one of: {", ".join(spec.choices)}'
    return descriptor


def _typed_default(spec: ParameterSpec) -> Any:
    """The default to declare: an empty list or None needs its type spelled out."""
    if spec.kind == 'any':
        return None
    if spec.default is None or (isinstance(spec.default, list) and not spec.default):
        return _RCLPY_TYPES[spec.kind]
    return spec.default


class NodeParameters:
    """The parameters of ``node`` from ``specs``; :attr:`values` holds the current ones.

    ``check(values)`` lists the problems of a whole set of values (consistency between
    parameters); ``refuse(changed)`` returns why a change is not allowed now, or None;
    ``apply(changed)`` is called with every accepted change, after it is set.
    """

    def __init__(self, node: Node, specs: Iterable[ParameterSpec], *,
                 check: Callable[[Mapping[str, Any]], list[str]] | None = None,
                 refuse: Callable[[Mapping[str, Any]], str | None] | None = None,
                 apply: Callable[[Mapping[str, Any]], None] | None = None,
                 strict: bool = False) -> None:
        self.node = node
        self.specs = {spec.name: spec for spec in specs}
        self._check, self._refuse, self._apply = check, refuse, apply
        self.startup_problems: list[str] = []
        self.values: dict[str, Any] = {}
        for spec in self.specs.values():
            self.values[spec.name] = self._declare(spec, strict)
        _register_floats(node, self.specs.values())
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    # -- start-up ---------------------------------------------------------------------

    def _declare(self, spec: ParameterSpec, strict: bool) -> Any:
        """Read the start-up override (if any) through a dynamically typed declaration, so
        that one of another type (an integer for a float) is read rather than refused;
        coerce and check it; declare the parameter for good with it, or with the default."""
        probe = self.node.declare_parameter(
            spec.name, None, ParameterDescriptor(dynamic_typing=True))
        override = probe.value
        self.node.undeclare_parameter(spec.name)
        value = spec.default
        if override is not None:
            coerced = spec.coerce(override)
            problem = spec.check(coerced)
            if problem is None:
                value = coerced
            elif strict:
                raise ParameterError(f'parameter {spec.name!r}: {problem}')
            else:
                text = f'parameter {spec.name}: {problem}; using the default {spec.default!r}'
                self.startup_problems.append(text)
                self.node.get_logger().error(text)
        default = _typed_default(spec) if value is None or value == [] else value
        declared = self.node.declare_parameter(spec.name, default, descriptor_of(spec),
                                               ignore_override=True).value
        return [] if declared is None and spec.kind.endswith('_list') else declared

    # -- run time ---------------------------------------------------------------------

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        changed = {p.name: p.value for p in parameters if p.name in self.specs}
        problems = []
        for name, value in changed.items():
            spec = self.specs[name]
            problem = None if value is None and spec.kind == 'any' else spec.check(value)
            if problem:
                problems.append(problem)
        if not problems and self._check is not None and changed:
            before = set(self._check(self.values))
            problems = [p for p in self._check({**self.values, **changed}) if p not in before]
        if not problems and self._refuse is not None and changed:
            reason = self._refuse(changed)
            if reason:
                problems.append(reason)
        return SetParametersResult(successful=not problems, reason='; '.join(problems))

    def _applied(self, parameters: list[Parameter]) -> None:
        changed = {p.name: p.value for p in parameters if p.name in self.specs}
        if not changed:
            return
        self.values.update(changed)
        if self._apply is not None:
            self._apply(changed)


def _register_floats(node: Node, specs: Iterable[ParameterSpec]) -> None:
    """Add the float ``specs`` to ``node``'s coercion; the first table installs it."""
    floats = {spec.name: spec for spec in specs if spec.is_float}
    known = _FLOAT_SPECS.get(node)
    if known is not None:
        known.update(floats)
        return
    _FLOAT_SPECS[node] = floats
    node.add_pre_set_parameters_callback(functools.partial(_coerce, weakref.ref(node)))


def _coerce(node_ref: weakref.ref[Node], parameters: list[Parameter]) -> list[Parameter]:
    """Pre-set: an integer (or integer array) for a float parameter becomes a double; every
    other parameter passes unchanged (``use_sim_time``, another table's)."""
    node = node_ref()
    floats = {} if node is None else _FLOAT_SPECS.get(node, {})
    result = []
    for parameter in parameters:
        spec = floats.get(parameter.name)
        if spec is not None and parameter.type_ in (
                Parameter.Type.INTEGER, Parameter.Type.INTEGER_ARRAY):
            parameter = Parameter(parameter.name, _RCLPY_TYPES[spec.kind],
                                  spec.coerce(parameter.value))
        result.append(parameter)
    return result
