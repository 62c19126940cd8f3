"""Parameters: one table, defaults repeated in the YAML files, every inconsistency reported."""

from __future__ import annotations

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import pytest
import yaml

from grasp_supervisor.parameters import (
    PARAMETERS,
    build_config,
    config_errors,
    defaults,
)

CONFIG_DIR = Path(get_package_share_directory('grasp_supervisor')) / 'config'


def _yaml(name: str) -> dict:
    return yaml.safe_load((CONFIG_DIR / name).read_text())['supervisor']['ros__parameters']


def test_supervisor_yaml_repeats_every_default_exactly():
    assert _yaml('supervisor.yaml') == defaults()


@pytest.mark.parametrize('scenario', ['touch.yaml', 'grasp_extract.yaml', 'slip.yaml'])
def test_scenario_files_are_valid_and_typed_like_the_defaults(scenario):
    values = _yaml(scenario)
    assert set(values) <= set(defaults()), set(values) - set(defaults())
    for name, value in values.items():
        assert type(value) is type(defaults()[name]), name
    assert config_errors({**defaults(), **values}) == []


def test_defaults_are_valid_and_every_parameter_is_described():
    assert config_errors(defaults()) == []
    for spec in PARAMETERS:
        assert spec.description
        if spec.kind in ('int', 'float'):
            assert spec.low is not None and spec.low <= spec.default <= spec.high, spec.name


def test_objects_and_pairs_follow_the_tasks():
    touch = build_config({'tasks': ['calibrate', 'touch']})
    assert touch.objects() == ('finger1', 'block')
    assert touch.pairs() == (('finger1', 'block'),)
    grasp = build_config({'tasks': ['grasp', 'extract'], 'grasp.fingers': ['finger2', 'finger3'],
                          'grasp.chambers': ['finger2_a', 'finger3_b']})
    assert grasp.objects() == ('finger2', 'finger3', 'bolt')
    assert grasp.pairs() == (('finger2', 'bolt'), ('finger3', 'bolt'))


def test_margin_grows_with_every_attempt():
    grasp = build_config({'grasp.margin_fraction': 0.1,
                          'grasp.margin_increase_fraction': 0.2}).grasp
    assert [round(grasp.margin_for(a), 6) for a in (1, 2, 3)] == [0.1, 0.3, 0.5]


@pytest.mark.parametrize(
    ('change', 'message'),
    [
        ({'tasks': []}, 'tasks is empty'),
        ({'tasks': ['touch', 'fly']}, "unknown task 'fly'"),
        ({'tasks': ['touch', 'calibrate']}, 'calibrate must be the first'),
        ({'tasks': ['calibrate']}, 'nothing to calibrate'),
        ({'tasks': ['extract']}, 'extract must come right after grasp'),
        ({'tasks': ['grasp', 'touch', 'extract']}, 'extract must come right after grasp'),
        ({'tasks': ['touch', 'touch']}, 'repeats'),
        ({'touch.finger': 'thumb'}, "unknown finger 'thumb'"),
        ({'touch.target': 'finger1'}, 'touch.target must name an object'),
        ({'touch.chambers': ['finger9_a']}, "unknown chamber 'finger9_a'"),
        ({'touch.chambers': ['finger2_a']}, 'belong to no finger of touch'),
        ({'tasks': ['grasp'], 'grasp.fingers': ['finger1']}, 'two different fingers'),
        ({'tasks': ['grasp'], 'grasp.fingers': ['finger1', 'finger1']}, 'two different'),
        ({'tasks': ['grasp'], 'grasp.chambers': ['finger1_a']}, 'no chamber of finger2'),
        ({'contact_threshold_px': 0.0}, 'contact_threshold_px must be'),
        ({'max_pressure_pa': 1000.0}, 'calibration.pulse_pa (30000.0) exceeds'),
        ({'extract.contact_open_px': 0.5}, 'contact_open_px (0.5) must be >='),
        ({'grasp.max_attempts': 0}, 'grasp.max_attempts must be'),
        ({'touch.ramp_pa_per_frame': -5.0}, 'touch.ramp_pa_per_frame must be'),
        ({'touch.ramp_pa_per_frame': float('nan')}, 'NaN'),
        ({'vision_timeout_s': 'soon'}, 'must be a number'),
    ],
)
def test_bad_values_get_a_clear_message(change, message):
    errors = config_errors({**defaults(), **change})
    assert any(message in e for e in errors), errors


def test_all_errors_are_reported_at_once():
    errors = config_errors({**defaults(), 'tasks': ['touch'], 'touch.finger': 'thumb',
                            'contact_threshold_px': -1.0})
    assert len(errors) >= 3
