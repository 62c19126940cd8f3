"""Frames are assembled by stamp from per-object snakes and the contacts message."""

from __future__ import annotations

import numpy as np

from grasp_common.contact_pairs import pair_key
from grasp_supervisor.frames import FrameAssembler
from grasp_supervisor.observation import Contact, parse_pair

POLY = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
PAIRS = [('finger1', 'block')]


def contacts(d=3.0):
    return {pair_key('finger1', 'block'): Contact(d, -1.0)}


def test_a_frame_completes_with_every_snake_and_the_contacts_of_its_stamp():
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    assert asm.add_snake('finger1', 100, POLY) == []
    assert asm.add_snake('block', 100, POLY) == []
    (frame,) = asm.add_contacts(100, contacts())
    assert frame.stamp_ns == 100
    assert set(frame.snakes) == {'finger1', 'block'}
    assert frame.contacts[pair_key('block', 'finger1')].distance_px == 3.0


def test_contacts_first_then_snakes_also_completes():
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    assert asm.add_contacts(100, contacts()) == []
    assert asm.add_snake('block', 100, POLY) == []
    assert [f.stamp_ns for f in asm.add_snake('finger1', 100, POLY)] == [100]


def test_without_contacts_a_frame_is_released_when_the_next_frame_starts():
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    asm.add_snake('finger1', 100, POLY)
    asm.add_snake('block', 100, POLY)
    (frame,) = asm.add_snake('finger1', 200, POLY)
    assert frame.stamp_ns == 100 and frame.contacts is None
    # late contacts of the released frame are ignored, the next frame still completes
    assert asm.add_contacts(100, contacts()) == []
    asm.add_snake('block', 200, POLY)
    assert [f.stamp_ns for f in asm.add_contacts(200, contacts())] == [200]


def test_an_incomplete_older_frame_is_dropped_when_a_newer_one_completes():
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    asm.add_snake('finger1', 100, POLY)  # block of frame 100 never comes (lost)
    asm.add_snake('finger1', 200, POLY)
    asm.add_snake('block', 200, POLY)
    assert [f.stamp_ns for f in asm.add_contacts(200, contacts())] == [200]
    assert asm.dropped == 1
    assert asm.add_snake('block', 100, POLY) == []  # too late


def test_unrequired_objects_are_ignored_and_pending_frames_are_bounded():
    asm = FrameAssembler(['finger1'], [], max_pending=3)
    assert asm.add_snake('bolt', 50, POLY) == []
    assert [f.stamp_ns for f in asm.add_snake('finger1', 50, POLY)] == [50]
    asm = FrameAssembler(['finger1', 'block'], PAIRS, max_pending=3)
    for stamp in range(10, 80, 10):
        asm.add_contacts(stamp, contacts())
    assert asm.dropped == 4


def test_pair_names_in_either_order():
    assert parse_pair('finger1|bolt') == parse_pair('bolt|finger1') == pair_key('bolt', 'finger1')
    assert parse_pair('finger1') is None
    assert parse_pair('a|a') is None
    assert parse_pair('a|b|c') is None


def test_messages_that_do_not_advance_the_stamp_are_counted_as_stale():
    asm = FrameAssembler(['finger1'], [])
    assert len(asm.add_snake('finger1', 0, POLY)) == 1
    for _ in range(3):
        assert asm.add_snake('finger1', 0, POLY) == []
    assert asm.stale == 3


def test_a_late_message_older_than_every_pending_frame_is_dropped_not_fatal():
    import numpy as np

    from grasp_supervisor.frames import FrameAssembler

    assembler = FrameAssembler(['a', 'b'], [('a', 'b')], max_pending=2)
    square = np.array([[0, 0], [0, 1], [1, 1], [1, 0]], float)
    assembler.add_snake('a', 10, square)
    assembler.add_snake('a', 11, square)  # two frames wait for b and the contacts
    assert assembler.add_snake('b', 5, square) == []  # older than both: dropped
    assert assembler.add_contacts(4, {}) == []
    assert assembler.dropped == 2


# ---- late is not stale; stale means stamps that do not advance (issue 15, B1)

FRAME_NS = 33_333_333


