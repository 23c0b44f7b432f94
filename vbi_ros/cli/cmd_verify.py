"""``vbi-ros verify SCENARIO.yaml``: FE solution vs the analytical modal solution."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "verify", help="compare a sprung-mass scenario with the analytical modal solution",
        description="Run a sprung-mass-on-simply-supported-beam scenario (e.g. "
                    "scenarios/verification/*.yaml) with the FE engine and with the analytical "
                    "modal solution of the VBI-2D paper, and print their agreement at mid-span.")
    p.add_argument("scenario", type=Path)
    p.add_argument("--modes", type=int, default=100, help="modes of the analytical solution (100)")
    p.add_argument("--tolerance", type=float, default=1e-5,
                   help="relative tolerance on the mid-span deflection for exit status 0 (1e-5)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from vbi_ros.core.verification import compare
    from vbi_ros.scenario import build_config, load_scenario
    from vbi_ros.scenario.budget import check_run

    loaded = load_scenario(args.scenario)
    config = build_config(loaded)
    check_run(config)  # the FE run's steps and memory, before anything is allocated
    cmp = compare(config, n_modes=args.modes)
    ok = cmp.relative_difference <= args.tolerance
    print(f"{loaded.scenario.name}: mid-span (x = {cmp.x:.3f} m) deflection over {cmp.t.size} samples")
    print(f"  peak FE {cmp.peak_finite_element * 1e3:.6f} mm, analytical {cmp.peak_analytical * 1e3:.6f} mm")
    print(f"  max |FE - analytical| = {cmp.max_abs_difference:.3e} m "
          f"({cmp.relative_difference:.2e} of the peak): {'PASS' if ok else 'FAIL'}")
    return 0 if ok else 1
