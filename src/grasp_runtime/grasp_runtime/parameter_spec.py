"""A node's parameters as one typed table: names, defaults, descriptions, ranges (no ROS here).

Every node of the workspace declares its parameters from such a table
(:class:`grasp_runtime.node_parameters.NodeParameters` does the ROS side), and the offline
tools read the same names from YAML. A parameter that sets a field of a configuration
dataclass takes its default from that dataclass (:func:`field_parameter`), and
:func:`build_config` makes the dataclass from the values, so a default lives in one place
and no node maps parameters to fields by hand.

Integers are accepted wherever a float is expected (``max_pressure_pa: 200000``), at start-up
and at run time: :meth:`ParameterSpec.coerce` turns them into floats before they are checked.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass
import functools
import math
from typing import Any

KINDS = ('bool', 'int', 'float', 'str', 'str_list', 'int_list', 'float_list', 'any')


def _kind_of(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'int'
    if isinstance(value, float):
        return 'float'
    if isinstance(value, str):
        return 'str'
    if isinstance(value, (list, tuple)) and value:
        element = _kind_of(value[0])
        if element in ('str', 'int', 'float'):
            return f'{element}_list'
    raise ValueError(f'cannot tell the kind of parameter default {value!r}: give kind=')


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter. ``kind`` is inferred from ``default`` unless given (needed for empty
    lists and for ``'any'``, a dynamically typed parameter such as a polygon that may be
    unset). ``low``/``high`` bound numbers (inclusive), ``choices`` bound strings.
    ``owner``/``path``: the configuration dataclass and field path this parameter sets.
    ``tags``: what a node needs to know besides (e.g. ``'structural'``: not while running).
    ``rule``: a check of its own (a frame_id must not be empty), after type and range.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()
    kind: str = ''
    owner: type | None = None
    path: tuple[str, ...] = ()
    tags: frozenset[str] = frozenset()
    rule: Callable[[Any], str | None] | None = None  # a further check: why not, or None

    def __post_init__(self) -> None:
        if not self.kind:
            object.__setattr__(self, 'kind', _kind_of(self.default))
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: kind {self.kind!r} is not one of {KINDS}')
        if isinstance(self.default, tuple):
            object.__setattr__(self, 'default', list(self.default))

    @property
    def is_float(self) -> bool:
        return self.kind in ('float', 'float_list')

    def coerce(self, value: Any) -> Any:
        """``value`` in this parameter's type where that loses nothing: integers (and lists
        of them) for floats, integral floats for integers, tuples as lists."""
        if self.kind == 'float' and _is_number(value):
            return float(value)
        if self.kind == 'int' and isinstance(value, float) and value.is_integer():
            return int(value)
        if self.kind == 'float_list' and isinstance(value, (list, tuple)) \
                and all(_is_number(v) for v in value):
            return [float(v) for v in value]
        if self.kind == 'int_list' and isinstance(value, (list, tuple)):
            return [int(v) if isinstance(v, float) and v.is_integer() else v for v in value]
        if isinstance(value, tuple):
            return list(value)
        return value

    def check(self, value: Any) -> str | None:
        """Why ``value`` (already coerced) is not acceptable, or None when it is."""
        problem = self._type_problem(value)
        if problem is None and self.rule is not None and value is not None:
            reason = self.rule(value)
            problem = None if reason is None else f'{self.name} {reason}'
        return problem

    def _type_problem(self, value: Any) -> str | None:
        kind = self.kind
        if kind == 'any':
            return None
        if kind == 'bool':
            return None if isinstance(value, bool) else f'{self.name} must be true or false, ' \
                                                         f'got {value!r}'
        if kind in ('int', 'float'):
            if not _is_number(value) or (kind == 'int' and not isinstance(value, int)):
                article = 'an integer' if kind == 'int' else 'a number'
                return f'{self.name} must be {article}, got {value!r}'
            return self._range_problem(value)
        if kind == 'str':
            if not isinstance(value, str):
                return f'{self.name} must be a string, got {value!r}'
            if self.choices and value not in self.choices:
                return f'{self.name} must be one of {", ".join(self.choices)}, got {value!r}'
            return None
        element = kind.removesuffix('_list')
        if not isinstance(value, (list, tuple)):
            return f'{self.name} must be a list of {element}s, got {value!r}'
        for item in value:
            wrong = not isinstance(item, str) if element == 'str' else (
                not _is_number(item) or (element == 'int' and not isinstance(item, int)))
            if wrong:
                return f'{self.name} must be a list of {element}s, got {value!r}'
            if element != 'str':
                problem = self._range_problem(item)
                if problem:
                    return problem
        return None

    def _range_problem(self, value: float) -> str | None:
        if isinstance(value, float) and math.isnan(value):
            return f'{self.name} must not be NaN'
        if self.low is not None and value < self.low:
            return f'{self.name} must be at least {self.low}, got {value}'
        if self.high is not None and value > self.high:
            return f'{self.name} must be at most {self.high}, got {value}'
        return None


@functools.lru_cache(maxsize=64)
def _defaults_of(owner: type) -> Any:
    return owner()


def field_default(owner: type, path: Sequence[str]) -> Any:
    """The default of the field at ``path`` of dataclass ``owner`` (nested dataclasses
    followed through their own defaults): e.g. ``(SupervisorConfig, ('touch', 'timeout_s'))``."""
    value = _defaults_of(owner)
    for name in path:
        value = getattr(value, name)
    return list(value) if isinstance(value, tuple) else value


def field_parameter(owner: type, path: str, description: str, low: float | None = None,
                    high: float | None = None, *, name: str | None = None,
                    **options: Any) -> ParameterSpec:
    """A parameter that sets field ``path`` ('a.b.c') of ``owner``, with its default.

    ``name`` is the ROS parameter name when it differs from the path (the driver's
    ``command_timeout`` sets ``DriverConfig.command_timeout_s``).
    """
    steps = tuple(path.split('.'))
    return ParameterSpec(name or path, field_default(owner, steps), description, low, high,
                         owner=owner, path=steps, **options)


def defaults(specs: Iterable[ParameterSpec]) -> dict[str, Any]:
    return {spec.name: spec.default for spec in specs}


def check_values(specs: Iterable[ParameterSpec], values: Mapping[str, Any],
                 unknown: bool = False) -> list[str]:
    """Every problem of ``values`` (coerced first); with ``unknown``, names not in ``specs``
    are problems too (a YAML file with a typo)."""
    by_name = {spec.name: spec for spec in specs}
    problems = []
    for name, value in values.items():
        spec = by_name.get(name)
        if spec is None:
            if unknown:
                problems.append(f'unknown parameter {name!r}')
            continue
        problem = spec.check(spec.coerce(value))
        if problem:
            problems.append(problem)
    return problems


def _replace_path(instance: Any, path: tuple[str, ...], value: Any) -> Any:
    current = getattr(instance, path[0])
    if len(path) > 1:
        value = _replace_path(current, path[1:], value)
    elif isinstance(current, tuple) and isinstance(value, list):
        value = tuple(value)
    return dataclasses.replace(instance, **{path[0]: value})


def build_config(owner: type, specs: Iterable[ParameterSpec], values: Mapping[str, Any],
                 base: Any = None) -> Any:
    """``base`` (default: ``owner()``) with the value of every spec that sets a field of
    ``owner`` applied (coerced; missing values keep what ``base`` has). Raises ValueError
    listing every value that fails its spec."""
    own = [spec for spec in specs if spec.owner is owner]
    problems = check_values(own, {s.name: values[s.name] for s in own if s.name in values})
    if problems:
        raise ValueError('; '.join(problems))
    config = owner() if base is None else base
    for spec in own:
        if spec.name in values:
            config = _replace_path(config, spec.path, spec.coerce(values[spec.name]))
    return config


def config_values(specs: Iterable[ParameterSpec], config: Any) -> dict[str, Any]:
    """The parameter values of ``config`` (the inverse of :func:`build_config`)."""
    result = {}
    for spec in specs:
        if spec.owner is not None and isinstance(config, spec.owner):
            value: Any = config
            for name in spec.path:
                value = getattr(value, name)
            result[spec.name] = list(value) if isinstance(value, tuple) else value
    return result
