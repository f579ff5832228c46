"""The control node's ROS parameters, declared with descriptors and validated
(:class:`rob1a_interfaces.ros.params.ParamSpec`)."""

from __future__ import annotations

from rob1a_interfaces.ros.params import ParamSpec, one_word

__all__ = ["PARAMETERS"]

PARAMETERS = (
    ParamSpec("scenario", "", "Scenario name (scenarios/<name>.yaml) or path to a scenario file (required)",
              read_only=True),
    ParamSpec("robot", "", "Robot name (robots/<name>.yaml) or path; empty = the scenario's robot",
              read_only=True),
    ParamSpec("period", 0.0, "Control period in sim seconds; 0 = the scenario's period", read_only=True,
              minimum=0.0, maximum=1.0),
    ParamSpec("participant", "control", "Name in the lockstep acks (one of the sim's lockstep_participants)",
              read_only=True, validator=one_word),
    ParamSpec("run_id", "", "The run to take part in (one word); empty: the first run heard", read_only=True,
              validator=lambda v: v and one_word(v)),
    ParamSpec("lockstep", True, "Run one iteration per completed sim tick and acknowledge it (otherwise "
              "a timer at the period)", read_only=True),
    ParamSpec("mode", "fast", "fast: each lockstep iteration runs as soon as its tick's data are complete; "
              "realtime: a timed loop on the wall clock (period / real_time_factor), each iteration at a "
              "fixed phase of the sim's tick grid (set it like the sim's mode)", read_only=True,
              choices=("fast", "realtime")),
    ParamSpec("real_time_factor", 1.0, "The sim's real_time_factor in realtime mode (sim seconds per wall "
              "second)", read_only=True, minimum=0.001, maximum=1000.0),
    ParamSpec("realtime_offset", 0.01, "Realtime lockstep: wall seconds between a tick's expected arrival "
              "and its iteration, the room the data's latency has (at most a quarter of the wall period)",
              read_only=True, minimum=0.0, maximum=1.0),
    ParamSpec("use_filtered", True, "Read filtered/sonar/* and filtered/heading (and wait for filters/tick "
              "in lockstep) instead of the raw sonar/* and heading", read_only=True),
)
