"""Switches for the stack's speed layers, so a benchmark can measure what each one buys.

A speed layer is code that does what a public API already does, only faster, and that is
kept only where ``bench/stack.py --ab`` measured it to buy at least 10 % of the whole
stack's real-time factor (the figures are written beside each layer). The environment
variable ``ROB1A_WITHOUT`` (comma-separated layer names) turns layers off for a process;
``bench/stack.py`` sets :data:`DISABLED` between its rounds.
"""

from __future__ import annotations

import os

__all__ = ["DISABLED", "LAYERS", "enabled"]

LAYERS = ("fast_writer", "local_delivery", "zmq_over_stream", "zmq_read_ahead")
"""fast_writer: the MCAP writer's batched message path (``rob1a_recording.fast_mcap``).

Measured this session (issue 11): 60 us a tick for 15 messages against 250 us with the
stock writer's public ``add_message``, about 40 % of a whole-stack tick; the three other
layers of that time (``/clock`` as bytes through rclpy's private TimeSource members,
``wheel_ticks`` read from learnt byte layouts, Chipmunk's step called through pymunk's
private cffi module) each measured 2-4 % of a tick and were removed for the public APIs.

local_delivery: in the in-process layout, subscriptions of our nodes to topics published in
the same process get the bytes from an in-process queue, not a DDS reader
(``rob1a_interfaces.ros.local_delivery``, docs/lockstep.md; a message still goes to DDS whenever
a DDS reader is matched: ``rob1a topic echo``, the view, another process).

Measured this session (issue 26; a 2-core machine shared with other sessions, so bests of
interleaved rounds, final code): ``bench/stack.py --ab --rounds 5`` on the P3-DX stock stack
(p3dx_wall_follow on p3dx_arena): every layer on 37.9x, without local_delivery 29.4x (+29 %;
+52 % and +57 % with its first version, a queue per node). On the Rob1A stack (lite on lite1) it buys little:
+5 % (55.2x against 52.8x; +2 % to +33 % over four sittings), so it is kept for the P3-DX
stack, whose 16 sonars a tick it was made for. ``bench/p3dx_stack.py --rounds 3``, two
invocations each way, alternating: P3-DX / Rob1A best 71 % and 61 % of the running
real-time factor with it (70 % and 61 % in sim seconds per CPU second), 43 % and 46 %
without (48 % and 54 %). One delivery in a 16-message batch: 5.5 us locally (the DDS
publish without readers included) against 19.4 us through a DDS reader and the
EventsExecutor; a single message gains nothing (20.8 against 22.0 us: the wake costs
what the reader did). A later session made a closed run's whole tick in-process (the sim's
``cmd_vel`` and acks, the latched topics, the run monitor; a bell keeps the DDS readers left
in step): a student-style legacy program's own steady rate +12-14 % against the commit
before (medians of six and eight alternating runs).

zmq_over_stream: under ``rob1a run`` a student's program gets ``rob1a_vrep.launch
--zmq-over-stream``: the official ZMQ client's REQ socket sends its requests over the run's
``rob1a://`` server (``rob1a_vrep.req_wire``), which answers with the same remote API
handler as the run's ZMQ server; without the layer they go over ZMQ to that server.

Measured this session (issue 26, py-spy on both processes): over ZMQ a call woke libzmq's
I/O thread twice in the program, which spent 88 % of its time in the client's ``recv``.
``bench/vrep_api.py --rounds 3``, four invocations alternating without/with: the official
client's 20-call tick over ROS 0.27 and 0.19 of the P3-DX stock stack without, 0.36 and 0.32
with; alone, a call 104-105 us without, 73-89 us with.

zmq_read_ahead: under ``rob1a run`` the official client's sensor, position and orientation
reads between two steps are answered in the program's process from the values its steps
brought back (``rob1a_vrep.req_wire``; the server still counts them in its poll budget).

Measured (issue 26): a student-style ZMQ program's P3-DX tick 21 round trips -> 3 (a 20 s
run: 8 422 requests without, 1 639 with); its own steady rate, four alternating pairs on a
busy machine, 3.4-5.0x without against 9.1-20.5x with (2.5-4.2x in each pair)."""

DISABLED: set[str] = {name.strip() for name in os.environ.get("ROB1A_WITHOUT", "").split(",") if name.strip()}


def enabled(layer: str) -> bool:
    """True unless ``layer`` is switched off."""
    return layer not in DISABLED
