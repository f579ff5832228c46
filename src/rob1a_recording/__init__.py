"""Recorded runs: rosbag2 MCAP bags that survive Ctrl-C and kills, their repair, their
information, and the trajectory, summary and plot of the run they hold.

The library part (writer, reader, repair, summary, plot) never imports rclpy; the
recorder node lives in :mod:`rob1a_recording.recorder_node` and the commands in
:mod:`rob1a_recording.cli` (``main_record``, ``main_bag``, ``main_plot``).
See docs/recording.md.
"""

from rob1a_recording.bag_info import format_bag_info
from rob1a_recording.bag_reader import (
    BagInfo, BagLocation, BagMessage, TopicInfo, locate_bag, read_bag_info, read_messages,
)
from rob1a_recording.bag_writer import RUN_METADATA, BagWriter
from rob1a_recording.errors import BagError, RecordingError
from rob1a_recording.repair import RepairReport, repair_bag
from rob1a_recording.run_summary import (
    RunData, load_run, marks_text, summarize_bag, summarize_run, write_trajectory_csv,
)


def main_record(argv=None) -> int:
    """``rob1a record ...`` (see :func:`rob1a_recording.cli.main_record`)."""
    from rob1a_recording.cli import main_record as run
    return run(argv)


def main_bag(argv=None) -> int:
    """``rob1a bag info|repair <bag>``."""
    from rob1a_recording.cli import main_bag as run
    return run(argv)


def main_plot(argv=None) -> int:
    """``rob1a plot <bag> [-o out.png]``."""
    from rob1a_recording.cli import main_plot as run
    return run(argv)


def plot_bag(bag, png, **kwargs):
    """Plot a recorded run (see :func:`rob1a_recording.plot.plot_bag`); imports matplotlib."""
    from rob1a_recording.plot import plot_bag as plot
    return plot(bag, png, **kwargs)


def plot_run(run, png, **kwargs):
    """Plot a run already decoded by :func:`load_run` (see :func:`rob1a_recording.plot.plot_run`);
    imports matplotlib."""
    from rob1a_recording.plot import plot_run as plot
    return plot(run, png, **kwargs)


def plot_title(run, summary, note=""):
    """The title of a run's plot (see :func:`rob1a_recording.plot.plot_title`); imports matplotlib."""
    from rob1a_recording.plot import plot_title as title
    return title(run, summary, note)


__all__ = [
    "BagError", "BagInfo", "BagLocation", "BagMessage", "BagWriter", "RUN_METADATA", "RecordingError",
    "RepairReport", "RunData", "TopicInfo", "format_bag_info", "load_run", "locate_bag", "main_bag",
    "main_plot", "main_record", "marks_text", "plot_bag", "plot_run", "plot_title", "read_bag_info", "read_messages", "repair_bag", "summarize_bag",
    "summarize_run", "write_trajectory_csv",
]
