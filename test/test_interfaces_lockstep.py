"""The lockstep protocol's pure core: manifest and ack texts, and the tick barrier."""

from __future__ import annotations

import pytest

from rob1a_interfaces.lockstep import (
    ProtocolError,
    TickBarrier,
    format_ack,
    format_manifest,
    parse_ack,
    parse_manifest,
)

SIM, FILTERS = "/lockstep/tick", "/filters/tick"
FRONT, HEADING, TICKS, ODOM = "/filtered/sonar/front", "/filtered/heading", "/wheel_ticks", "/odom"


def test_manifest_and_ack_texts_round_trip():
    text = format_manifest(12, [FRONT, HEADING])
    assert text == "12 /filtered/sonar/front /filtered/heading"
    manifest = parse_manifest(text)
    assert (manifest.index, manifest.topics) == (12, (FRONT, HEADING))
    assert parse_manifest("7").topics == ()
    assert parse_manifest(" 3\t/a  /b ").topics == ("/a", "/b")       # any whitespace
    assert parse_ack(format_ack("control", 41)) == ("control", 41)


@pytest.mark.parametrize("text, message", [
    ("", "empty tick manifest"),
    ("x /a", "must start with the tick index, got 'x'"),
])
def test_malformed_manifests_are_refused(text, message):
    with pytest.raises(ProtocolError, match=message):
        parse_manifest(text)


@pytest.mark.parametrize("text", ["control", "control x", "a b c"])
def test_malformed_acks_are_refused(text):
    with pytest.raises(ProtocolError):
        parse_ack(text)


def test_a_tick_completes_once_every_source_and_every_announced_input_arrived():
    barrier = TickBarrier(sources=[SIM, FILTERS], inputs=[FRONT, HEADING, TICKS])
    t = 50_000_000
    # Data before its ticks: nothing can complete yet, and the barrier says so.
    assert barrier.add_message(TICKS, t) is False
    assert barrier.add_tick(SIM, t, [TICKS, ODOM]) is False      # one source of two
    assert barrier.pop_complete() is None
    assert barrier.add_tick(FILTERS, t, [FRONT, HEADING]) is True
    assert barrier.pop_complete() is None                        # FRONT and HEADING missing
    assert barrier.add_message(FRONT, t) is True                 # announced: worth a look
    assert barrier.pop_complete() is None
    assert barrier.add_message(HEADING, t) is True
    assert barrier.pop_complete() == t
    assert barrier.pop_complete() is None                        # each tick once
    assert barrier.last_completed == t
    # A re-sent tick and late data of a completed tick are stale and ignored.
    assert barrier.is_stale(t) and not barrier.is_stale(t + 1)
    assert barrier.add_tick(SIM, t, [TICKS]) is False
    assert barrier.add_message(FRONT, t) is False
    assert barrier.pop_complete() is None


def test_topics_that_are_not_inputs_are_not_waited_for():
    barrier = TickBarrier(sources=[SIM], inputs=[TICKS])
    assert barrier.add_tick(SIM, 0, [TICKS, ODOM, "/ground_truth"]) is True
    assert barrier.add_message(ODOM, 0) is False                 # not an input: not recorded
    assert barrier.pop_complete() is None
    barrier.add_message(TICKS, 0)
    assert barrier.pop_complete() == 0


def test_the_oldest_complete_tick_comes_first_and_older_state_is_dropped():
    barrier = TickBarrier(sources=[SIM], inputs=[TICKS])
    for k in range(3):
        barrier.add_tick(SIM, k, [TICKS])
    barrier.add_message(TICKS, 2)
    barrier.add_message(TICKS, 1)
    assert barrier.pop_complete() == 1          # tick 0 never got its data: skipped, dropped
    assert barrier.pop_complete() == 2
    assert barrier.pop_complete() is None
    assert barrier.add_message(TICKS, 0) is False and barrier.is_stale(0)


def test_a_barrier_needs_a_source():
    with pytest.raises(ValueError, match="at least one tick source"):
        TickBarrier(sources=[], inputs=[TICKS])