def test_contacts_after_the_next_frames_first_snake_are_late_not_stale():
    """The launch's order: the tracker's next frame overtakes the contact monitor."""
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    released = []
    for k in range(1, 40):
        stamp = k * FRAME_NS
        released += asm.add_snake('finger1', stamp, POLY)  # releases frame k-1, contacts-less
        released += asm.add_snake('block', stamp, POLY)
        released += asm.add_contacts(stamp - FRAME_NS, contacts())  # frame k-1's, late
    assert asm.stale == 0 and asm.stuck() == []
    assert asm.late == 38  # every contacts message but the first (frame 0 never existed)
    assert [f.stamp_ns for f in released] == [k * FRAME_NS for k in range(1, 39)]


def test_a_late_message_of_a_frame_still_assembling_completes_it():
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    assert asm.add_snake('finger1', 100, POLY) == []
    assert asm.add_snake('finger1', 200, POLY) == []  # frame 100 still lacks block
    assert asm.add_contacts(100, contacts()) == []
    (frame,) = asm.add_snake('block', 100, POLY)  # late, but its frame is still assembling
    assert frame.stamp_ns == 100 and frame.contacts is not None
    assert asm.stale == 0 and asm.late == 0


def _interleaved(streams: dict[str, list[int]], rng: np.random.Generator) -> list[tuple[str, int]]:
    """One arrival order of several sources, each in its own order (as DDS delivers them)."""
    queues = {source: list(stamps) for source, stamps in streams.items()}
    order = []
    while any(queues.values()):
        source = rng.choice(sorted(s for s, q in queues.items() if q))
        order.append((source, queues[source].pop(0)))
    return order


def test_no_interleaving_of_advancing_sources_counts_as_stale():
    stamps = [k * FRAME_NS for k in range(1, 101)]
    for seed in range(20):
        asm = FrameAssembler(['finger1', 'block'], PAIRS)
        order = _interleaved({'finger1': stamps, 'block': stamps, '/contacts': stamps},
                             np.random.default_rng(seed))
        released = []
        for source, stamp in order:
            if source == '/contacts':
                released += asm.add_contacts(stamp, contacts())
            else:
                released += asm.add_snake(source, stamp, POLY)
        assert asm.stale == 0 and asm.stuck() == [], seed
        stamps_out = [f.stamp_ns for f in released]
        assert stamps_out == sorted(set(stamps_out)), seed  # each frame once, in order
        assert len(released) + asm.dropped >= 90, seed  # nearly every frame is decided


def test_a_truly_stuck_stamp_is_still_reported():
    asm = FrameAssembler(['finger1', 'block'], PAIRS)
    asm.add_snake('finger1', 500, POLY)
    asm.add_snake('block', 500, POLY)
    assert len(asm.add_contacts(500, contacts())) == 1
    for _ in range(5):  # every source repeats the image's stamp: nothing new ever
        assert asm.add_snake('finger1', 500, POLY) == []
        assert asm.add_snake('block', 500, POLY) == []
        assert asm.add_contacts(500, contacts()) == []
    assert asm.stuck() == ['/contacts', 'block', 'finger1']
    assert asm.stale == 5 and asm.stale_run('block') == 5 and asm.newest_stamp('block') == 500


def test_one_stuck_source_is_reported_although_the_others_advance():
    asm = FrameAssembler(['finger1', 'block'], [])
    for k in range(1, 9):
        asm.add_snake('finger1', k * FRAME_NS, POLY)
        asm.add_snake('block', FRAME_NS, POLY)  # a publisher with a constant stamp
    assert asm.stuck() == ['block'] and asm.stale_run('block') == 7
    assert asm.stale_run('finger1') == 0
    asm.add_snake('block', 9 * FRAME_NS, POLY)  # advancing again ends the run
    assert asm.stuck() == [] and asm.stale == 0


def test_a_clock_that_jumps_back_is_stale_until_it_passes_the_newest_again():
    asm = FrameAssembler(['finger1'], [])
    assert len(asm.add_snake('finger1', 10 * FRAME_NS, POLY)) == 1
    for k in range(1, 7):  # a bag replayed from its start: stamps rise again, from below
        assert asm.add_snake('finger1', k * FRAME_NS, POLY) == []
    assert asm.stuck() == ['finger1'] and asm.stale_run('finger1') == 6
