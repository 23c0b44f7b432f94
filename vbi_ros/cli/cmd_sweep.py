"""``vbi-ros sweep SWEEP.yaml -o OUT``: parameter grids and Monte Carlo sweeps (docs/sweep.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from vbi_ros.io.paths import named_output


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a parameter grid / Monte Carlo sweep into a Parquet dataset",
        description="Run every run of a sweep file (a base scenario plus parameters to vary) "
                    "and store the chosen sensor outputs and ground truth as a Parquet "
                    "dataset (docs/sweep.md). Runs already in the output folder are skipped.")
    p.add_argument("sweep", type=Path, help="sweep YAML file")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="dataset folder (default: <sweep name>/ in the current folder)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: all cores; 1 = in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask distributed scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--overwrite", action="store_true",
                   help="recompute every run (delete the runs already in the folder)")
    p.add_argument("--dry-run", action="store_true",
                   help="validate and print the run count and the first runs' parameters")
    p.add_argument("--progress", choices=["auto", "on", "off"], default="auto",
                   help="progress bar on stderr (auto: on a terminal)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vbi_ros.sweep import load_sweep, run_count, run_parameters, run_sweep
    from vbi_ros.sweep.executors import check_sweep
    from vbi_ros.sweep.spec import SweepError

    sweep = load_sweep(args.sweep)
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers = {args.workers}: must be >= 1")
    n = run_count(sweep)
    if args.dry_run:
        check_sweep(sweep)
        print(f"{sweep.source}: {n} runs, keys {list(sweep.keys)}")
        for i in range(min(n, 5)):
            print(f"  run {i}: {run_parameters(sweep, i)}")
        return 0
    # Without -o the dataset folder is named after the sweep, and stays in the current folder
    # whatever the name holds (../x, /abs/path).
    output: Path = args.output or named_output(sweep.model.name, "", field="name")
    show = args.progress == "on" or (args.progress == "auto" and sys.stderr.isatty())
    report = run_sweep(sweep, output, workers=args.workers, scheduler=args.scheduler,
                       progress=show, overwrite=args.overwrite)
    rate = f" ({report.runs_per_s:.1f} runs/s)" if report.computed else ""
    print(f"{sweep.model.name}: {report.total} runs: {report.computed} computed{rate}, "
          f"{report.skipped} already done, {report.failed} failed; "
          f"{report.executor.value} x{report.workers}, {report.wall_time_s:.1f} s; wrote {output}")
    for index, message in report.errors[:5]:
        print(f"  run {index} failed: {message}", file=sys.stderr)
    if report.failed > 5:
        print(f"  ... {report.failed - 5} more (see {output}/_runs.parquet)", file=sys.stderr)
    return 1 if report.failed else 0
