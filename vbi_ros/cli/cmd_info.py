"""``vbi-ros info BAG [--verify]``: files, duration, time range, topics with types, counts and
rates; ``--verify`` also checks every chunk CRC, the indexes and the summary."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``info`` sub-command."""
    p = subparsers.add_parser("info", help="describe a bag (like ros2 bag info)")
    p.add_argument("bag", help="bag folder or .mcap file")
    p.add_argument("--verify", action="store_true",
                   help="read every chunk: check CRCs, decompression, message indexes and the "
                   "summary; exit 2 with what is damaged if anything is")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report (exit 2 with a one-line error if ``--verify`` finds damage)."""
    from vbi_ros.bag.errors import BagCorruptError, BagDamagedError, BagError
    from vbi_ros.bag.info import NOT_VERIFIED, collect_info, format_info

    if not args.verify:
        print(format_info(collect_info(args.bag), integrity=NOT_VERIFIED))
        return 0
    from vbi_ros.bag.scan import verify_bag

    result = verify_bag(args.bag)
    if result.complete:
        print(format_info(collect_info(args.bag), integrity=result.summary_line()))
        return 0
    try:
        report = format_info(collect_info(args.bag), integrity="DAMAGED (see the error)")
    except BagError:
        report = ""  # the summary itself is unusable: the error says why
    if report:
        print(report)
    if result.truncated_only:
        raise BagCorruptError(args.bag, f"{result.problems()}; {result.readable()}")
    raise BagDamagedError(args.bag, f"{result.problems()}; {result.readable()}")
