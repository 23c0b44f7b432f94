"""What a user's plain subscriber receives, per topic group: examples/subscriber.py as it is
(default QoS, depth 10) named in ``--wait-for`` beside ``--record``, against the bag.

Run from the repository root::

    .venv/bin/python benchmarks/bench_delivery.py [--duration 5]

For ``--rtf 1`` and ``--rtf 0`` it prints, per group (bridge accelerometers, strain,
displacement, vehicle IMUs, axle accelerometers, vehicle ground truth): the samples the
subscriber received over the samples in the bag (read with rosbags), whether the first stamp
is the bag's, and the largest lead of a sample over the last /clock the subscriber had taken
(documented bound: one publication period, 50 ms), with a calibration figure of the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
os.environ.setdefault("ROS_DOMAIN_ID", "205")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("CI", "true")

from bench_all import calibrate  # noqa: E402

E01 = ROOT / "scenarios" / "e01_example.yaml"
VEHICLES = ("two_axle_car", "truck_2a3")
GROUPS = {
    "bridge accelerometers (Imu)": lambda t: t.startswith("/bridge/accelerometers/"),
    "bridge strain": lambda t: t == "/bridge/strain",
    "bridge displacement": lambda t: t == "/bridge/displacement",
    "vehicle IMU (Imu)": lambda t: t.startswith("/vehicles/") and t.endswith("/imu"),
    "vehicle axle accelerations": lambda t: t.startswith("/vehicles/") and t.endswith("/axle_acceleration"),
    "vehicle ground truth": lambda t: t.startswith("/ground_truth/vehicles/"),
}


def bag_samples(bag: Path) -> dict[str, dict[str, int]]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, dict[str, int]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _, raw in reader.messages():
            if conn.msgtype not in ("sensor_msgs/msg/Imu", "trajectory_msgs/msg/JointTrajectory"):
                continue
            msg = reader.deserialize(raw, conn.msgtype)
            t0 = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            n = len(msg.points) if conn.msgtype.endswith("JointTrajectory") else 1
            entry = out.setdefault(conn.topic, {"samples": 0, "first": t0})
            entry["samples"] += n
    return out


def run(rtf: float, duration: float, tmp: Path) -> list[tuple[str, int, int, bool, float]]:
    summary, bag = tmp / f"summary_{rtf:g}.json", tmp / f"bag_{rtf:g}"
    args = [sys.executable, str(ROOT / "examples" / "subscriber.py"), "--summary", str(summary)]
    for name in VEHICLES:
        args += ["--vehicle", name]
    with open(tmp / "sub.log", "wb") as log:
        sub = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            while b"spinning" not in (tmp / "sub.log").read_bytes():  # the example says when it is up
                if sub.poll() is not None:
                    raise RuntimeError((tmp / "sub.log").read_text())
                time.sleep(0.05)
            subprocess.run([str(ROOT / ".venv" / "bin" / "vbi-ros"), "launch", str(E01), "--duration", str(duration),
                            "--rtf", str(rtf), "--record", str(bag), "--wait-for", "vbi_subscriber"],
                           check=True, capture_output=True, timeout=900)
        finally:
            os.killpg(sub.pid, signal.SIGINT)
            sub.wait(timeout=60)
    got: dict[str, Any] = json.loads(summary.read_text())["topics"]
    truth = bag_samples(bag)
    rows = []
    for group, member in GROUPS.items():
        topics = [t for t in truth if member(t)]
        received = sum(got.get(t, {}).get("samples", 0) for t in topics)
        total = sum(truth[t]["samples"] for t in topics)
        first_ok = all(got.get(t, {}).get("first_stamp_ns") == truth[t]["first"] for t in topics)
        lead = max((got.get(t, {}).get("max_lead_s", float("nan")) for t in topics), default=float("nan"))
        rows.append((group, received, total, first_ok, lead))
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="sim s of E01")
    args = parser.parse_args()
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; calibration {calibrate()}; "
          f"load average {os.getloadavg()[0]:.2f}\n")
    print("| --rtf | topic group | received / in the bag | fraction | first stamp = bag's | max lead over /clock |")
    print("|---|---|---:|---:|---|---:|")
    complete = True
    with tempfile.TemporaryDirectory() as tmp:
        for rtf in (1.0, 0.0):
            for group, received, total, first_ok, lead in run(rtf, args.duration, Path(tmp)):
                frac = received / total if total else float("nan")
                complete &= received == total and first_ok and lead <= 0.05
                print(f"| {rtf:g} | {group} | {received} / {total} | {frac:.1%} | {'yes' if first_ok else 'no'} | "
                      f"{lead * 1e3:.1f} ms |")
    print(f"\n{'every sample received, from the first, within the lead bound' if complete else 'SAMPLES MISSING'}")
    return 0 if complete else 1


if __name__ == "__main__":
    sys.exit(main())
