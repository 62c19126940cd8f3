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
