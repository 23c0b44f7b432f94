"""``vbi-ros bag recover BAG``: rebuild a bag cut short by SIGKILL, a crash or a power cut, or
damaged on disk (see docs/bags.md)."""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``bag`` command group."""
    p = subparsers.add_parser("bag", help="bag maintenance (recover)")
    sub = p.add_subparsers(dest="bag_command", metavar="BAG_COMMAND")
    sub.required = True
    r = sub.add_parser(
        "recover",
        help="verify a bag; rebuild damaged or unfinished files and metadata.yaml",
        description="Verify every .mcap file of the bag (chunk CRCs, indexes, summary). Files "
        "that pass are kept; the others are rebuilt from every record that checks out (each "
        "damaged chunk is skipped and reported with the messages it held) and replaced "
        "atomically. metadata.yaml is rebuilt unless it matches complete files.",
    )
    r.add_argument("bag", help="bag folder or .mcap file")
    r.add_argument("--keep-original", action="store_true",
                   help="keep each replaced file as <file>.orig (metadata.yaml too)")
    r.set_defaults(func=run_recover)


def run_recover(args: argparse.Namespace) -> int:
    """Recover and print what was kept and what was lost."""
    from vbi_ros.bag.recover import recover

    report = recover(args.bag, keep_original=args.keep_original)
    print(report.summary())
    if not report.complete:
        lost = report.lost_messages
        if lost is None:
            text = "an unknown number of messages could not be saved"
        elif lost:
            text = f"{lost} messages could not be saved"
        else:
            text = ""
        if text:
            print(f"vbi-ros bag recover: warning: {args.bag}: {text} (see above)", file=sys.stderr)
    return 0
