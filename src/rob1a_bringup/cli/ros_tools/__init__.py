"""The command line of ``rob1a topic|node|param``: ros2cli's verbs and options, the ``ros2``
word replaced by ``rob1a``.

Bad input (an unknown topic type, malformed YAML, a node that is not there) prints one line
on standard error and exits 2; Ctrl-C stops quietly with exit 0, as ros2 does.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import Sequence

from rob1a_bringup.cli.parser import Parser as _Parser

__all__ = ["COMMANDS", "main"]

COMMANDS = ("topic", "node", "param")
"""The first words of ``rob1a`` these tools answer."""


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text!r}")
    return value


def _add_qos(parser: argparse.ArgumentParser) -> None:
    from rob1a_bringup.cli.ros_tools.topic import DURABILITY, RELIABILITY

    parser.add_argument("--qos-reliability", choices=RELIABILITY,
                        help="default: reliable if every publisher is, else best_effort")
    parser.add_argument("--qos-durability", choices=DURABILITY,
                        help="default: transient_local if every publisher is, else volatile")


def _parser() -> _Parser:
    from rob1a_bringup.tools.message_yaml import DEFAULT_TRUNCATE_LENGTH
    from rob1a_bringup.tools.rate import DEFAULT_WINDOW

    root = _Parser(prog="rob1a", description="ROS 2 graph tools (as ros2 topic | node | param)")
    words = root.add_subparsers(dest="command", required=True, parser_class=_Parser)

    topic = words.add_parser("topic", help="list, inspect, echo, time and publish topics")
    verbs = topic.add_subparsers(dest="verb", required=True, parser_class=_Parser)
    p = verbs.add_parser("list", help="the topics in the graph")
    p.add_argument("-t", "--show-types", action="store_true", help="also each topic's type")
    p.add_argument("--include-hidden-topics", action="store_true")
    p = verbs.add_parser("info", help="a topic's type and how many publish and subscribe")
    p.add_argument("topic_name")
    p = verbs.add_parser("echo", help="print each message as YAML")
    p.add_argument("topic_name", help="e.g. sonar/front")
    p.add_argument("--once", action="store_true", help="print the first message, then exit")
    p.add_argument("--field", help="print only this field, e.g. pose.position.x or position[0]")
    p.add_argument("--timeout", type=_seconds, help="give up (exit 1) after this many seconds without a message")
    p.add_argument("-f", "--full-length", action="store_true", help="do not shorten long arrays and strings")
    p.add_argument("-l", "--truncate-length", type=_positive_int, default=DEFAULT_TRUNCATE_LENGTH,
                   help=f"shorten arrays and strings to this length (default {DEFAULT_TRUNCATE_LENGTH})")
    _add_qos(p)
    p = verbs.add_parser("hz", help="the receive rate of a topic, once a second")
    p.add_argument("topic_name")
    p.add_argument("-w", "--window", type=_positive_int, default=DEFAULT_WINDOW,
                   help=f"periods averaged (default {DEFAULT_WINDOW})")
    _add_qos(p)
    p = verbs.add_parser("pub", help="publish a message given in YAML")
    p.add_argument("topic_name", help="e.g. cmd_vel")
    p.add_argument("message_type", help="e.g. geometry_msgs/msg/Twist")
    p.add_argument("values", nargs="?", default="{}", help="the fields in YAML, e.g. '{linear: {x: 0.1}}'")
    p.add_argument("-r", "--rate", type=float, default=10.0,
                   help="publications per second (default 10; ros2 uses 1, which the sim's 1 s cmd_vel "
                        "watchdog would cut)")
    once = p.add_mutually_exclusive_group()
    once.add_argument("-1", "--once", action="store_true", help="publish one message, then exit")
    once.add_argument("-t", "--times", type=_positive_int, help="publish this many messages, then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None, metavar="N",
                   help="wait for N matching subscriptions first (default 1 with --once/--times, else 0)")
    p.add_argument("-p", "--print", type=int, default=1, dest="print_every", metavar="N",
                   help="print every N-th message (0: none)")

    node = words.add_parser("node", help="list nodes")
    verbs = node.add_subparsers(dest="verb", required=True, parser_class=_Parser)
    p = verbs.add_parser("list", help="the nodes in the graph")
    p.add_argument("-a", "--all", action="store_true", help="also hidden nodes")
    p.add_argument("-c", "--count-nodes", action="store_true", help="only how many")

    param = words.add_parser("param", help="list, get and describe a node's parameters")
    verbs = param.add_subparsers(dest="verb", required=True, parser_class=_Parser)
    p = verbs.add_parser("list", help="a node's parameters (every node's without NODE)")
    p.add_argument("node_name", nargs="?")
    p.add_argument("--param-prefixes", nargs="+", default=[])
    p.add_argument("--param-type", action="store_true", help="also each parameter's type")
    p = verbs.add_parser("get", help="a parameter's value")
    p.add_argument("node_name")
    p.add_argument("parameter_name")
    p.add_argument("--hide-type", action="store_true", help="only the value")
    p = verbs.add_parser("describe", help="a parameter's type, description and constraints")
    p.add_argument("node_name")
    p.add_argument("parameter_names", nargs="+")
    return root


def _dispatch(args: argparse.Namespace) -> int:
    from rob1a_bringup.cli.ros_tools import node_param, topic

    if args.command == "topic":
        if args.verb == "list":
            return topic.topic_list(show_types=args.show_types, include_hidden=args.include_hidden_topics)
        if args.verb == "info":
            return topic.topic_info(args.topic_name)
        if args.verb == "echo":
            return topic.topic_echo(args.topic_name, once=args.once, field=args.field, timeout=args.timeout,
                                    truncate_length=None if args.full_length else args.truncate_length,
                                    reliability=args.qos_reliability, durability=args.qos_durability)
        if args.verb == "hz":
            return topic.topic_hz(args.topic_name, window=args.window, reliability=args.qos_reliability,
                                  durability=args.qos_durability)
        return topic.topic_pub(args.topic_name, args.message_type, args.values, rate=args.rate,
                               times=1 if args.once else args.times,
                               wait_matching=args.wait_matching_subscriptions, print_every=args.print_every)
    if args.command == "node":
        return node_param.node_list(include_hidden=args.all, count=args.count_nodes)
    if args.verb == "list":
        return node_param.param_list(args.node_name, prefixes=tuple(args.param_prefixes),
                                     show_types=args.param_type)
    if args.verb == "get":
        return node_param.param_get(args.node_name, args.parameter_name, hide_type=args.hide_type)
    return node_param.param_describe(args.node_name, args.parameter_names)


def main(argv: Sequence[str]) -> int:
    """``rob1a topic|node|param ...`` (``argv`` starts with the command word)."""
    from rob1a_interfaces.errors import Rob1aError

    args = _parser().parse_args(list(argv))
    prog = f"rob1a {args.command} {args.verb}"
    previous = None
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (kill, a closing terminal) stops as quietly as Ctrl-C.
        previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return _dispatch(args)
    except Rob1aError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # `rob1a topic echo odom | head`: the reader went away
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 0
    except Exception as exc:
        from rclpy.executors import ExternalShutdownException

        if isinstance(exc, ExternalShutdownException):  # the context was shut down under us
            return 0
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt
