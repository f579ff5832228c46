"""Speed layer ``zmq_read_ahead``: the official client's reads answered in the program's
process (rob1a_vrep.req_wire) give the program the very values the server gives, at the
same sim times (a loop that never sleeps too), with a fraction of the round trips."""

from __future__ import annotations

import os
from pathlib import Path

import cbor2
import pytest

from rob1a_vrep import ObjectModel, RemoteApiHandler
from test_vrep_programs import run_program

PROBE = Path(__file__).resolve().parents[1] / "vrep_programs" / "zmq_read_ahead_probe.py"


class CountingHandler(RemoteApiHandler):
    """The run's handler, noting each official-client function it is asked."""

    def __init__(self, model: ObjectModel) -> None:
        super().__init__(model)
        self.asked: list[str] = []

    def handle(self, raw: bytes) -> bytes:
        request = cbor2.loads(raw)
        if isinstance(request, dict) and isinstance(request.get("func"), str):
            self.asked.append(request["func"])
        return super().handle(raw)


def serve(out: Path, without: str, *args: str) -> tuple[str, CountingHandler, float]:
    """The probe launched as ``rob1a run`` launches a program (the official client over
    ``rob1a://``, sim time), with ``ROB1A_WITHOUT=without``: (what it wrote to ``out``, the
    handler, the sim time at its end)."""
    handlers: list[CountingHandler] = []

    def make_handler(model: ObjectModel) -> CountingHandler:
        handlers.append(CountingHandler(model))
        return handlers[-1]

    proc, link, _ = run_program(PROBE, seed=3, time_limit=120.0, over_stream=True, args=(str(out), *args),
                                env=dict(os.environ, ROB1A_WITHOUT=without), make_handler=make_handler)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out.read_text(), handlers[0], link.readings().time


def test_reads_answered_in_the_programs_process_are_the_servers_at_the_same_sim_times(tmp_path):
    ahead, fast, fast_time = serve(tmp_path / "ahead.txt", "")
    served, slow, slow_time = serve(tmp_path / "served.txt", "zmq_read_ahead")
    lines = ahead.splitlines()
    assert len(lines) == 30 * 19 + 450
    assert ahead == served                     # every value, in order
    assert fast_time == pytest.approx(slow_time) and fast_time > 30 * 0.05 + 2 * 0.05
    # The loop without sleep moved time through the poll budget (its readings change), as
    # served by the server: the same lines, so at the same calls.
    assert len(set(lines[30 * 19:])) > 1
    reads = ("sim.readProximitySensor", "sim.getObjectPosition", "sim.getObjectOrientation")
    asked_slow = sum(f in reads for f in slow.asked)
    assert asked_slow == 30 * 19 + 450 * 2    # without the layer each read is a round trip
    # With it: the first tick's 18 different reads, then none while the loop sleeps; in the
    # loop without sleep, once the server's budget may be complete (199 calls), every call
    # goes to the server until the next sleep.
    assert sum(f in reads for f in fast.asked) == 18 + 450 * 2 - 198


def test_in_stepping_mode_the_reads_after_each_step_are_fetched_once_and_are_the_new_ticks(tmp_path):
    ahead, fast, fast_time = serve(tmp_path / "ahead.txt", "", "stepping")
    served, slow, slow_time = serve(tmp_path / "served.txt", "zmq_read_ahead", "stepping")
    assert len(ahead.splitlines()) == 30 * 19 and ahead == served
    assert fast_time == pytest.approx(slow_time) == pytest.approx(30 * 0.05)
    reads = ("sim.readProximitySensor", "sim.getObjectPosition", "sim.getObjectOrientation")
    assert sum(f in reads for f in slow.asked) == 30 * 19
    assert sum(f in reads for f in fast.asked) <= 19    # the first tick's, then one fetch a step
    assert fast.asked.count("rob1a.fetch") <= 30
