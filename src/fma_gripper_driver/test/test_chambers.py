"""Chamber names and command validation (pure)."""

from __future__ import annotations

import numpy as np
import pytest

from fma_gripper_driver.chambers import CommandError, apply_command, chamber_index, validate_command
from grasp_common.chambers import CHAMBER_COUNT, CHAMBER_NAMES


def test_names_are_the_wire_order_of_architecture_md():
    assert CHAMBER_COUNT == 9
    assert CHAMBER_NAMES == (
        'finger1_a', 'finger1_b', 'finger1_c',
        'finger2_a', 'finger2_b', 'finger2_c',
        'finger3_a', 'finger3_b', 'finger3_c',
    )
    assert chamber_index('finger2_c') == 5


def test_a_full_command_in_any_order_lands_in_wire_order():
    names = list(reversed(CHAMBER_NAMES))
    values = [float(i) for i in range(9)]
    result = apply_command(np.zeros(9), names, values)
    assert result.tolist() == [8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0]


def test_a_partial_command_keeps_the_other_chambers():
    current = np.full(9, 7.0)
    result = apply_command(current, ['finger3_b'], [1000.0])
    assert result[7] == 1000.0
    assert np.count_nonzero(result == 7.0) == 8
    assert current[7] == 7.0  # not modified in place


@pytest.mark.parametrize(
    ('names', 'values', 'message'),
    [
        (['finger4_a'], [1.0], "unknown chamber name 'finger4_a'"),
        (['finger1_a', 'finger1_a'], [1.0, 2.0], "'finger1_a' appears more than once"),
        (['finger1_a', 'finger1_b'], [1.0], '2 names but 1 effort values'),
        (['finger1_a'], [], '1 names but 0 effort values'),
        ([], [], 'names no chamber'),
        (['finger1_a'], [float('nan')], "pressure for 'finger1_a' is nan"),
        (['finger1_b'], [float('inf')], "pressure for 'finger1_b' is inf"),
        (['finger1_c'], [float('-inf')], 'is -inf'),
        (['finger1_c'], ['abc'], 'is not a number'),
    ],
)
def test_bad_commands_raise_a_typed_error_that_says_why(names, values, message):
    with pytest.raises(CommandError, match=message.replace('(', r'\(')):
        validate_command(names, values)


def test_command_error_is_a_value_error():
    assert issubclass(CommandError, ValueError)
