"""The pure parts of bag_play and bag_record: timing, restamping, remapping, QoS choice."""

from __future__ import annotations

import pytest
from rosbags.interfaces import QosDurability, QosHistory, QosReliability

from grasp_bags.message_types import UnknownMessageTypeError, message_class
from grasp_bags.playback import ClockTicks, PlaybackClock, PlaybackError, parse_remaps
from grasp_bags.qos import default_qos, describe, publisher_qos, subscription_qos
from grasp_runtime.cli_args import split_ros_args

IMAGE, STATE = 'sensor_msgs/msg/Image', 'sensor_msgs/msg/JointState'
S = 10**9


def profile(reliability=QosReliability.RELIABLE, durability=QosDurability.VOLATILE, depth=10,
            history=QosHistory.KEEP_LAST):
    return default_qos(STATE)._replace(reliability=reliability, durability=durability,
                                       depth=depth, history=history)


def test_messages_go_out_at_their_bag_time_divided_by_the_rate():
    clock = PlaybackClock(rate=2.0)
    bag = [100 * S, 100 * S + S // 2, 101 * S, 103 * S]
    assert all(clock.plays(t) for t in bag)
    due = [clock.due(t, wall_now_ns=5_000 + i, wall_epoch_ns=0) for i, t in enumerate(bag)]
    assert due == [5_000, 5_000 + S // 4, 5_000 + S // 2, 5_000 + 3 * S // 2]


def test_start_offset_skips_the_beginning_and_the_rest_starts_at_once():
    clock = PlaybackClock(rate=1.0, start_offset_ns=2 * S)
    bag = [10 * S, 11 * S, 12 * S, 12 * S + 1, 15 * S]
    played = [t for t in bag if clock.plays(t)]
    assert played == [12 * S, 12 * S + 1, 15 * S]
    assert [clock.due(t, 7, 0) for t in played] == [7, 8, 7 + 3 * S]


def test_restamping_keeps_equal_stamps_equal_and_scales_differences():
    clock = PlaybackClock(rate=4.0)
    clock.due(50 * S, wall_now_ns=0, wall_epoch_ns=1_700_000_000 * S)
    image, info, later, earlier = 20 * S, 20 * S, 22 * S, 19 * S
    assert clock.restamp(image) == 1_700_000_000 * S
    assert clock.restamp(info) == clock.restamp(image)
    assert clock.restamp(later) - clock.restamp(image) == S // 2
    assert clock.restamp(earlier) == 1_700_000_000 * S - S // 4


def test_the_replays_clock_is_the_bag_time_reached_scaled_by_the_rate():
    clock = PlaybackClock(rate=2.0, start_offset_ns=S)
    assert clock.bag_time(123) is None  # nothing played yet: no time to serve
    played = [t for t in (100 * S, 101 * S, 101 * S + S // 2) if clock.plays(t)]
    wall_start = 7 * S
    due = [clock.due(t, wall_now_ns=wall_start, wall_epoch_ns=0) for t in played]
    assert clock.bag_time(wall_start) == 101 * S  # the first message after the offset
    assert clock.bag_time(wall_start + S) == 103 * S  # twice as fast as the wall clock
    # each message goes out when the clock reaches its log time
    assert [clock.bag_time(d) for d in due] == played


def test_clock_ticks_come_at_their_rate_from_the_start_of_a_pass_and_skip_missed_ones():
    ticks = ClockTicks(hz=40.0)
    assert not ticks.due(0)  # not started
    ticks.start(1_000)
    period = S // 40
    assert ticks.due(1_000) and not ticks.due(1_000 + period - 1)
    assert ticks.due(1_000 + period)
    assert ticks.due(1_000 + 10 * period + 5)  # busy for a while: one tick, not nine
    assert not ticks.due(1_000 + 10 * period + 6)
    assert ticks.next_ns == 1_000 + 11 * period
    for bad in (0.0, -1.0, float('nan'), float('inf')):
        with pytest.raises(PlaybackError, match='clock rate'):
            ClockTicks(hz=bad)


@pytest.mark.parametrize('rate', [0.0, -1.0, float('nan'), float('inf')])
def test_bad_rates_and_offsets_are_refused(rate):
    with pytest.raises(PlaybackError, match='rate'):
        PlaybackClock(rate=rate)
    with pytest.raises(PlaybackError, match='offset'):
        PlaybackClock(start_offset_ns=-1)


def test_remaps_are_parsed_with_leading_slashes():
    assert parse_remaps(['camera/image_raw:=/replay/image', '/a:=b']) == {
        '/camera/image_raw': '/replay/image', '/a': '/b'}
    assert parse_remaps(None) == {}
    for bad in ['no_separator', ':=/x', '/x:=', '/x=/y']:
        with pytest.raises(PlaybackError, match='old:=new'):
            parse_remaps([bad])


def test_recording_matches_every_publisher():
    assert subscription_qos([], IMAGE).reliability == QosReliability.RELIABLE
    assert subscription_qos([], IMAGE).depth == 10
    sensor = profile(QosReliability.BEST_EFFORT, depth=1)
    mixed = subscription_qos([profile(), sensor], STATE)
    assert mixed.reliability == QosReliability.BEST_EFFORT  # a reliable one would not match
    assert mixed.durability == QosDurability.VOLATILE
    latched = profile(durability=QosDurability.TRANSIENT_LOCAL, depth=1)
    assert subscription_qos([latched], STATE).durability == QosDurability.TRANSIENT_LOCAL
    assert subscription_qos([latched, profile()], STATE).durability == QosDurability.VOLATILE
    assert subscription_qos([profile(depth=50)], STATE).depth == 50
    keep_all = subscription_qos([profile(history=QosHistory.KEEP_ALL, depth=0)], STATE)
    assert keep_all.history == QosHistory.KEEP_LAST and keep_all.depth == 10


def test_playing_offers_what_was_recorded():
    image = publisher_qos([], IMAGE)
    assert (image.reliability, image.durability, image.depth) == \
        (QosReliability.RELIABLE, QosDurability.VOLATILE, 5)
    assert publisher_qos([], STATE).depth == 10
    recorded = publisher_qos([profile(QosReliability.BEST_EFFORT, depth=3)], STATE)
    assert (recorded.reliability, recorded.depth) == (QosReliability.BEST_EFFORT, 3)
    two = publisher_qos([profile(), profile(QosReliability.BEST_EFFORT, depth=7)], STATE)
    assert (two.reliability, two.depth) == (QosReliability.BEST_EFFORT, 10)  # the largest
    latched = publisher_qos([profile(durability=QosDurability.TRANSIENT_LOCAL, depth=1)], STATE)
    assert (latched.durability, latched.depth) == (QosDurability.TRANSIENT_LOCAL, 1)
    forced = publisher_qos([profile(QosReliability.BEST_EFFORT)], STATE, 'reliable')
    assert forced.reliability == QosReliability.RELIABLE
    assert publisher_qos([], STATE, 'best_effort').reliability == QosReliability.BEST_EFFORT
    with pytest.raises(ValueError, match='recorded'):
        publisher_qos([], STATE, 'sometimes')
    assert describe(latched) == 'reliable, transient_local, depth 1'


def test_message_classes_by_name():
    from sensor_msgs.msg import Image

    assert message_class('sensor_msgs/msg/Image') is Image
    assert message_class('sensor_msgs/Image') is Image
    for bad, reason in [('no_such_msgs/msg/Thing', 'not installed'),
                        ('sensor_msgs/msg/NoSuchThing', 'no message NoSuchThing'),
                        ('not a type', 'not a message type'),
                        ('os/path/join', 'not a message type')]:
        with pytest.raises(UnknownMessageTypeError, match=reason):
            message_class(bad)


def test_own_arguments_stay_apart_from_ros_arguments():
    own, ros = split_ros_args(['bag_play', 'bag', '--remap', 'a:=b', '--ros-args', '-r',
                               '__node:=player', '-p', 'use_sim_time:=true', '--', '--loop'])
    assert own == ['bag', '--remap', 'a:=b', '--loop']
    assert ros == ['bag_play', '--ros-args', '-r', '__node:=player', '-p',
                   'use_sim_time:=true', '--']
    assert split_ros_args(['bag_record', '/x', '-o', 'out']) == (['/x', '-o', 'out'],
                                                                ['bag_record'])
