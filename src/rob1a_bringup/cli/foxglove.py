"""``rob1a foxglove``: the Foxglove server (:mod:`rob1a_bringup.foxglove`) for a stack started
by hand, for a bag's replay, or the shipped layout written to a file; and the server of
``rob1a run --foxglove``."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rob1a_bringup.foxglove.server import FoxgloveServer
    from rob1a_bringup.foxglove.tap import RecorderRelay

__all__ = ["add_foxglove_arguments", "foxglove_command", "start_run_server"]


def add_foxglove_arguments(sub: Any) -> None:
    """The ``foxglove`` sub-command and its options."""
    from rob1a_bringup.foxglove.layout import LAYOUTS
    from rob1a_bringup.foxglove.server import DEFAULT_HOST, DEFAULT_PORT

    fox = sub.add_parser("foxglove", help="serve the running stack (or a bag's replay) to Foxglove; "
                         "--layout writes the shipped Foxglove layout")
    fox.add_argument("bag", nargs="?", help="a recorded run's bag folder to replay (default: the live stack)")
    fox.add_argument("--host", default=DEFAULT_HOST, help=f"address to serve on (default {DEFAULT_HOST})")
    fox.add_argument("--port", type=int, default=DEFAULT_PORT,
                     help=f"port to serve on, or the next free one; 0 = any free one (default {DEFAULT_PORT})")
    pace = fox.add_mutually_exclusive_group()
    pace.add_argument("--speed", type=float, default=1.0, help="replay at this many times the bag's pace (default 1)")
    pace.add_argument("--as-fast", action="store_true", help="replay as fast as the messages can be sent")
    fox.add_argument("--layout", metavar="PATH", help="write the shipped Foxglove layout (JSON) to PATH and exit")
    fox.add_argument("--robot", choices=sorted(LAYOUTS), default="rob1a",
                     help="the robot the layout plots the sonars of (default rob1a)")


def foxglove_command(args: argparse.Namespace) -> int:
    """Serve until Ctrl-C (or write the layout); bad input -> one line, exit 2."""
    from rob1a_interfaces.errors import Rob1aError

    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        if args.layout:
            return _write_layout(Path(args.layout), args.robot)
        return _replay(args) if args.bag else _live(args)
    except Rob1aError as exc:
        print(f"rob1a foxglove: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Stopped by Ctrl-C or SIGTERM, the server already closed (nothing here records):
        # leave at once. Through the interpreter's shutdown, the SDK's native threads turned
        # about one such exit in three into a death by SIGINT (exit -2, measured with the
        # port test), as main() also sees for a Ctrl-C during rclpy's import.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    finally:
        signal.signal(signal.SIGTERM, previous)


def start_run_server(host: str, port: int) -> tuple[FoxgloveServer, tuple[RecorderRelay]]:
    """``rob1a run --foxglove``: the server, and the recorder's tap that feeds it."""
    from rob1a_bringup.foxglove.server import FoxgloveServer
    from rob1a_bringup.foxglove.tap import RecorderRelay

    server = FoxgloveServer(host, port)
    return server, (RecorderRelay(server),)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _write_layout(path: Path, robot: str) -> int:
    from rob1a_bringup.foxglove.layout import write_layout

    write_layout(path, robot)
    print(f"rob1a foxglove: layout for {robot} written to {path} (Foxglove: Layouts > Import from file)")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from rob1a_bringup.foxglove.replay import BagReplay
    from rob1a_bringup.foxglove.server import FoxgloveServer

    if args.speed <= 0:
        print(f"rob1a foxglove: error: --speed must be > 0, got {args.speed:g}", file=sys.stderr)
        return 2
    replay = BagReplay(args.bag)   # the bag is checked before the port is taken
    server = FoxgloveServer(args.host, args.port, backlog=replay.message_count + 1024, rate=None,
                            batched=False)
    try:
        pace = "as fast as it goes" if args.as_fast else f"at {args.speed:g}x"
        print(f"rob1a foxglove: replay of {args.bag} ({replay.duration_s:.1f} s, {len(replay.topics)} topics) "
              f"{pace} at {server.url}  (starts when a client subscribes; Ctrl-C to stop)", flush=True)
        replay.serve(server, speed=None if args.as_fast else args.speed,
                     on_end=lambda count: print(f"rob1a foxglove: replay done ({count} messages)", flush=True))
        return 0
    finally:
        server.stop()


def _live(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    from rob1a_bringup.foxglove.relay import serve_live
    from rob1a_bringup.foxglove.server import FoxgloveServer

    server = FoxgloveServer(args.host, args.port)
    try:
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        print(f"rob1a foxglove: every topic of ROS domain {domain} at {server.url}  (Ctrl-C to stop)", flush=True)
        serve_live(server)
        return 0
    finally:
        server.stop()
