"""Soak: a long random-traffic run with a recorder — memory of every node, and nothing lost.

``vbi-ros launch scenarios/e01_example.yaml --set traffic.mode=random --record BAG --sensors
msgs_config/sensors_traffic.yaml`` runs for ``--minutes`` of sim time at ``--rtf`` (default
30 min at 1× real time: about 600 vehicles joining and leaving). The traffic catalogue puts
every vehicle on the same four vehicle topics (:mod:`vbi_ros.sensors.vehicle_streams`), so the
set of topics is bounded; ``--sensors msgs_config/sensors.yaml`` measures a topic per vehicle
instead, where each DDS participant keeps a few kB per topic name it has seen (README, soak).
Every ``--sample`` wall seconds the resident set size (``VmRSS`` of
``/proc/PID/status``) of each node process is read. At the end:

* memory: per node, the RSS after warm-up (``--warmup`` s) and at the end, and the growth per
  10 minutes fitted over the samples after warm-up; the target is under 1 %/10 min;
* messages: the solver's own count of what it published (``messages_published`` of its last
  ``/diagnostics`` in the bag) against the messages of its topics in the bag (rosbags' reader),
  and the recorder's ``messages_dropped``; the target is equality and 0.

Each absolute figure is printed with a calibration of the machine taken in the same run
(a pure-Python loop of 1e7 additions and a 400×400 numpy matrix product, in seconds).

Run: ``.venv/bin/python benchmarks/bench_soak.py [--minutes 30] [--rtf 1] [--sample 10]``;
exits 1 if a target is missed. ROS_DOMAIN_ID 202 unless set; loopback discovery only.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_DOMAIN_ID", "202")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("CI", "true")
SCENARIO = REPO / "scenarios" / "e01_example.yaml"
TRAFFIC_CATALOGUE = REPO / "msgs_config" / "sensors_traffic.yaml"
SOLVER_TOPICS = ("/clock", "/bridge/", "/vehicles/", "/ground_truth/")


def calibration() -> dict[str, float]:
    """Seconds for fixed units of work: a pure-Python loop and a numpy matrix product."""
    start = time.perf_counter()
    total = 0
    for i in range(10_000_000):
        total += i
    python_s = time.perf_counter() - start
    a = np.random.default_rng(0).standard_normal((400, 400))
    start = time.perf_counter()
    for _ in range(20):
        a @ a
    return {"python_loop_1e7_s": python_s, "numpy_matmul_400x20_s": time.perf_counter() - start}


def rss_mb(pid: int) -> float | None:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"VmRSS:\s+(\d+) kB", text)
    return int(m.group(1)) / 1024 if m else None


@dataclass
class Soak:
    """What a soak run measured."""

    wall_s: float
    status: int
    samples: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # node -> (wall s, MB)
    published: int = -1
    recorded: int = -1
    dropped: int = -1
    vehicles: int = 0
    topics: int = 0  #: topics in the bag
    log_tail: str = ""

    def growth(self, node: str, warmup_s: float) -> tuple[float, float, float]:
        """(RSS after warm-up MB, RSS at the end MB, fitted growth % per 10 min)."""
        pts = [(t, m) for t, m in self.samples.get(node, []) if t >= warmup_s]
        if len(pts) < 3:
            return float("nan"), float("nan"), float("nan")
        t = np.array([p[0] for p in pts])
        m = np.array([p[1] for p in pts])
        slope = np.polyfit(t, m, 1)[0]  # MB per s
        return float(m[0]), float(m[-1]), float(slope * 600.0 / m[0] * 100.0)


def run_soak(minutes: float, rtf: float, sample_s: float, bag: Path, seed: int = 1,
             flow: float = 600.0, extra: tuple[str, ...] = (), sensors: Path = TRAFFIC_CATALOGUE) -> Soak:
    """Launch the random-traffic run with a recorder (topic catalogue ``sensors``) and sample
    every node's memory."""
    duration = minutes * 60.0
    args = [sys.executable, "-m", "vbi_ros.cli.main", "launch", str(SCENARIO), "--rtf", str(rtf),
            "--duration", str(duration), "--record", str(bag), "--timeout", str(duration / max(rtf, 0.05) + 600),
            "--sensors", str(sensors),
            "--set", "traffic.mode=random", "--set", f"traffic.seed={seed}",
            "--set", f"traffic.traffic_duration={duration}",
            "--set", f"traffic.flow_left_to_right={flow}", "--set", f"traffic.flow_right_to_left={flow}",
            *extra]
    log = bag.with_suffix(".log")
    start = time.monotonic()
    with open(log, "wb") as out:
        proc = subprocess.Popen(args, cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
        soak = Soak(0.0, -1)
        pids: dict[str, int] = {}
        next_sample = start
        while proc.poll() is None:
            for name, pid in re.findall(r"started (\w+) \(pid (\d+)\)", log.read_text(errors="replace")):
                pids[name] = int(pid)
            now = time.monotonic()
            if now >= next_sample:
                for name, pid in pids.items():
                    mb = rss_mb(pid)
                    if mb is not None:
                        soak.samples.setdefault(name, []).append((now - start, mb))
                next_sample = now + sample_s
            time.sleep(0.5)
    soak.wall_s = time.monotonic() - start
    soak.status = proc.returncode
    soak.log_tail = log.read_text(errors="replace")[-3000:]
    if soak.status == 0:
        soak.published, soak.recorded, soak.dropped, soak.vehicles, soak.topics = bag_counts(bag)
    return soak


def bag_counts(bag: Path) -> tuple[int, int, int, int, int]:
    """(solver's messages_published, solver-topic messages in the bag, recorder's dropped
    count, vehicles that joined, topics in the bag), read with rosbags."""
    import yaml
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    published = -1
    vehicles = 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        diag = [c for c in reader.connections if c.topic == "/diagnostics"]
        for conn, _, raw in reader.messages(connections=diag):
            for st in reader.deserialize(raw, conn.msgtype).status:
                if st.name == "bridge_solver":
                    published = int({kv.key: kv.value for kv in st.values}["messages_published"])
        vl = [c for c in reader.connections if c.topic == "/ground_truth/vehicle_list"]
        vehicles = sum(1 for _ in reader.messages(connections=vl))
    recorded = sum(n for t, n in counts.items() if t.startswith(SOLVER_TOPICS))
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    dropped = int(meta["custom_data"].get("vbi_ros.messages_dropped", "-1"))
    return published, recorded, dropped, vehicles, len(counts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="sim minutes (default 30)")
    parser.add_argument("--rtf", type=float, default=1.0, help="real-time factor (default 1)")
    parser.add_argument("--sample", type=float, default=10.0, help="wall s between RSS samples")
    parser.add_argument("--warmup", type=float, default=180.0, help="wall s of warm-up (default 180)")
    parser.add_argument("--sensors", type=Path, default=TRAFFIC_CATALOGUE,
                        help="topic catalogue (default msgs_config/sensors_traffic.yaml)")
    parser.add_argument("--json", help="also write the figures here")
    args = parser.parse_args(argv)
    cal = calibration()
    with tempfile.TemporaryDirectory(prefix="vbi_soak_") as tmp:
        soak = run_soak(args.minutes, args.rtf, args.sample, Path(tmp) / "bag", sensors=args.sensors)
    print(f"soak: {args.minutes:g} min of sim time at rtf {args.rtf:g}, {soak.wall_s:.0f} s wall, "
          f"launch status {soak.status}, {soak.vehicles} vehicles joined, catalogue {args.sensors.name}")
    print(f"calibration (same run): pure-Python 1e7 additions {cal['python_loop_1e7_s']:.2f} s, "
          f"numpy 400x400 matmul x20 {cal['numpy_matmul_400x20_s']:.3f} s")
    ok = soak.status == 0
    print(f"{'node':15s} {'RSS after warm-up':>18s} {'RSS at end':>11s} {'growth %/10 min':>16s}  target < 1")
    figures: dict[str, object] = {"calibration": cal, "wall_s": soak.wall_s, "status": soak.status}
    for node in sorted(soak.samples):
        first, last, growth = soak.growth(node, args.warmup)
        met = growth < 1.0
        ok = ok and met
        print(f"{node:15s} {first:15.1f} MB {last:8.1f} MB {growth:16.2f}  {'yes' if met else 'NO'}")
        figures[node] = {"rss_after_warmup_mb": first, "rss_end_mb": last, "growth_pct_per_10min": growth}
    lost = soak.published - soak.recorded
    print(f"messages: solver published {soak.published}, bag holds {soak.recorded} on its topics "
          f"(lost {lost}), recorder dropped {soak.dropped}, {soak.topics} topics  target: 0 lost, 0 dropped")
    ok = ok and lost == 0 and soak.dropped == 0
    figures.update(published=soak.published, recorded=soak.recorded, dropped=soak.dropped,
                   vehicles=soak.vehicles, topics=soak.topics,
                   samples={node: [[round(t, 1), round(mb, 2)] for t, mb in pts] for node, pts in soak.samples.items()})
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    if not ok:
        print(soak.log_tail[-1500:], file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
