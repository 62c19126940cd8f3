"""The parameter layer on a real rclpy node: descriptors, integer-to-float coercion at start-up
and at run time, refusals with their reasons, strict start-up, the node's own checks."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from grasp_runtime.node_parameters import NodeParameters, ParameterError
from grasp_runtime.parameter_spec import (
    ParameterSpec,
    build_config,
    check_values,
    config_values,
    field_parameter,
)


@dataclass(frozen=True)
class Ramp:
    rate_pa: float = 500.0
    zone_px: float = 10.0


@dataclass(frozen=True)
class Config:
    max_pa: float = 150000.0
    attempts: int = 3
    chambers: tuple[str, ...] = ('finger1_a',)
    ramp: Ramp = Ramp()


SPECS = (
    field_parameter(Config, 'max_pa', 'highest set-point, Pa', 1.0, 1e6),
    field_parameter(Config, 'attempts', 'tries', 1, 10),
    field_parameter(Config, 'chambers', 'chambers to use'),
    field_parameter(Config, 'ramp.rate_pa', 'ramp per frame, Pa', 0.001, 1e5),
    field_parameter(Config, 'ramp.zone_px', 'slow zone, px', 0.0, 100.0, name='zone'),
    ParameterSpec('mode', 'auto', 'model', choices=('auto', 'histogram', 'hsv_box')),
    ParameterSpec('gains', [1.0, 2.0], 'gains', 0.0, 10.0),
    ParameterSpec('polygon', None, 'polygon', kind='any'),
)


@pytest.fixture
def context():
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


def make(context, overrides=(), **options):
    node = Node('parameter_test', context=context, parameter_overrides=list(overrides))
    return node, NodeParameters(node, SPECS, **options)


def test_specs_take_their_defaults_from_the_dataclass_and_build_it_back():
    by_name = {s.name: s for s in SPECS}
    assert by_name['max_pa'].default == 150000.0 and by_name['zone'].default == 10.0
    assert by_name['chambers'].default == ['finger1_a'] and by_name['chambers'].kind == 'str_list'
    config = build_config(Config, SPECS, {'max_pa': 2, 'zone': 3, 'chambers': ['a', 'b']})
    assert config == Config(max_pa=2.0, chambers=('a', 'b'), ramp=Ramp(zone_px=3.0))
    assert isinstance(config.max_pa, float) and isinstance(config.chambers, tuple)
    assert config_values(SPECS, config)['zone'] == 3.0
    assert check_values(SPECS, {'max_pa': 0.0, 'attempts': 2.5, 'nope': 1}, unknown=True) == [
        'max_pa must be at least 1.0, got 0.0', 'attempts must be an integer, got 2.5',
        "unknown parameter 'nope'"]
    with pytest.raises(ValueError, match='attempts must be at least 1'):
        build_config(Config, SPECS, {'attempts': 0})


def test_integers_for_floats_at_start_up_and_at_run_time(context):
    node, parameters = make(context, [Parameter('max_pa', Parameter.Type.INTEGER, 200000),
                                      Parameter('gains', Parameter.Type.INTEGER_ARRAY, [3, 4])])
    try:
        assert parameters['max_pa'] == 200000.0 and isinstance(parameters['max_pa'], float)
        assert node.get_parameter('max_pa').type_ == Parameter.Type.DOUBLE
        assert parameters['gains'] == [3.0, 4.0]
        [result] = node.set_parameters([Parameter('max_pa', Parameter.Type.INTEGER, 120000)])
        assert result.successful, result.reason
        assert node.get_parameter('max_pa').value == 120000.0 and parameters['max_pa'] == 120000.0
        [result] = node.set_parameters([Parameter('gains', Parameter.Type.INTEGER_ARRAY, [5])])
        assert result.successful and parameters['gains'] == [5.0]
    finally:
        node.destroy_node()


def test_descriptors_show_range_and_choices(context):
    node, _ = make(context)
    try:
        [described] = node.describe_parameters(['max_pa'])
        assert described.floating_point_range[0].to_value == 1e6
        [described] = node.describe_parameters(['attempts'])
        assert described.integer_range[0].from_value == 1
        [described] = node.describe_parameters(['mode'])
        assert 'hsv_box' in described.additional_constraints
    finally:
        node.destroy_node()


def test_bad_values_are_refused_with_the_reason(context):
    node, parameters = make(context)
    try:
        for parameter, reason in (
            (Parameter('max_pa', Parameter.Type.DOUBLE, 0.0), 'max_pa'),  # rclpy's range check
            (Parameter('max_pa', Parameter.Type.DOUBLE, float('nan')), 'nan'),
            (Parameter('mode', Parameter.Type.STRING, 'box'), 'one of auto'),
            (Parameter('attempts', Parameter.Type.STRING, 'x'), ''),
        ):
            [result] = node.set_parameters([parameter])
            assert not result.successful and reason in result.reason
        assert parameters['max_pa'] == 150000.0 and parameters['mode'] == 'auto'
    finally:
        node.destroy_node()


def test_a_bad_start_up_value_falls_back_to_the_default_or_raises_when_strict(context):
    bad = [Parameter('attempts', Parameter.Type.INTEGER, 50),
           Parameter('mode', Parameter.Type.STRING, 'box'),
           Parameter('max_pa', Parameter.Type.STRING, 'a lot')]
    node, parameters = make(context, bad)
    try:
        assert parameters['attempts'] == 3 and parameters['mode'] == 'auto'
        assert parameters['max_pa'] == 150000.0
        assert len(parameters.startup_problems) == 3
        assert any('attempts must be at most 10' in p for p in parameters.startup_problems)
    finally:
        node.destroy_node()
    with pytest.raises(ParameterError, match="'max_pa': max_pa must be a number, got 'a lot'"):
        make(context, bad, strict=True)


def test_the_nodes_checks_refusals_and_apply(context):
    applied = []

    def check(values):
        return ['zone must not exceed max_pa'] if values['zone'] > values['max_pa'] else []

    def refuse(changed):
        return 'not while running' if 'chambers' in changed else None

    node, parameters = make(context, check=check, refuse=refuse, apply=applied.append)
    try:
        [result] = node.set_parameters([Parameter('max_pa', Parameter.Type.DOUBLE, 5.0)])
        assert not result.successful and 'zone must not exceed' in result.reason
        [result] = node.set_parameters([Parameter('chambers', Parameter.Type.STRING_ARRAY,
                                                  ['x'])])
        assert not result.successful and result.reason == 'not while running'
        [result] = node.set_parameters([Parameter('zone', Parameter.Type.INTEGER, 4)])
        assert result.successful and applied == [{'zone': 4.0}]
        [result] = node.set_parameters([Parameter('polygon', Parameter.Type.INTEGER_ARRAY,
                                                  [1, 2, 3, 4, 5, 6])])
        assert result.successful and parameters['polygon'] == [1, 2, 3, 4, 5, 6]
    finally:
        node.destroy_node()


def test_integers_for_floats_when_a_node_declares_two_tables(context):
    """The tracker declares ``objects`` first, then the rest: one coercion for both tables.

    With a pre-set callback per table, rclpy joined their lists and handed every parameter
    over twice, once still an integer, and refused it ('expected Type.DOUBLE got
    Type.INTEGER'); ``use_sim_time`` (in no table) must pass untouched.
    """
    node = Node('two_tables', context=context)
    try:
        first = NodeParameters(node, (ParameterSpec('objects', ['a'], 'names'),
                                      ParameterSpec('scale', 1.5, 'scale', 0.0, 10.0)))
        second = NodeParameters(node, SPECS)
        results = node.set_parameters([Parameter('max_pa', Parameter.Type.INTEGER, 120000),
                                       Parameter('scale', Parameter.Type.INTEGER, 2),
                                       Parameter('gains', Parameter.Type.INTEGER_ARRAY, [1, 7])])
        assert [r.reason for r in results] == ['', '', '']
        assert all(r.successful for r in results)
        assert second['max_pa'] == 120000.0 and first['scale'] == 2.0
        assert second['gains'] == [1.0, 7.0]
        result = node.set_parameters_atomically([
            Parameter('zone', Parameter.Type.INTEGER, 4),
            Parameter('scale', Parameter.Type.INTEGER, 3),
            Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        assert result.successful, result.reason
        assert node.get_parameter('zone').type_ == Parameter.Type.DOUBLE
        assert node.get_parameter('scale').value == 3.0 and second['zone'] == 4.0
    finally:
        node.destroy_node()
