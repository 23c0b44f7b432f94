"""``vbi-ros campaign CAMPAIGN.yaml -o DIR``: a long-term monitoring campaign (docs/campaigns.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "campaign", help="simulate a long-term monitoring campaign (segments with ground truth)",
        description="Simulate the segments of a campaign file (temperature, ambient vibration, "
                    "traffic by the clock, damage on a date) into DIR/segments/ with their ground "
                    "truth (docs/campaigns.md). Segments already in DIR are skipped; "
                    "`vbi-ros score DIR` and `vbi-ros plot DIR` run the reference SHM pipeline.")
    p.add_argument("campaign", type=Path, help="campaign YAML file")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="campaign folder (default: <campaign name>/ in the current folder)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: all cores; 1 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask distributed scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--segments", type=int, default=None, metavar="N",
                   help="compute only the first N segments (the rest on a later run)")
    p.add_argument("--format", default=None, metavar="LIST",
                   help="segment formats, comma-separated from npz, parquet, bag (rosbag2 MCAP folder); "
                        "'both' = parquet,bag (default: the campaign's output.formats)")
    p.add_argument("--overwrite", action="store_true", help="delete the segments already in DIR first")
    p.add_argument("--dry-run", action="store_true", help="validate and print the segment count")
    p.add_argument("--progress", choices=["auto", "on", "off"], default="auto",
                   help="progress bar on stderr (auto: on a terminal)")
    p.set_defaults(func=run)


FORMATS = ("npz", "parquet", "bag")


def parse_formats(text: str) -> list[str]:
    """``--format`` -> the formats list (``both``: parquet and bag)."""
    from vbi_ros.campaign.spec import CampaignError

    items = [f.strip().lower() for f in text.split(",") if f.strip()]
    out: list[str] = []
    for f in items:
        for g in (("parquet", "bag") if f == "both" else (f,)):
            if g not in FORMATS:
                raise CampaignError(f"--format = {text!r}: {g!r} is not one of {', '.join(FORMATS)} (or 'both')")
            if g not in out:
                out.append(g)
    if not out:
        raise CampaignError(f"--format = {text!r}: give at least one of {', '.join(FORMATS)}")
    return out


def run(args: argparse.Namespace) -> int:
    from vbi_ros.campaign.run import run_campaign
    from vbi_ros.campaign.segment import campaign_config, check_damage, nominal_beam
    from vbi_ros.campaign.spec import CampaignError, load_campaign, with_overrides
    from vbi_ros.io.paths import named_output

    camp = load_campaign(args.campaign)
    if args.format is not None:
        camp = with_overrides(camp, output__formats=parse_formats(args.format))
    if args.workers is not None and args.workers < 1:
        raise CampaignError(f"--workers = {args.workers}: must be >= 1")
    if args.segments is not None and args.segments < 1:
        raise CampaignError(f"--segments = {args.segments}: must be >= 1")
    campaign_config(camp)
    check_damage(camp)  # what a run refuses, --dry-run refuses too
    beam = nominal_beam(camp)
    if args.dry_run:
        print(f"{camp.source}: {camp.n_segments} segments of {camp.model.segment.length:g} s every "
              f"{camp.model.segment.every_hours:g} h from {camp.start.isoformat()}; design f = "
              + ", ".join(f"{f:.3f}" for f in beam.frequencies_hz[:3]) + " Hz")
        return 0
    output: Path = args.output or named_output(camp.name, "", field="name")
    show = args.progress == "on" or (args.progress == "auto" and sys.stderr.isatty())
    report = run_campaign(camp, output, workers=args.workers, scheduler=args.scheduler,
                          progress=show, limit=args.segments, overwrite=args.overwrite)
    rate = (f" ({report.sim_hours_per_wall_hour:.0f} simulated h per wall h)" if report.computed else "")
    made = f", {report.converted} bags made from stored segments" if report.converted else ""
    print(f"{camp.name}: {report.total} segments: {report.computed} computed{rate}{made}, {report.skipped} "
          f"already done, {report.failed} failed; {report.executor.value} x{report.workers}, "
          f"{report.wall_time_s:.1f} s; wrote {output}")
    for index, message in report.errors[:5]:
        print(f"  segment {index} failed: {message}", file=sys.stderr)
    return 1 if report.failed else 0
