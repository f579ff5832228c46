"""What a program gives :class:`~rob1a_recording.recorder.RecorderNode` in place of ``-p``
parameters: typed options, grouped as the node uses them. No rclpy here.

Each option sets the ROS parameter of the same meaning (see
:data:`~rob1a_recording.recorder_params.PARAMETERS`); an option left None leaves the
parameter to ``parameter_overrides``, the command line or its default.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

__all__ = ["LockstepOptions", "RecorderOptions"]


@dataclass(frozen=True)
class LockstepOptions:
    """The recorder as a participant in the sim's lockstep: the run does not start before
    every topic is subscribed (parameters ``lockstep_participant``, ``run_id``,
    ``wait_for_nodes``)."""

    participant: str
    """The name the sim lists in its lockstep participants."""
    run_id: str | None = None
    """The run to take part in; None: the first run heard."""
    wait_for_nodes: Sequence[str] = ()
    """Nodes that must be in the graph, with all they publish subscribed, before the start."""

    def parameter_values(self) -> dict[str, Any]:
        return {"lockstep_participant": self.participant,
                "run_id": self.run_id,
                "wait_for_nodes": [str(n) for n in self.wait_for_nodes] or None}


@dataclass(frozen=True)
class RecorderOptions:
    """What to record, where, how the bag is written, and on which clock."""

    output: str | Path | None = None
    """Bag folder (parameter ``output``)."""
    topics: Sequence[str] | None = None
    """Topics to record; None or empty: every topic (``topics``)."""
    record_all: bool | None = None
    """Record every topic (``all``; false when ``topics`` are given)."""
    run_metadata: Mapping[str, Any] | None = None
    """Stored in the bag (``run_metadata``): give ``scene`` so ``rob1a plot`` draws the walls."""
    flush_period: float | None = None
    """Wall seconds between chunk flushes (``flush_period``)."""
    compression: str | None = None
    """MCAP chunk compression (``compression``)."""
    use_sim_time: bool | None = None
    """Log time from /clock (None: yes, unless the parameter says otherwise)."""
    lockstep: LockstepOptions | None = None
    """Take part in the sim's lockstep; None: not a participant."""

    def parameter_values(self) -> dict[str, Any]:
        """ROS parameter name -> value for every option given (None: not given)."""
        values = {"output": None if self.output is None else str(self.output),
                  "topics": [str(t) for t in self.topics] if self.topics else None,
                  "all": self.record_all,
                  # An empty list would be typed as a byte array by rclpy: leave it unset.
                  "run_metadata": [f"{k}={v}" for k, v in self.run_metadata.items()] if self.run_metadata
                  else None,
                  "flush_period": None if self.flush_period is None else float(self.flush_period),
                  "compression": self.compression,
                  "use_sim_time": self.use_sim_time}
        if self.lockstep is not None:
            values.update(self.lockstep.parameter_values())
        return values
