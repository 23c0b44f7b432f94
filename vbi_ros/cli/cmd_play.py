"""``vbi-ros play BAG``: publish a bag's messages and /clock (see docs/bags.md).

Options become parameters of the player node (:mod:`vbi_ros.nodes.player`); ``--remap A:=B``
becomes a ROS remapping rule; everything after ``--ros-args`` goes to ROS unchanged.
"""

from __future__ import annotations

import argparse

from vbi_ros.cli.node_argv import node_argv


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``play`` sub-command."""
    p = subparsers.add_parser(
        "play",
        help="play a bag (ours or rosbag2's MCAP) with /clock",
        description="Publish the recorded messages in log-time order with their recorded QoS. "
        "Space pauses (on a terminal); so does std_msgs/Bool true on /player/pause.",
    )
    p.add_argument("bag", help="bag folder or .mcap file")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="speed factor (default 1)")
    p.add_argument("--start-offset", type=float, default=0.0, help="start this many s in")
    p.add_argument("-l", "--loop", action="store_true", help="restart at the end")
    p.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="only these topics")
    p.add_argument("-e", "--regex", default="", help="only topics matching this regex")
    p.add_argument("-x", "--exclude-regex", default="", help="skip topics matching this regex")
    p.add_argument("--exclude-topics", nargs="+", default=[], metavar="TOPIC", help="skip these")
    p.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                   help="rename a topic (repeatable)")
    p.add_argument("--clock", choices=["auto", "on", "off"], default="auto",
                   help="synthesise /clock: auto (if the bag has none), on, off")
    p.add_argument("--clock-rate", type=float, default=100.0, help="/clock rate, Hz")
    p.add_argument("--delay", type=float, default=-1.0,
                   help="wall seconds to discover running subscribers before playing; each one "
                   "found is confirmed (both ends matched) before the first message (default "
                   "0.5; up to 3.5 s while none has been found; 0: start at once)")
    p.add_argument("--wait-for", dest="wait_for", action="append", default=[], metavar="NODE",
                   help="do not start until this node subscribes (matched); repeatable")
    p.add_argument("--flow-control", choices=["subscribers", "acks"], default="subscribers",
                   help="subscribers: never faster than a subscriber takes (default); acks: only "
                   "DDS acknowledgements (bag timing first)")
    p.add_argument("--start-paused", action="store_true", help="start paused")
    p.add_argument("--progress", choices=["auto", "on", "off"], default="auto",
                   help="progress line on stderr (auto: on a terminal)")
    p.add_argument("--no-keyboard", action="store_true", help="ignore the keyboard")
    p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                   help="arguments passed to ROS")
    p.set_defaults(func=run)


def node_args(args: argparse.Namespace) -> list[str]:
    """The player node's argv."""
    params: dict[str, object] = {
        "bag": args.bag,
        "rate": float(args.rate),
        "start_offset": float(args.start_offset),
        "loop": bool(args.loop),
        "regex": args.regex,
        "exclude_regex": args.exclude_regex,
        "clock": args.clock,
        "clock_rate": float(args.clock_rate),
        "delay": float(args.delay),
        "start_paused": bool(args.start_paused),
        "progress": args.progress,
        "keyboard": not args.no_keyboard,
        "flow_control": args.flow_control,
    }
    if args.wait_for:
        params["wait_for"] = list(args.wait_for)
    for rule in args.remap:
        if ":=" not in rule:
            from vbi_ros.bag.errors import BagError

            raise BagError(f"--remap {rule!r}: expected FROM:=TO")
    return node_argv("vbi-ros-play", params, args, args.remap)


def run(args: argparse.Namespace) -> int:
    """Validate the bag (one-line error if corrupt), then run the player node."""
    from vbi_ros.bag.reader import BagReader

    argv = node_args(args)
    BagReader(args.bag).close()
    from vbi_ros.nodes import player

    return player.main(argv)
