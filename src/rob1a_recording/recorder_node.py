"""The recorder's public module: :class:`RecorderNode` (:mod:`rob1a_recording.recorder`),
its options (:mod:`rob1a_recording.recorder_options`), the taps that see what it writes
(:mod:`rob1a_recording.recorder_tap`), its standalone command
(:mod:`rob1a_recording.recorder_main`) and the names they use.

``python -m rob1a_recording.recorder_node --ros-args -p output:=DIR`` records until Ctrl-C
or SIGTERM, as ``rob1a-record`` does. This module only gathers the names: the node and
the command import each other's parts from where they live, never from here, so the two
stay free of an import cycle.
"""

from __future__ import annotations

from rob1a_recording.recorder import PRE_CLOCK_WAIT, PRE_CLOCK_WAIT_SUBSCRIBED, RecorderNode
from rob1a_recording.recorder_main import main, run_recorder
from rob1a_recording.recorder_options import LockstepOptions, RecorderOptions
from rob1a_recording.recorder_params import LIST_PARAMETERS, PARAMETERS, default_output
from rob1a_recording.recorder_qos import RECORDER_DEPTH, latched_depth, qos_dict, subscription_qos
from rob1a_recording.recorder_tap import RecordingTap
from rob1a_recording.sim_time_inbox import clock_stamp_ns
from rob1a_recording.start_gate import SETTLE_TIME

__all__ = ["LIST_PARAMETERS", "LockstepOptions", "PARAMETERS", "PRE_CLOCK_WAIT", "PRE_CLOCK_WAIT_SUBSCRIBED",
           "RECORDER_DEPTH", "SETTLE_TIME", "RecorderNode", "RecorderOptions", "RecordingTap", "clock_stamp_ns",
           "default_output", "latched_depth", "main", "qos_dict", "run_recorder", "subscription_qos"]

if __name__ == "__main__":
    raise SystemExit(main())
