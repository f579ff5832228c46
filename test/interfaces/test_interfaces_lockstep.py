"""The lockstep protocol's pure core: manifest and ack texts, the tick barrier and the
three roles (server, relay, participant), without rclpy."""

from __future__ import annotations

import pytest

from rob1a_interfaces.lockstep import (
    LockstepParticipant,
    LockstepRelay,
    LockstepServer,
    ProtocolError,
    RunIdentity,
    TickBarrier,
    TickEvent,
    format_ack,
    format_manifest,
    new_run_id,
    parse_ack,
    parse_manifest,
)

SIM, FILTERS = "/lockstep/tick", "/filters/tick"
FRONT, HEADING, TICKS, ODOM = "/filtered/sonar/front", "/filtered/heading", "/wheel_ticks", "/odom"
RAW_FRONT = "/sonar/front"
T = 50_000_000


def test_manifest_and_ack_texts_round_trip():
    text = format_manifest("r1", 12, [FRONT, HEADING])
    assert text == "r1 12 /filtered/sonar/front /filtered/heading"
    manifest = parse_manifest(text)
    assert (manifest.run, manifest.index, manifest.topics) == ("r1", 12, (FRONT, HEADING))
    assert parse_manifest("r1 7").topics == ()
    assert parse_manifest(" r1\t3\t/a  /b ").topics == ("/a", "/b")       # any whitespace
    assert parse_ack(format_ack("r1", "control", 41)) == ("r1", "control", 41)
    assert len(new_run_id()) == 8 and new_run_id() != new_run_id()


def test_a_run_id_is_never_read_as_a_number_on_a_command_line():
    # "30066400" given as -p run_id:=30066400 to a node in its own process is a number, and
    # refused: one run id in about 40 (all decimal digits) made `rob1a run --processes` fail.
    import yaml

    for _ in range(3000):
        run_id = new_run_id()
        assert isinstance(yaml.safe_load(run_id), str), run_id


@pytest.mark.parametrize("text, message", [
    ("", "must be '<run> <index> <topic> ...'"),
    ("r1", "must be '<run> <index> <topic> ...'"),
    ("r1 x /a", "must give the tick index after the run, got 'x'"),
])
def test_malformed_manifests_are_refused(text, message):
    with pytest.raises(ProtocolError, match=message):
        parse_manifest(text)


@pytest.mark.parametrize("text", ["control", "r1 control", "r1 control x", "a b c d"])
def test_malformed_acks_are_refused(text):
    with pytest.raises(ProtocolError):
        parse_ack(text)


def test_names_in_texts_must_be_one_word():
    with pytest.raises(ProtocolError, match="participant name must be one word"):
        format_ack("r1", "two words", 0)
    with pytest.raises(ProtocolError, match="run id must be one word"):
        RunIdentity("a b")


def test_a_node_without_a_run_joins_the_first_run_it_hears_and_refuses_others():
    run = RunIdentity()
    assert run.accepts("aaaa") and run.run_id == "aaaa"
    assert not run.accepts("bbbb") and run.foreign == ["bbbb"]
    assert RunIdentity("cccc").accepts("cccc") and not RunIdentity("cccc").accepts("aaaa")


def test_the_server_steps_once_every_participant_acked_and_their_commands_arrived():
    server = LockstepServer(run_id="r1", participants=["control"], start_participants=["recorder"])
    assert server.manifest(0, " /sonar/front") == "r1 0 /sonar/front"
    assert not server.acked(0)
    assert server.take_ack(0, "r1 control 1") is None
    assert not server.acked(0)                                   # tick 0 also waits for the recorder
    assert server.waiting_for(0) == ["recorder"]
    assert server.take_ack(0, "r1 recorder 0") is None
    assert not server.acked(0)                                   # the announced command has not arrived
    server.take_command()
    assert server.acked(0)
    assert not server.acked(T)                                   # tick 1: nobody answered yet
    assert server.take_ack(T, "r1 control 1") is None
    assert server.acked(T)                                       # the recorder is waited for at tick 0 only


@pytest.mark.parametrize("text, reason", [
    ("r2 control 1", "ignored acks of another run ('r2', from 'control'): this run is 'r1'"),
    ("r1 bob 1", "ignored acks from unknown participant 'bob' (expected: control)"),
    ("r1 control", "ignored a malformed lockstep ack"),
])
def test_the_server_refuses_acks_that_are_not_its_runs_with_a_reason(text, reason):
    server = LockstepServer(run_id="r1", participants=["control"])
    assert server.take_ack(0, text).startswith(reason)
    assert not server.acked(0)


def test_the_server_resends_an_unanswered_tick_after_its_wait():
    server = LockstepServer(run_id="r1", participants=["control"], resend_after=0.25)
    server.sent(10.0)
    assert not server.resend_due(10.2) and server.resend_due(10.25)


def test_the_relay_releases_a_tick_once_its_inputs_are_filtered_and_answers_a_resent_tick():
    relay: LockstepRelay[str] = LockstepRelay(source=SIM, inputs=[RAW_FRONT, "/heading"])
    assert relay.is_new(RAW_FRONT, T) and not relay.is_new(RAW_FRONT, T)   # each input once
    assert relay.hold(RAW_FRONT, T, FRONT, "front@1") is False             # its tick not announced yet
    assert relay.take_tick(T, "r1 1 /sonar/front /odom") is TickEvent.NEW
    release = relay.pop_release()
    assert release is not None and release.stamp_ns == T
    assert release.outputs == [(FRONT, "front@1")] and release.manifest == "r1 1 /filtered/sonar/front"
    assert relay.pop_release() is None
    assert relay.take_tick(T, "r1 1 /sonar/front /odom") is TickEvent.REPEATED
    assert relay.hold(RAW_FRONT, T, FRONT, "late") is None                 # its tick is over: publish now
    assert relay.take_tick(2 * T, "r2 2 /sonar/front") is TickEvent.FOREIGN
    assert relay.take_tick(2 * T, "garbage") is TickEvent.MALFORMED


def test_the_relay_bounds_what_it_holds_when_no_tick_comes():
    relay: LockstepRelay[str] = LockstepRelay(source=SIM, inputs=[RAW_FRONT], max_pending=3)
    for k in range(1, 6):
        relay.hold(RAW_FRONT, k * T, FRONT, str(k))
    assert relay.overflows == 2


def test_the_participant_acks_complete_ticks_and_commands_every_period():
    part = LockstepParticipant(participant="control", sources=[SIM, FILTERS], inputs=[FRONT, TICKS],
                               period_ns=2 * T)
    assert part.take_tick(SIM, 0, "r1 0 /wheel_ticks /odom") is TickEvent.NEW
    assert part.take_tick(FILTERS, 0, "r1 0 /filtered/sonar/front") is TickEvent.NEW
    assert part.pop_complete() is None
    part.take_input(TICKS, 0)
    assert part.take_input(FRONT, 0) is True
    assert part.pop_complete() == 0 and part.due(0)
    part.command_sent()
    assert part.ack_text(0) == "r1 control 1" and part.last_ack == (0, "r1 control 1")
    assert part.take_tick(SIM, 0, "r1 0 /wheel_ticks") is TickEvent.REPEATED   # re-sent: answer again
    assert not part.due(T) and part.due(2 * T) and not part.due(3 * T)          # one iteration a period
    assert part.take_tick(SIM, T, "other 1") is TickEvent.FOREIGN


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
