"""Every performance target in one run: each row against a baseline measured in the same run,
with a calibration figure of the machine taken right before it.

Run from the repository root::

    .venv/bin/python benchmarks/bench_all.py            # issue 13's targets, ~5 min on 2 cores
    .venv/bin/python benchmarks/bench_all.py --full     # plus engine, sweep and memory rows

Why a calibration figure: the project machine is shared, and on some days a pure-Python loop
runs 3-5x slower than on others. An absolute time means nothing without the speed of the
machine at that moment, so every row prints two work units measured just before it:

* ``py`` — ``sum(range(3_000_000))`` in pure Python [ms], best of 3;
* ``np`` — ``np.sort`` of 1 000 000 random doubles [ms], best of 3.

A row's "norm" column is its time divided by the py unit: figures that should reproduce
within +-30 % from day to day. Ratios compare two things measured in the same run and need
no calibration.

Rows (targets of issue 13):

1. first ``vbi-ros simulate`` of E01 in this run against the median of 5 warm ones (target
   <= 1.3x: nothing compiles at use time);
2. whole-process ``vbi-ros simulate`` of E01, median of 5, against the floor of the same
   machine — a process that only imports numpy — and against VBI-2D's E01 under Octave
   (target >= 10x; measured in this run when ``VBI2D_DIR`` points at an unmodified VBI-2D
   checkout and ``octave-cli`` is on the PATH; otherwise the issue's figure, 21 s of CPU on
   2026-12-16 when a pure-Python loop of 1e7 additions took 3.3 s, scaled by that same loop
   timed now — and the row says so); its note also gives the same run handed E01's config
   ready-made (no YAML, no validation): what the process would take with a loader that cost
   nothing;
3. the E01 live event offline (engine + default sensor models, no ROS) against the engine alone
   on the same event (target: RTF >= half the engine-only RTF);
4. ``vbi-ros launch E01 --rtf 0 --record`` with the default catalogue, nothing lost, against the
   offline live event (targets RTF >= 20 and >= 0.6x the offline live event);
5. ``vbi-ros launch`` to t = 0: wall time from starting the launcher to bridge_solver's
   "t = 0: streaming" (target <= 5 s), against the launcher's own start-up (``--dry-run``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
os.environ.setdefault("ROS_DOMAIN_ID", "203")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("CI", "true")

import bench_node  # noqa: E402

VBI_ROS = str(ROOT / ".venv" / "bin" / "vbi-ros")
E01 = ROOT / "scenarios" / "e01_example.yaml"
OCTAVE_E01_CPU_S = 21.0
"""CPU seconds of VBI-2D's E01 calculation under Octave on 2026-12-16 (issue 13), on a machine
where :func:`loop_1e7` took 2.9-3.7 s (middle: :data:`OCTAVE_LOOP_S`). 7.55 s on 2026-12-13."""
OCTAVE_LOOP_S = 3.3


def loop_1e7() -> float:
    """Seconds of the issue's calibration: a pure-Python loop of 1e7 additions (best of 2)."""
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        total = 0
        for i in range(10_000_000):
            total += i
        best = min(best, time.perf_counter() - t0)
    return best


@dataclass(frozen=True)
class Calibration:
    python_ms: float
    numpy_ms: float

    def __str__(self) -> str:
        return f"py {self.python_ms:.0f} ms, np {self.numpy_ms:.0f} ms"


def calibrate() -> Calibration:
    """The machine's speed now: a fixed pure-Python and a fixed numpy work unit (best of 3)."""
    rng = np.random.default_rng(0)
    data = rng.random(1_000_000)

    def best(fn: Callable[[], object]) -> float:
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        return min(times) * 1e3

    return Calibration(best(lambda: sum(range(3_000_000))), best(lambda: np.sort(data)))


@dataclass(frozen=True)
class Row:
    case: str
    measured: str
    baseline: str
    ratio: float
    target: str
    met: bool | None
    calibration: Calibration
    norm: str = "-"
    note: str = ""


def wall(cmd: list[str], **kw: object) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600, **kw)  # type: ignore[call-overload]
    return time.perf_counter() - t0


def simulate_rows(tmp: Path) -> list[Row]:
    cal = calibrate()
    out = tmp / "e01.npz"
    cmd = [VBI_ROS, "simulate", str(E01), "-o", str(out)]
    first = wall(cmd)
    warm = statistics.median(wall(cmd) for _ in range(5))
    floor = statistics.median(wall([sys.executable, "-c", "import numpy"]) for _ in range(5))
    engine_cmd = engine_process(tmp)
    engine = statistics.median(wall(engine_cmd) for _ in range(5))
    rows = [Row("first `simulate` E01 in this run vs warm", f"{first:.2f} s", f"{warm:.2f} s (warm median of 5)",
                first / warm, "<= 1.3x", first / warm <= 1.3, cal, f"{first * 1e3 / cal.python_ms:.1f}",
                "no JIT at use time: the C kernel is built by setup.sh")]
    octave = shutil.which("octave-cli")
    vbi2d = os.environ.get("VBI2D_DIR")
    if octave and vbi2d and (Path(vbi2d) / "VBI_2D.m").exists():
        script = "addpath(genpath(pwd)); tic; E01_Example; disp(toc)"
        ref = wall([octave, "--no-gui", "--quiet", "--eval", script], cwd=vbi2d)
        where = "Octave, this run"
    else:  # scaled by the issue's own calibration loop, measured now
        loop = loop_1e7()
        ref = OCTAVE_E01_CPU_S * loop / OCTAVE_LOOP_S
        where = (f"Octave: 21 s CPU on 2026-12-16 x loop {loop:.2f} s now / {OCTAVE_LOOP_S} s then; "
                 "no VBI2D_DIR/octave-cli here")
    ratio = ref / warm
    rows.append(Row("whole-process `simulate` E01 vs VBI-2D", f"{warm:.2f} s", f"{ref:.2f} s ({where})",
                    ratio, ">= 10x", ratio >= 10.0, cal, f"{warm * 1e3 / cal.python_ms:.1f}",
                    f"floor of this machine now (python -c 'import numpy'): {floor:.2f} s; "
                    f"simulate = floor x {warm / floor:.1f}; the same run with no scenario file "
                    f"(its config unpickled: no YAML, no validation) {engine:.2f} s, at most "
                    f"{ref / engine:.1f}x VBI-2D whatever the loader"))
    return rows


ENGINE_ONLY = """
import pickle, sys
from pathlib import Path
from vbi_ros.core.simulate import simulate
from vbi_ros.core.summary import format_summary, summarize
from vbi_ros.io.result_npz import save_result
config, text = pickle.loads(Path(sys.argv[1]).read_bytes())
result = simulate(config)
save_result(result, Path(sys.argv[2]), text)
print(format_summary(summarize(result), "E01"))
heavy = sorted(m for m in sys.modules
               if m.split(".")[0] in ("pydantic", "yaml", "scipy") or m.startswith("vbi_ros.scenario"))
if heavy:
    raise SystemExit(f"not engine-only: {heavy}")
"""


def engine_process(tmp: Path) -> list[str]:
    """A process that does what ``vbi-ros simulate`` E01 does (run, write the .npz, print the
    summary) but is handed E01's config ready-made: the bound of any scenario loader."""
    import pickle

    from vbi_ros.scenario import build_config, load_scenario

    loaded = load_scenario(E01)
    blob = tmp / "e01_config.pickle"
    blob.write_bytes(pickle.dumps((build_config(loaded), loaded.text)))
    return [sys.executable, "-c", ENGINE_ONLY, str(blob), str(tmp / "e01_engine.npz")]


def live_event_row(duration: float) -> tuple[Row, float]:
    from vbi_ros.core.threads import single_blas_thread
    from vbi_ros.live.event import LiveEvent
    from vbi_ros.scenario import build_config, load_scenario
    from vbi_ros.sensors.catalogue import load_catalogue

    cal = calibrate()
    config = build_config(load_scenario(E01))
    cat = load_catalogue(ROOT / "msgs_config" / "sensors.yaml")
    steps = 200  # bridge_solver's engine_batch of 0.2 s

    def rtf(sensors: bool) -> float:
        best = 0.0
        for _ in range(3):
            event = LiveEvent(config, cat, seed=0, noise=True)
            event.start()
            t0 = time.perf_counter()
            while event.t < duration - 1e-9:
                if sensors:
                    event.advance(steps)
                else:
                    event.stepper.advance(steps)
            best = max(best, duration / (time.perf_counter() - t0))
        return best

    with single_blas_thread():
        engine = rtf(False)
        live = rtf(True)
    ratio = live / engine
    return Row("E01 live event offline (engine + sensors) vs engine only", f"RTF {live:.1f}",
               f"RTF {engine:.1f}", ratio, ">= 0.5x", ratio >= 0.5, cal,
               f"{1e3 / live / cal.python_ms:.2f}",
               f"{duration:g} s of sim time, batches of {steps} steps, best of 3; norm = wall s per "
               "sim s / py unit"), live


def node_row(duration: float, offline: float) -> Row:
    cal = calibrate()
    rtf, count, size, lost = bench_node.node_rtf(ROOT / "msgs_config" / "sensors.yaml", duration)
    ratio = rtf / offline
    return Row("bridge_solver + recorder, `--rtf 0`, default catalogue", f"RTF {rtf:.1f}, {lost} lost",
               f"RTF {offline:.1f} (offline live event)", ratio, "RTF >= 20, >= 0.6x, 0 lost",
               rtf >= 20.0 and ratio >= 0.6 and lost == 0, cal, f"{1e3 / rtf / cal.python_ms:.2f}",
               f"{count} messages in {duration:g} s of sim time, {size:.2f} MB bag")


def launch_row(tmp: Path) -> Row:
    cal = calibrate()
    dry = statistics.median(wall([VBI_ROS, "launch", str(E01), "--dry-run"]) for _ in range(3))
    bag = tmp / "t0_bag"
    t0 = time.perf_counter()
    proc = subprocess.Popen([VBI_ROS, "launch", str(E01), "--duration", "1", "--record", str(bag)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    to_t0 = float("nan")
    assert proc.stdout is not None
    for line in proc.stdout:
        if "t = 0: streaming" in line and to_t0 != to_t0:
            to_t0 = time.perf_counter() - t0
    status = proc.wait(timeout=300)
    met = status == 0 and to_t0 <= 5.0
    return Row("`launch` E01 --record to t = 0", f"{to_t0:.1f} s", f"{dry:.2f} s (`--dry-run`)", to_t0 / dry,
               "<= 5 s", met, cal, f"{to_t0 * 1e3 / cal.python_ms:.1f}",
               f"three node processes (recorder, traffic, bridge_solver) started in parallel; exit {status}")


def full_rows() -> list[Row]:
    """The earlier rows: engine fast vs reference, sweep throughput, memory of a long stream."""
    import bench_all_full

    return [Row(r.case, r.measured, r.baseline, r.ratio, r.target, r.met, calibrate(), "-", r.note)
            for r in bench_all_full.rows()]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="also the engine, sweep and memory rows")
    parser.add_argument("--node-duration", type=float, default=30.0, help="sim s of the node run")
    parser.add_argument("--live-duration", type=float, default=10.0, help="sim s of the offline live event")
    args = parser.parse_args()
    from vbi_ros.sweep.run import pin_blas

    pin_blas()
    start = calibrate()
    print(f"date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; machine: {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f}; calibration at start: {start}\n")
    with tempfile.TemporaryDirectory() as tmp:
        rows = simulate_rows(Path(tmp))
        live, offline = live_event_row(args.live_duration)
        rows += [live, node_row(args.node_duration, offline), launch_row(Path(tmp))]
    if args.full:
        rows += full_rows()
    print("| case | vbi_ros | baseline (same run) | ratio | target | met | calibration | norm |")
    print("|---|---:|---:|---:|---|---|---|---:|")
    for r in rows:
        met = "-" if r.met is None else ("yes" if r.met else "**no**")
        print(f"| {r.case} | {r.measured} | {r.baseline} | {r.ratio:.2f} | {r.target} | {met} | "
              f"{r.calibration} | {r.norm} |")
    print("\nnorm: the row's time in units of the py work unit measured just before it (a figure that "
          "should reproduce within +-30 % on another day).")
    for r in rows:
        if r.note:
            print(f"- {r.case}: {r.note}")
    missed = [r.case for r in rows if r.met is False]
    print(f"\ncalibration at the end: {calibrate()}")
    print("all targets met" if not missed else "missed: " + "; ".join(missed))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
