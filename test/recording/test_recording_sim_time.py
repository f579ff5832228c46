"""The recorder's pure parts: sim-time stamping of received bytes and the lockstep start gate."""

from __future__ import annotations

import struct

from rob1a_recording.sim_time_inbox import SimTimeInbox
from rob1a_recording.start_gate import SETTLE_TIME, start_blockers

CLOCK = 0


def clock(sec: int, nsec: int = 0) -> bytes:
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nsec)  # CDR little-endian Clock


class Bag:
    def __init__(self) -> None:
        self.rows: list[tuple[int, int, bytes]] = []

    def write_grouped(self, log_time_ns, groups) -> None:
        self.rows += [(log_time_ns, channel, data) for channel, items in groups for data in items]


def test_messages_take_the_clock_they_arrived_under_and_early_ones_the_first_clock():
    bag = Bag()
    inbox = SimTimeInbox(bag.write_grouped)
    odom = inbox.sink(1)
    odom(b"latched")                     # before any clock: waits for the first one
    inbox.on_clock(clock(2), CLOCK)
    odom(b"a")
    inbox.on_clock(clock(2, 50_000_000), CLOCK)
    odom(b"b")
    inbox.release_current()
    # Each topic in the order received; topics among themselves at one log time in any order.
    assert sorted(bag.rows, key=lambda row: (row[0], row[1])) == [(2_000_000_000, CLOCK, clock(2)),
                                                                  (2_000_000_000, 1, b"latched"),
                                                                  (2_000_000_000, 1, b"a"),
                                                                  (2_050_000_000, CLOCK, clock(2, 50_000_000)),
                                                                  (2_050_000_000, 1, b"b")]


def test_without_a_clock_nothing_is_written_until_the_caller_gives_up_then_at_time_0():
    bag = Bag()
    inbox = SimTimeInbox(bag.write_grouped)
    inbox.sink(3)(b"early")
    inbox.release_current()
    assert bag.rows == [] and inbox.held_channels() == {3}
    assert inbox.held_for(10.0) == 0.0 and abs(inbox.held_for(10.6) - 0.6) < 1e-9
    inbox.give_up_waiting()
    inbox.sink(3)(b"later")
    inbox.release_current()
    assert bag.rows == [(0, 3, b"early"), (0, 3, b"later")] and inbox.held_channels() == set()


def test_wall_time_inbox_needs_no_clock():
    bag = Bag()
    inbox = SimTimeInbox(bag.write_grouped, sim_time=False)
    inbox.sink(1)(b"x")
    inbox.release_current()
    assert bag.rows == [(0, 1, b"x")]


def test_start_gate_waits_for_every_announced_topic_its_first_message_and_the_settle_time():
    facts = dict(announced=["/odom", "/clock"], subscribed={"/odom": 1, "/clock": 1},
                 recorded={"/odom": 1}, held={"/clock"}, settled_for=SETTLE_TIME)
    assert start_blockers(**facts) == []
    assert start_blockers(**{**facts, "subscribed": {"/odom": 1}})              # /clock not subscribed
    assert start_blockers(**{**facts, "subscribed": {"/odom": 1, "/clock": 0}})  # not matched yet
    assert start_blockers(**{**facts, "held": set()})                          # no /clock message yet
    assert start_blockers(**{**facts, "settled_for": SETTLE_TIME / 2})
    assert start_blockers(**{**facts, "nodes_waiting": "node /control not discovered"})


def test_start_gate_says_what_it_waits_for_and_not_for_a_publisher_that_has_gone():
    facts = dict(announced=["/odom", "/clock"], subscribed={"/odom": 1, "/clock": 1, "/old": 0},
                 recorded={"/odom": 1}, held={"/clock"}, settled_for=SETTLE_TIME)
    # /old was subscribed while a killed node's publisher was still in the graph; it has gone.
    assert start_blockers(**facts, published={"/odom", "/clock"}) == []
    assert start_blockers(**facts, published={"/odom", "/clock", "/old"}) == ["/old not matched"]
    assert start_blockers(**{**facts, "subscribed": {"/odom": 0}, "recorded": {}}, published=set(),
                          nodes_waiting="node /lite_control not discovered") == [
        "/clock not subscribed", "/odom not matched", "no /odom message yet", "node /lite_control not discovered"]
    # An announced topic always waits for its match and its first message.
    assert start_blockers(**{**facts, "subscribed": {"/odom": 0, "/clock": 1}, "recorded": {}},
                          published=set()) == ["/odom not matched", "no /odom message yet"]
