"""The phase logic, table-driven on scripted observations of a synthetic world.

Every transition, every timeout, slip and retry, abort / loss / driver fault in each phase.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from grasp_common.contact_pairs import pair_key
from grasp_supervisor.observation import ERROR, OK, WARN, Contact, Health
from grasp_supervisor.phases import Phase

TOUCH = ['calibrate', 'touch']
GRASP = ['calibrate', 'grasp', 'extract']


def final(commands):
    return commands[-1]


# ----------------------------------------------------------------- complete runs


def test_touch_runs_calibrate_touch_done_and_holds(world_kit):
    sup = world_kit.make_supervisor(tasks=TOUCH)
    world = world_kit.touch_world()
    commands = world_kit.run(sup, world)
    assert world_kit.phases_of(commands) == ['calibrate', 'touch', 'done']
    fingers, objects = world.boxes()
    assert world_kit.gap(fingers['finger1'], objects['block']) < 1.0
    assert sup.progress == 1.0 and final(commands).progress == 1.0
    assert 'touches block' in sup.reason
    held = final(commands).setpoints.copy()
    assert held[0] > 0 and not held[1:].any()
    # done holds: later frames keep the same set-points, no vent, no arm motion
    for _ in range(5):
        command = sup.step(world.observe())
        assert np.array_equal(command.setpoints, held)
        assert not command.vent and command.z_m is None and command.phase is Phase.DONE


def test_every_command_carries_the_stamp_of_the_frame_that_caused_it(world_kit):
    sup = world_kit.make_supervisor(tasks=TOUCH)
    world = world_kit.touch_world()
    sup.start(0.0, world_kit.STAMP0_NS)
    seen = 0
    while sup.running:
        obs = world.observe()
        command = sup.step(obs)
        world.apply(command)
        assert command.stamp_ns == obs.stamp_ns
        seen += 1
    assert seen > 10
    # a tick between frames (a timeout) carries the stamp it is given
    sup = world_kit.make_supervisor(tasks=['touch'], touch__timeout_s=0.5)
    sup.start(0.0, 5)
    command = sup.tick(1.0, 12345)
    assert command.phase is Phase.FAILED and command.stamp_ns == 12345


def test_touch_progress_rises_from_zero_to_one(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    commands = world_kit.run(sup, world_kit.touch_world())
    progress = [c.progress for c in commands if c.phase is Phase.TOUCH]
    assert progress[0] == pytest.approx(0.0, abs=0.05)
    assert all(b >= a - 1e-9 for a, b in itertools.pairwise(progress))
    assert final(commands).progress == 1.0
    assert sup.choices[('touch', 'finger1')].source == 'configured'


def test_the_ramp_slows_down_near_contact(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'], touch__ramp_pa_per_frame=400.0,
                                    touch__slow_zone_px=10.0, touch__slow_fraction=0.25,
                                    max_lead_pa=0.0)
    commands = world_kit.run(sup, world_kit.touch_world())
    pressures = [c.setpoints[0] for c in commands if c.phase is Phase.TOUCH]
    steps = np.diff(pressures)
    assert steps[0] == pytest.approx(400.0)
    assert 100.0 <= steps[-1] < 200.0  # within 1..4 px of contact: 25..55 % of the ramp


def test_grasp_and_extract_in_one_attempt(world_kit):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__margin_fraction=0.3)
    world = world_kit.grasp_world(hold_pa=2000.0)
    commands = world_kit.run(sup, world)
    assert world_kit.phases_of(commands) == ['calibrate', 'grasp', 'extract', 'done']
    assert sup.attempt == 1 and world.vents == 0
    assert 'extracted' in sup.reason
    _, objects = world.boxes()
    assert objects['bolt'][1] == pytest.approx(200 - 0.03 * world.px_per_m)  # lifted 60 px
    z = [c.z_m for c in commands if c.z_m is not None]
    assert z[-1] == pytest.approx(0.03)
    assert all(0 <= b - a <= 0.01 * world_kit.FRAME_S + 1e-12 for a, b in itertools.pairwise(z))
    # the margin: set-points 30 % above those at first contact
    grasp = [c for c in commands if c.phase is Phase.GRASP and c.setpoints is not None]
    contact = next(c.setpoints for c, n in itertools.pairwise(grasp)
                   if n.stage == 'settle')
    squeezed = next(c.setpoints for c in grasp if c.stage == 'settle')
    assert squeezed[0] == pytest.approx(contact[0] * 1.3, rel=1e-6)
    assert squeezed[3] == pytest.approx(contact[3] * 1.3, rel=1e-6)


def test_extract_progress_follows_the_lift(world_kit):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__margin_fraction=0.3)
    commands = world_kit.run(sup, world_kit.grasp_world(hold_pa=2000.0))
    lifting = [c for c in commands if c.phase is Phase.EXTRACT and c.stage == 'lift']
    for c in lifting:
        assert c.progress == pytest.approx(0.95 * c.z_m / 0.03)


def test_done_can_be_started_again(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    world_kit.run(sup, world_kit.touch_world())
    assert sup.phase is Phase.DONE
    ok, _, command = sup.start(100.0, 1)
    assert ok and command.phase is Phase.TOUCH and sup.attempt == 1
    assert not command.setpoints.any()


def test_contacts_missing_from_a_frame_are_measured_from_the_snakes(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    for _ in range(200):
        world.apply(sup.step(world.observe(contacts=False)))
        if not sup.running:
            break
    assert sup.phase is Phase.DONE


# ----------------------------------------------------------------- slip, regrasp, stability


def test_slip_releases_and_regrasps_with_a_larger_margin(world_kit):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__margin_fraction=0.05,
                                    grasp__margin_increase_fraction=0.25)
    world = world_kit.grasp_world(hold_pa=2000.0)
    commands = world_kit.run(sup, world)
    assert world_kit.phases_of(commands) == ['calibrate', 'grasp', 'extract', 'grasp',
                                             'extract', 'done']
    assert sup.attempt == 2
    retry = next(c for c in commands if c.attempt == 2)
    assert retry.vent and not retry.setpoints.any()
    assert 'slip' in retry.reason and 'lagged' in retry.reason and 'margin 30%' in retry.reason
    assert world.vents == 1
    # the regrasp lowered the arm back to the start before closing again
    release = [c for c in commands if c.stage == 'release']
    assert release and release[-1].z_m == 0.0
    assert all(not c.setpoints.any() for c in release)
    first = next(c.setpoints for c in commands if c.stage == 'settle' and c.attempt == 1)
    second = next(c.setpoints for c in commands if c.stage == 'settle' and c.attempt == 2)
    assert second[0] > first[0] * 1.15


def test_slip_on_every_attempt_fails_after_max_attempts(world_kit):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__max_attempts=3)
    world = world_kit.grasp_world(hold_pa=1e6)
    commands = world_kit.run(sup, world)
    assert world_kit.phases_of(commands) == ['calibrate', 'grasp', 'extract', 'grasp', 'extract',
                                             'grasp', 'extract', 'failed']
    assert sup.phase is Phase.FAILED and sup.attempt == 3
    assert 'giving up after 3 of 3 attempts' in sup.reason
    assert world.vents == 3
    assert final(commands).vent and not final(commands).setpoints.any()


def _shift(obs, name, dy):
    snakes = dict(obs.snakes)
    snakes[name] = snakes[name] + np.array([0.0, dy])
    return dataclasses.replace(obs, snakes=snakes)


def _open_contact(obs, name, target):
    contacts = dict(obs.contacts)
    contacts[pair_key(name, target)] = Contact(5.0, 10.0)
    return dataclasses.replace(obs, contacts=contacts)


@pytest.mark.parametrize(
    ('tamper', 'expected'),
    [
        (lambda obs, n: _shift(obs, 'bolt', 1.0 * n), 'moved against the fingers'),
        (lambda obs, n: _open_contact(obs, 'finger2', 'bolt') if n > 5 else obs,
         'contact opened during extraction'),
    ],
    ids=['against', 'contact-open'],
)
def test_slip_is_seen_by_vision(world_kit, tamper, expected):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__max_attempts=1,
                                    grasp__margin_fraction=0.3)
    world = world_kit.grasp_world(hold_pa=0.0)
    counter = {'n': 0}

    def hook(sup, world, obs):
        if sup.phase is Phase.EXTRACT:
            counter['n'] += 1
            return tamper(obs, counter['n'])
        return None

    world_kit.run(sup, world, hook=hook)
    assert sup.phase is Phase.FAILED
    assert expected in sup.reason


def test_stability_check_catches_a_weak_grasp_and_regrasps(world_kit):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__stability_check=True,
                                    grasp__stability_delta_pa=4000.0, grasp__margin_fraction=0.05,
                                    grasp__margin_increase_fraction=0.25)
    world = world_kit.grasp_world(hold_pa=2000.0)
    commands = world_kit.run(sup, world)
    assert world_kit.phases_of(commands) == ['calibrate', 'grasp', 'grasp', 'extract', 'done']
    retry = next(c for c in commands if c.attempt == 2)
    assert 'unstable grasp' in retry.reason
    perturbed = [c.setpoints for c in commands if c.stage == 'stability']
    held = next(c.setpoints for c in commands if c.stage == 'settle' and c.attempt == 2)
    last = perturbed[-1]
    assert last[0] == pytest.approx(held[0] + 4000.0) and last[3] == pytest.approx(held[3] - 4000.0)


# ----------------------------------------------------------------- timeouts


TIMEOUTS = [
    ('calibrate', TOUCH, {'calibration__timeout_s': 0.5}, {}, 0.5),
    ('touch', ['touch'], {'touch__timeout_s': 2.0}, {'gains': {'finger1_a': (0.0, 0.0)}}, 2.0),
    ('grasp', ['grasp', 'extract'], {'grasp__timeout_s': 2.0}, {'gap_px': 500.0}, 2.0),
    ('extract', ['grasp', 'extract'], {'extract__timeout_s': 1.0,
                                       'extract__lift_rate_m_s': 0.001}, {}, 1.0),
]


@pytest.mark.parametrize(('phase', 'tasks', 'overrides', 'world_args', 'timeout'), TIMEOUTS,
                         ids=[t[0] for t in TIMEOUTS])
def test_every_phase_times_out_and_vents(world_kit, phase, tasks, overrides, world_args,
                                         timeout):
    sup = world_kit.make_supervisor(tasks=tasks, grasp__margin_fraction=0.3, **overrides)
    if 'grasp' in tasks:
        world = world_kit.grasp_world(hold_pa=0.0, **world_args)
    else:
        world = world_kit.touch_world(**world_args)
    entered = {}

    def hook(sup, world, obs):
        entered.setdefault(sup.phase, obs.now)

    commands = world_kit.run(sup, world, hook=hook)
    assert sup.phase is Phase.FAILED
    assert f'{phase} timed out after {timeout:.1f} s' in sup.reason
    failed_at = commands[-1]
    assert failed_at.vent and not failed_at.setpoints.any()
    # it fired within a frame of the deadline, counted from entering the phase
    ended = (world.frame - 1) * world_kit.FRAME_S
    started = entered[Phase(phase)] - world_kit.FRAME_S  # entered on the frame before
    assert timeout < ended - started <= timeout + 2 * world_kit.FRAME_S


def test_a_stalled_camera_fails_the_run(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'], vision_timeout_s=1.0)
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    for _ in range(3):
        world.apply(sup.step(world.observe()))
    last = (world.frame - 1) * world_kit.FRAME_S
    assert sup.tick(last + 0.9) is None  # still within the vision timeout
    command = sup.tick(last + 1.1)
    assert command.phase is Phase.FAILED and command.vent
    assert 'no complete frame for 1.' in command.reason
    assert f'last frame complete at stamp {world_kit.STAMP0_NS // 10**9}.' in command.reason


def _stalled(world_kit, hear, quiet_after: float = 1.1):
    """A touch run whose inputs are heard by ``hear(watch, now)`` each frame, then tick."""
    sup = world_kit.make_supervisor(tasks=['touch'], vision_timeout_s=1.0)
    sup.inputs.expect(['/snakes/finger1', '/snakes/block', '/contacts'])
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    for _ in range(3):
        obs = world.observe()
        for name in sup.inputs.expected:
            sup.inputs.heard(name, obs.now - 0.001)  # each frame's messages come just before
        world.apply(sup.step(obs))
    last = (world.frame - 1) * world_kit.FRAME_S
    hear(sup.inputs, last)
    command = sup.tick(last + quiet_after)
    assert command is not None and command.phase is Phase.FAILED and command.vent
    return command.reason


def test_a_stall_names_the_inputs_that_went_quiet(world_kit):
    # the tracker died: every snake and (so) the contacts stopped; the camera is not blamed
    reason = _stalled(world_kit, lambda watch, last: None)
    assert reason.startswith('touch: no /snakes/finger1 for 1.10 s, no /snakes/block for '
                             '1.10 s, no /contacts for 1.10 s (last frame complete at stamp ')
    assert 'camera' not in reason and 'vision_timeout_s 1.0' in reason

    def block_lost(watch, last):  # the tracker lost block without saying so
        for name in ('/snakes/finger1', '/contacts'):
            watch.heard(name, last + 0.5)
    reason = _stalled(world_kit, block_lost)
    assert reason.startswith('touch: no /snakes/block for 1.10 s (last frame complete')

    def block_oversize(watch, last):
        watch.heard('/snakes/finger1', last + 0.5)
        watch.heard('/contacts', last + 0.5)
        watch.refused('/snakes/block', last + 0.5, '10000 points, more than 2000')
    reason = _stalled(world_kit, block_oversize)
    assert 'no usable /snakes/block for 1.10 s (refused: 10000 points, more than 2000)' in reason


def test_a_stall_with_every_input_arriving_says_the_stamps_do_not_match(world_kit):
    def all_arrive(watch, last):
        for name in watch.expected:
            watch.heard(name, last + 0.5)
    reason = _stalled(world_kit, all_arrive)
    assert ('no complete frame for 1.10 s although /snakes/finger1, /snakes/block, /contacts '
            'arrive: their stamps do not match') in reason


def test_a_stall_before_any_frame_names_what_never_came(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'], vision_timeout_s=1.0)
    sup.inputs.expect(['/snakes/finger1', '/snakes/block'])
    sup.inputs.heard('/snakes/finger1', 0.5)
    sup.start(1.0, 0)
    reason = sup.tick(2.2).reason
    assert reason == ('touch: no /snakes/finger1 for 1.70 s, no /snakes/block since the '
                      'supervisor started (no frame complete since the start 1.20 s ago; '
                      'vision_timeout_s 1.0)')


def test_pressure_never_exceeds_the_maximum(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'], max_pressure_pa=8000.0,
                                    calibration__pulse_pa=5000.0, touch__timeout_s=2.0)
    commands = world_kit.run(sup, world_kit.touch_world())
    assert max(c.setpoints.max() for c in commands if c.setpoints is not None) == 8000.0
    assert sup.phase is Phase.FAILED and 'highest set-point 8000 Pa' in sup.reason


def test_the_set_point_never_runs_far_ahead_of_the_gauge(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'], max_lead_pa=2000.0,
                                    touch__ramp_pa_per_frame=1000.0)
    world = world_kit.touch_world(tau_s=0.5)
    sup.start(0.0, 0)
    while sup.running:
        obs = world.observe()
        command = sup.step(obs)
        world.apply(command)
        assert command.setpoints[0] <= obs.pressures['finger1_a'] + 2000.0 + 1e-6
    assert sup.phase is Phase.DONE


# ----------------------------------------------------------------- loss, fault, abort


EVENTS = ['lost', 'degraded-then-lost', 'driver-fault', 'abort']
PHASES = [('calibrate', TOUCH), ('touch', TOUCH), ('grasp', GRASP), ('extract', GRASP)]


@pytest.mark.parametrize('event', EVENTS)
@pytest.mark.parametrize(('phase', 'tasks'), PHASES, ids=[p for p, _ in PHASES])
def test_loss_fault_and_abort_in_every_phase_vent_and_end(world_kit, phase, tasks, event):
    sup = world_kit.make_supervisor(tasks=tasks, grasp__margin_fraction=0.3)
    world = world_kit.grasp_world(hold_pa=0.0) if 'grasp' in tasks else world_kit.touch_world()
    target = 'block' if 'touch' in tasks else 'bolt'
    frames_in_phase = {'n': 0}

    def hook(sup, world, obs):
        if sup.phase is not Phase(phase):
            return None
        frames_in_phase['n'] += 1
        n = frames_in_phase['n']
        if n < 3:
            return None
        statuses = dict(obs.statuses)
        if event == 'lost':
            statuses[target] = Health(ERROR, 'snake collapsed')
        elif event == 'degraded-then-lost':
            statuses[target] = Health(WARN if n < 6 else ERROR, 'low contrast')
        elif event == 'driver-fault':
            return dataclasses.replace(obs, driver_fault='driver: serial link lost')
        elif event == 'abort':
            world.apply(sup.abort(obs.now, obs.stamp_ns, 'abort requested'))
            return None
        return dataclasses.replace(obs, statuses=statuses)

    commands = world_kit.run(sup, world, hook=hook)
    end = commands[-1] if event != 'abort' else world.commands[-1]
    expected_phase = Phase.ABORTED if event == 'abort' else Phase.FAILED
    assert sup.phase is expected_phase
    assert end.phase is expected_phase and end.vent and not end.setpoints.any()
    assert end.z_m is None  # the arm is not moved when ending
    expected_reason = {'lost': f"snake '{target}' lost: snake collapsed",
                       'degraded-then-lost': f"snake '{target}' lost: low contrast",
                       'driver-fault': 'driver fault: driver: serial link lost',
                       'abort': 'abort requested'}[event]
    assert expected_reason in sup.reason
    if event != 'abort':
        assert sup.reason.startswith(phase)
    if event == 'degraded-then-lost':
        assert sup.degraded_frames == 3
    # after the end nothing more is commanded
    after = sup.step(world.observe())
    assert after.setpoints is None and after.z_m is None and not after.vent


def test_loss_between_frames_is_acted_on_by_tick(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    world.apply(sup.step(world.observe()))
    sup.update_health({'block': Health(ERROR, 'gone')}, None)
    command = sup.tick(0.05, 777)
    assert command.phase is Phase.FAILED and command.vent and command.stamp_ns == 777
    sup = world_kit.make_supervisor(tasks=['touch'])
    sup.start(0.0, 0)
    sup.update_health({}, 'driver: board over-pressure')
    assert 'driver fault' in sup.tick(0.05).reason


def test_degraded_frames_pause_the_ramp(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    for _ in range(5):
        world.apply(sup.step(world.observe()))
    before = sup.setpoints.copy()
    for hide, statuses in (((), {'finger1': Health(WARN), 'block': Health(OK)}),
                           (('block',), None)):
        command = sup.step(world.observe(statuses=statuses, hide=hide))
        assert np.array_equal(command.setpoints, before) and command.phase is Phase.TOUCH
    assert sup.degraded_frames == 2
    world_kit.run(sup, world, start=False)
    assert sup.phase is Phase.DONE


def test_degraded_frames_are_used_when_so_configured(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'], use_degraded_frames=True)
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    warn = {'finger1': Health(WARN), 'block': Health(OK)}
    pressures = []
    for _ in range(3):
        command = sup.step(world.observe(statuses=warn))
        world.apply(command)
        pressures.append(command.setpoints[0])
    assert pressures == sorted(pressures) and pressures[-1] > pressures[0]
    assert sup.degraded_frames == 0
    # a STALE status is still not trusted
    stale = sup.step(world.observe(statuses={'finger1': Health(3), 'block': Health(OK)}))
    assert stale.setpoints[0] == pressures[-1] and sup.degraded_frames == 1


def test_a_warn_on_an_object_the_phase_does_not_need_is_ignored(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    world = world_kit.touch_world()
    sup.start(0.0, 0)
    statuses = {'finger1': Health(OK), 'block': Health(OK), 'bolt': Health(ERROR)}
    for _ in range(3):
        world.apply(sup.step(world.observe(statuses=statuses)))
    assert sup.phase is Phase.TOUCH and sup.degraded_frames == 0


# ----------------------------------------------------------------- start and abort


def test_start_is_refused_while_running_or_when_unsafe(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    assert sup.start(0.0)[0]
    ok, message, command = sup.start(0.1)
    assert not ok and 'already running (touch)' in message and command.phase is Phase.TOUCH
    sup = world_kit.make_supervisor(tasks=['touch'])
    sup.update_health({}, 'driver: link lost')
    ok, message, _ = sup.start(0.0)
    assert not ok and 'driver fault' in message and sup.phase is Phase.IDLE
    sup = world_kit.make_supervisor(tasks=['touch'])
    sup.update_health({'block': Health(ERROR)}, None)
    ok, message, _ = sup.start(0.0)
    assert not ok and 'block' in message
    sup = world_kit.make_supervisor(tasks=['touch'])
    sup.config = dataclasses.replace(sup.config, tasks=('extract',))
    ok, message, command = sup.start(0.0)
    assert not ok and 'invalid configuration' in message and command.setpoints is None


def test_abort_when_idle_or_done_vents_too(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    command = sup.abort(0.0, 9)
    assert command.phase is Phase.ABORTED and command.vent and not command.setpoints.any()
    assert [t.phase for t in command.transitions] == [Phase.ABORTED]
    world = world_kit.touch_world()
    world_kit.run(sup, world)
    assert sup.phase is Phase.DONE
    command = sup.abort(99.0, 10)
    assert command.phase is Phase.ABORTED and command.vent and not command.setpoints.any()


def test_idle_commands_nothing(world_kit):
    sup = world_kit.make_supervisor(tasks=['touch'])
    world = world_kit.touch_world()
    command = sup.step(world.observe())
    assert command.phase is Phase.IDLE and command.setpoints is None and command.z_m is None
    assert sup.tick(5.0) is None


def test_status_snapshot_describes_the_run(world_kit):
    sup = world_kit.make_supervisor(tasks=GRASP, grasp__margin_fraction=0.3)
    world_kit.run(sup, world_kit.grasp_world(hold_pa=0.0))
    snap = sup.snapshot()
    assert snap['phase'] == 'done' and snap['progress'] == '1.000' and snap['attempt'] == '1'
    assert 'finger1→bolt: finger1_a (calibrated)' in snap['chambers']
    assert snap['z_m'] == '0.0300'
    assert set(snap) >= {'phase', 'stage', 'progress', 'attempt', 'reason', 'tasks'}
