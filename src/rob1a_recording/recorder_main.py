"""``rob1a-record`` / ``rob1a record``: init rclpy, record until Ctrl-C or SIGTERM, close the bag."""

from __future__ import annotations

import signal
import sys
import threading

import rclpy

from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.spinning import SpinSlices
from rob1a_recording.recorder import RecorderNode
from rob1a_recording.recorder_options import RecorderOptions
from rob1a_recording.recorder_params import LIST_PARAMETERS, PARAMETERS

__all__ = ["main", "run_recorder"]


def run_recorder(prog: str, args: list[str] | None = None, options: RecorderOptions | None = None) -> int:
    """Init rclpy, record until SIGINT or SIGTERM, close the bag; returns the exit code.

    ``options`` are the RecorderNode's options; ``args`` the command line (``--ros-args``)."""
    from rclpy.exceptions import ParameterException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from rob1a_interfaces.ros.entry import check_arguments

    argv = sys.argv if args is None else args
    answered = check_arguments(prog, argv, "Record topics into a rosbag2 MCAP bag until Ctrl-C or SIGTERM "
                               "(as ros2 bag record -a).", (*PARAMETERS, *LIST_PARAMETERS))
    if answered is not None:
        return answered
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:
        print(f"{prog}: error: bad --ros-args: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()

    def on_signal(signum, frame) -> None:  # SIGTERM is handled like Ctrl-C
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    try:
        try:
            node = RecorderNode(options)
        except (Rob1aError, ParameterException) as exc:  # a bad -p value, an output that holds a bag
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return 2
        executor = EventsExecutor()
        executor.add_node(node)
        print(f"{prog}: recording to {node.bag_path} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        slices = SpinSlices(executor, node, 0.1)
        while not stop.is_set() and rclpy.ok():
            slices.spin()
        return 0
    finally:
        if node is not None:
            info = node.close()
            if info is not None:
                print(f"{prog}: wrote {node.bag_path}: {info['message_count']} messages on "
                      f"{len(info['topics_with_message_count'])} topics, "
                      f"{info['duration']['nanoseconds'] / 1e9:.2f} s", file=sys.stderr, flush=True)
            if executor is not None:
                executor.remove_node(node)
                executor.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def main(args: list[str] | None = None) -> int:
    """``rob1a-record --ros-args -p output:=DIR`` (also ``python -m rob1a_recording.recorder_node``)."""
    return run_recorder("rob1a-record", args)


if __name__ == "__main__":
    raise SystemExit(main())
