"""Calibration recovers a known chamber map from synthetic snake motion."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_supervisor.calibration import chamber_gain, choose_chambers
from grasp_supervisor.phases import Phase

UP = np.array([0.0, -1.0])


@pytest.mark.parametrize(
    ('gains', 'direction', 'expected', 'source'),
    [
        ({'finger1_a': (0, -1e-3), 'finger1_b': (1e-3, 0), 'finger1_c': (0, 1e-3)},
         UP, ('finger1_a',), 'calibrated'),
        ({'finger1_a': (0, 1e-3), 'finger1_b': (0.5e-3, -0.8e-3), 'finger1_c': (-0.5e-3, -0.8e-3)},
         UP, ('finger1_b', 'finger1_c'), 'calibrated'),
        # too small to see (0.5 px at the pulse pressure < min_motion_px 1)
        ({'finger1_a': (0, -1e-4), 'finger1_b': (0, 0), 'finger1_c': (0, 0)},
         UP, ('finger1_c',), 'fallback'),
        # moves, but never towards the target
        ({'finger1_a': (1e-3, 0), 'finger1_b': (0, 1e-3), 'finger1_c': (-1e-3, 0)},
         UP, ('finger1_c',), 'fallback'),
        # unknown direction
        ({'finger1_a': (0, -1e-3)}, np.zeros(2), ('finger1_c',), 'fallback'),
    ],
)
def test_choose_chambers(gains, direction, expected, source):
    choice = choose_chambers('finger1', 'block', {c: np.array(g) for c, g in gains.items()},
                             direction, pulse_pa=5000.0, min_motion_px=1.0, min_alignment=0.5,
                             fallback=('finger1_c',))
    assert choice.chambers == expected
    assert choice.source == source
    assert 'finger1→block' in choice.describe()


def test_chamber_gain_needs_a_positive_pressure():
    assert np.allclose(chamber_gain(np.array([2.0, -4.0]), 2000.0), [1e-3, -2e-3])
    with pytest.raises(ValueError):
        chamber_gain(np.array([1.0, 0.0]), 0.0)


TOUCH_MAPS = [
    # chamber a lifts the finger towards the block
    ({'finger1_a': (0.0, -1e-3), 'finger1_b': (0.87e-3, 0.5e-3), 'finger1_c': (-0.87e-3, 0.5e-3)},
     ('finger1_a',)),
    # the finger is mounted the other way round: b and c together lift it
    ({'finger1_a': (0.0, 1e-3), 'finger1_b': (0.87e-3, -0.5e-3), 'finger1_c': (-0.87e-3, -0.5e-3)},
     ('finger1_b', 'finger1_c')),
    # rotated by 120°: c lifts it
    ({'finger1_a': (0.87e-3, 0.5e-3), 'finger1_b': (-0.87e-3, 0.5e-3), 'finger1_c': (0.0, -1e-3)},
     ('finger1_c',)),
]


@pytest.mark.parametrize(('gains', 'expected'), TOUCH_MAPS)
def test_calibration_recovers_the_touch_chamber_map(world_kit, gains, expected):
    # the configured map is deliberately wrong for every case but the fallback one
    sup = world_kit.make_supervisor(tasks=['calibrate', 'touch'],
                                    touch__chambers=['finger1_b'])
    world = world_kit.touch_world(gains=gains)
    commands = world_kit.run(sup, world)
    choice = sup.choices[('touch', 'finger1')]
    assert choice.source == 'calibrated'
    assert choice.chambers == expected
    assert world_kit.phases_of(commands) == ['calibrate', 'touch', 'done']
    # only the chosen chambers were inflated for the touch
    final = commands[-1].setpoints
    inflated = {('finger1_a', 'finger1_b', 'finger1_c')[i] for i in range(3) if final[i] > 0}
    assert inflated == set(expected)
    assert 'calibrated: finger1→block' in commands[-1].transitions[0].reason or \
        any('calibrated' in t.reason for c in commands for t in c.transitions)


def test_calibration_pulses_one_chamber_of_each_finger_at_a_time(world_kit):
    sup = world_kit.make_supervisor(tasks=['calibrate', 'grasp', 'extract'],
                                    grasp__chambers=['finger1_b', 'finger2_c'])
    world = world_kit.grasp_world(hold_pa=0.0)
    commands = world_kit.run(sup, world)
    pulses = {tuple(np.flatnonzero(c.setpoints)) for c in commands
              if c.phase is Phase.CALIBRATE and c.setpoints is not None and c.setpoints.any()}
    assert pulses == {(0, 3), (1, 4), (2, 5)}  # a, b, c of finger1 and finger2 together
    assert sup.choices[('grasp', 'finger1')].chambers == ('finger1_a',)
    assert sup.choices[('grasp', 'finger2')].chambers == ('finger2_a',)
    assert sup.phase is Phase.DONE


def test_a_finger_that_does_not_move_falls_back_to_the_configured_map(world_kit):
    sup = world_kit.make_supervisor(tasks=['calibrate', 'touch'],
                                    touch__chambers=['finger1_a'], touch__timeout_s=1.0)
    world = world_kit.touch_world(gains={'finger1_a': (0.0, 0.0)})
    commands = world_kit.run(sup, world)
    choice = sup.choices[('touch', 'finger1')]
    assert choice.source == 'fallback' and choice.chambers == ('finger1_a',)
    calibrated = next(t.reason for c in commands for t in c.transitions
                      if t.phase is Phase.TOUCH)
    assert 'calibration inconclusive' in calibrated
    assert sup.phase is Phase.FAILED and 'touch timed out' in sup.reason


def test_gains_use_the_measured_pressure_when_the_chambers_lag(world_kit):
    sup = world_kit.make_supervisor(tasks=['calibrate', 'touch'])
    world = world_kit.touch_world(tau_s=0.15)  # 0.2 s pulse: the gauge reaches ~74 %
    world_kit.run(sup, world)
    motion = sup.choices[('touch', 'finger1')].motion_px
    # 1e-3 px/Pa at the 5 kPa pulse is 5 px, whatever the lag
    assert motion['finger1_a'] == pytest.approx(5.0, rel=0.02)


def test_a_pulse_ends_early_when_the_finger_touches(world_kit):
    sup = world_kit.make_supervisor(tasks=['calibrate', 'touch'])
    world = world_kit.touch_world(gap_px=3.0)  # the 5 px pulse of chamber a would touch
    commands = world_kit.run(sup, world)
    assert sup.choices[('touch', 'finger1')].chambers == ('finger1_a',)
    pulse_frames = [c for c in commands if c.phase is Phase.CALIBRATE and c.stage == 'pulse'
                    and c.setpoints is not None and c.setpoints[0] > 0]
    assert len(pulse_frames) < 0.2 / world_kit.FRAME_S
    assert sup.phase is Phase.DONE


def test_a_chamber_pulling_away_is_never_part_of_the_choice():
    """Seen in a slip run: a (towards, slightly sideways) + b (away, sideways the other way)
    summed to a straighter vector than a alone, and b's pressure pushed the bolt off."""
    import numpy as np

    from grasp_supervisor.calibration import choose_chambers

    gains = {
        'finger2_a': np.array([9.0, 0.3]) / 1e4,
        'finger2_b': np.array([-4.4, -0.3]) / 1e4,
        'finger2_c': np.array([-4.5, 0.2]) / 1e4,
    }
    choice = choose_chambers('finger2', 'bolt', gains, np.array([1.0, 0.0]), 1e4, 2.0, 0.5,
                             ('finger2_a',))
    assert choice.chambers == ('finger2_a',)
    assert choice.source == 'calibrated'
