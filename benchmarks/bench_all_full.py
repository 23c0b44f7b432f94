"""The engine, sweep and memory rows of ``bench_all.py --full`` (issue 7's targets): each row
measured against its baseline in the same run, with the target and whether it is met.

Run from the repository root::

    .venv/bin/python benchmarks/bench_all_full.py             # ~4 min on 2 cores
    .venv/bin/python benchmarks/bench_all_full.py --quick     # without the 6-vehicle reference run

Rows (details and more cases: bench_engine.py, bench_node.py, bench_sweep.py):

* engine cases — ``simulate()`` on the fast path (best of 3 after a warm-up) against the
  reference path (assemble-and-solve per step), ratio, and the largest difference of the
  results relative to the reference's peak;
* cost per step against the number of elements — the fast engine at 40 and 400 elements (E01's
  event) next to the reference path's growth over the same range;
* bridge_solver real-time factor — ``vbi-ros launch E01 --rtf 0 --record`` with the default
  catalogue (one ``sensor_msgs/Imu`` per accelerometer sample), nothing lost (what the node
  published = what the bag holds), against the live event on the reference path without ROS;
* sweep throughput — ``vbi-ros sweep`` end to end in a subprocess (Python start-up, worker pool,
  Parquet dataset) on all cores against the reference solver's serial rate;
* memory of a long random-traffic stream — resident set of a fresh process at the first and
  the last mark, after returning freed heap to the OS as the node does.

"ratio" is vbi_ros over the reference path (times: reference / vbi_ros) except for the cost per
step, where it is the growth of the fast path's cost from 40 to 400 elements.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_engine  # noqa: E402
import bench_node  # noqa: E402
import bench_sweep  # noqa: E402

from vbi_ros.core.beam import build_beam  # noqa: E402
from vbi_ros.core.step_solvers import SolverKind  # noqa: E402
from vbi_ros.sweep.run import pin_blas  # noqa: E402


@dataclass(frozen=True)
class Line:
    case: str
    measured: str
    baseline: str
    ratio: float
    target: str
    met: bool | None  # None: no target for this row
    note: str = ""


def engine_lines(quick: bool) -> list[Line]:
    cases = [("E01 compute (fast vs reference)", bench_engine.e01(), 20.0),
             ("three-span 30+40+30 m, 100 el, 5-axle truck, class A, 25 m/s", bench_engine.three_span_truck(), 50.0)]
    if not quick:
        cases.append(("three-span 200 el, 6 vehicles entering/leaving", bench_engine.six_vehicles(), 0.0))
    out = []
    for name, config, target in cases:
        row = bench_engine.compare(name, config, 3)
        ratio = row.ref / row.fast
        out.append(Line(name, f"{row.fast * 1e3:.1f} ms", f"{row.ref:.2f} s", ratio,
                        f">= {target:.0f}x" if target else "-", ratio >= target if target else None,
                        f"max rel. diff: beam w {row.du:.1e}, vehicle DOF {row.dq:.1e}, "
                        f"contact force {row.df:.1e}"))
    return out


def per_step_line() -> Line:
    base = bench_engine.e01()
    fast, ref = {}, {}
    for n_el in (40, 400):
        cfg = replace(base, beam=build_beam(replace(base.beam.spec, n_elements=n_el)))
        eng, n = bench_engine.engine_time(cfg)
        fast[n_el] = eng / n * 1e6
        short = replace(bench_engine.with_solver(cfg, SolverKind.REFERENCE), duration=0.3)
        t0 = time.perf_counter()
        bench_engine.simulate(short)
        ref[n_el] = (time.perf_counter() - t0) / 300 * 1e6
    growth = fast[400] / fast[40]
    return Line("cost per step, 40 -> 400 elements (10x)", f"{fast[40]:.1f} -> {fast[400]:.1f} us",
                f"{ref[40]:.0f} -> {ref[400]:.0f} us", growth, "nearly flat", None,
                f"ratio = growth of the fast path's cost (the reference's: {ref[400] / ref[40]:.1f}x); "
                "the fast step is O(DOFs) with ~12 ns per beam DOF plus O(wheels^2)")


def node_line(duration: float) -> Line:
    cat = ROOT / "msgs_config" / "sensors.yaml"
    ceiling = bench_node.offline_rtf(cat, duration)
    reference = bench_node.offline_rtf(cat, 2.0, reference=True)
    rtf, count, size, lost = bench_node.node_rtf(cat, duration)
    return Line("bridge_solver RTF, default sensors + recorder, nothing lost", f"RTF {rtf:.1f}",
                f"RTF {reference:.2f}", rtf / reference, "RTF >= 20, 0 lost", rtf >= 20.0 and lost == 0,
                f"{count} messages in {duration:g} s of sim time, {lost} lost, {size:.2f} MB bag; "
                f"baseline: the live event on the reference path without ROS; the fast live event "
                f"without ROS (the ceiling) runs at RTF {ceiling:.0f}")


def sweep_line(runs: int) -> Line:
    serial = bench_sweep.serial_rate(bench_sweep.make(61), list(range(1, 61)))
    reference = bench_sweep.serial_rate(bench_sweep.make(4, "reference"), [1, 2, 3])
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.yaml"
        spec.write_text(bench_sweep.sweep_text(runs))
        t0 = time.perf_counter()
        subprocess.run([str(ROOT / ".venv/bin/vbi-ros"), "sweep", str(spec), "-o", str(Path(tmp) / "out"),
                        "--progress", "off"], check=True, capture_output=True, text=True, timeout=1800)
        wall = time.perf_counter() - t0
    rate = runs / wall
    return Line(f"sweep, {runs} crossings, all {os.cpu_count()} cores, end to end", f"{rate:.0f} /s",
                f"{reference:.2f} /s", rate / reference, ">= 100 /s", rate >= 100.0,
                f"vbi-ros sweep wall time incl. Python start-up, worker pool and the Parquet dataset; "
                f"baseline: reference solver, serial; fast path serial in-process: {serial:.0f} /s")


MEMORY_SNIPPET = """
import json, sys
sys.path.insert(0, {bench!r})
import bench_node
print(json.dumps(bench_node.stream_memory({seconds!r})))
"""


def memory_line(seconds: float) -> Line:
    # In a fresh process, so that memory freed by the other cases cannot hide growth.
    out = subprocess.run([sys.executable, "-c", MEMORY_SNIPPET.format(bench=str(ROOT / "benchmarks"),
                                                                      seconds=seconds)],
                         check=True, capture_output=True, text=True, timeout=3600)
    marks = json.loads(out.stdout.strip().splitlines()[-1])
    (t1, first, first_kept), (t2, last, last_kept) = marks[1], marks[-1]
    growth, kept = last - first, last_kept - first_kept
    return Line(f"memory, {seconds:g} s random-traffic stream", f"{last_kept:.1f} MB at {t2:.0f} s",
                f"{first_kept:.1f} MB at {t1:.0f} s", last_kept / first_kept, "flat",
                kept < 0.01 * first_kept,
                f"resident set of a fresh process streaming random traffic (600 veh/h each way) after "
                f"releasing the free heap (as bridge_solver does every minute): {kept:+.1f} MB; "
                f"without releasing it: {growth:+.1f} MB; met = growth < 1 %")


def rows(quick: bool = True, sweep_runs: int = 1000,
         stream_seconds: float = 600.0) -> list[Line]:
    """All rows (the node row is bench_all.py's own)."""
    pin_blas()
    return [*engine_lines(quick), per_step_line(), sweep_line(sweep_runs), memory_line(stream_seconds)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the 6-vehicle reference run")
    parser.add_argument("--node-duration", type=float, default=60.0, help="sim s of the node run")
    parser.add_argument("--sweep-runs", type=int, default=1000)
    parser.add_argument("--stream-seconds", type=float, default=600.0, help="sim s of the memory run")
    args = parser.parse_args()
    pin_blas()
    print(f"machine: {bench_engine.machine()}\n")
    lines = [*engine_lines(args.quick), per_step_line(), node_line(args.node_duration),
             sweep_line(args.sweep_runs), memory_line(args.stream_seconds)]
    print("| case | vbi_ros | reference path (same run) | ratio | target | met |")
    print("|---|---:|---:|---:|---|---|")
    for ln in lines:
        met = "-" if ln.met is None else ("yes" if ln.met else "**no**")
        print(f"| {ln.case} | {ln.measured} | {ln.baseline} | {ln.ratio:.1f} | {ln.target} | {met} |")
    print()
    for ln in lines:
        if ln.note:
            print(f"- {ln.case}: {ln.note}")
    missed = [ln.case for ln in lines if ln.met is False]
    print(f"\n{'all targets met' if not missed else 'missed: ' + '; '.join(missed)}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
