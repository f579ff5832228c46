"""``rob1a view [BAG]``: the live view of any stack on the ROS domain, or a bag's replay
(:mod:`rob1a_bringup.view`)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from typing import Any

from rob1a_bringup.view.server_address import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["add_view_arguments", "main_view"]


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rob1a view``."""
    parser.add_argument("bag", nargs="?", help="a recorded run's bag folder to replay (default: live view)")
    parser.add_argument("--host", default=DEFAULT_HOST, help=f"address to serve on (default {DEFAULT_HOST})")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"port to serve on, 0 = any free one (default {DEFAULT_PORT})")


def main_view(args: Any) -> int:
    """Run the view until Ctrl-C; bad input (no such bag, port in use) -> one line, exit 2."""
    from rob1a_bringup.view.bag_replay import ReplayError
    from rob1a_bringup.view.server_address import ViewError

    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return _replay(args) if args.bag else _live(args)
    except (ReplayError, ViewError) as exc:
        print(f"rob1a view: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _replay(args: Any) -> int:
    from rob1a_bringup.view.bag_replay import ReplayTimeline
    from rob1a_bringup.view.view_server import ViewServer

    timeline = ReplayTimeline(args.bag)
    if timeline.scene_problem:
        print(f"rob1a view: note: {timeline.scene_problem}", file=sys.stderr)
    server = ViewServer(timeline, args.host, args.port)
    url = server.start()
    print(f"rob1a view: replay of {args.bag} ({timeline.duration:.1f} s) at {url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(0.5)
    finally:
        server.stop()


def _live(args: Any) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from rob1a_bringup.view.live_view import start_live_view
    from rob1a_interfaces.ros.entry import events_executor

    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    stop = None
    executor = None
    try:
        executor = events_executor(context=context)
        url, stop = start_live_view(context, executor, args.host, args.port)
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        print(f"rob1a view: live view of ROS domain {domain} at {url}  (Ctrl-C to stop)", flush=True)
        while context.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0
    except ExternalShutdownException:
        return 0
    finally:
        if stop is not None:
            stop()
        if executor is not None:
            executor.shutdown()
        context.try_shutdown()
