"""Shared vehicle topics (``msgs_config/sensors_traffic.yaml``) from the user's side.

The same E01 launch — recorder, live driveby algorithm and live Rerun bridge — runs once with
the default catalogue (a topic per vehicle) and once with ``--sensors`` the traffic catalogue
(all vehicles on four topics, told apart by frame id). Truth is the per-vehicle run, read with
rosbags (not our reader) and Rerun's own reader: the shared run must carry, vehicle for vehicle,
the very same samples, and every consumer — the bag converter without being told the
catalogue, the offline and the live algorithm — must see the same data; the live Rerun
bridge streams each vehicle series whole, as the bag has it, in both runs.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from vbi_ros.cli.main import main
from vbi_ros.sensors.vehicle_streams import message_vehicle

from conftest import REPO_ROOT, SCENARIOS

E01 = SCENARIOS / "e01_example.yaml"
TRAFFIC = REPO_ROOT / "msgs_config" / "sensors_traffic.yaml"
VEHICLES = ("two_axle_car", "truck_2a3")
SHARED = {"/vehicles/imu": "imu", "/vehicles/axle_acceleration": "axle_acceleration",
          "/vehicles/odometry": "odometry", "/ground_truth/vehicles": "state"}
OWN = {"/vehicles/{name}/imu": "imu", "/vehicles/{name}/axle_acceleration": "axle_acceleration",
       "/vehicles/{name}/odometry": "odometry", "/ground_truth/vehicles/{name}": "state"}


def launch(folder: Path, *extra: str) -> Path:
    folder.mkdir()
    args = [sys.executable, "-m", "vbi_ros.cli.main", "launch", str(E01), "--rtf", "0", "--duration", "3",
            "--record", str(folder / "bag"), "--algorithm", "driveby",
            "--algorithm-output", str(folder / "live.json"), "--rerun", str(folder / "live.rrd"),
            "--timeout", "300", *extra]
    done = subprocess.run(args, cwd=REPO_ROOT, capture_output=True, text=True, timeout=360)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return folder


def bag_streams(bag: Path, topics: dict[str, str]) -> dict[tuple[str, str], list[Any]]:
    """(vehicle, kind) -> the decoded samples of every message, in log order, read with rosbags.
    ``topics`` maps topics (``{name}`` templates of a topic per vehicle) to a kind."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[tuple[str, str], list[Any]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _, raw in reader.messages(connections=reader.connections):
            for template, kind in topics.items():
                names = [n for n in VEHICLES if template.format(name=n) == conn.topic]
                if not names:
                    continue
                msg: Any = reader.deserialize(raw, conn.msgtype)
                vehicle = message_vehicle(msg) if "{name}" not in template else names[0]
                stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
                if kind == "imu":
                    value: Any = (msg.linear_acceleration.z, msg.angular_velocity.y)
                elif kind == "odometry":
                    value = (msg.pose.pose.position.x, msg.twist.twist.linear.x)
                else:
                    value = (tuple(msg.joint_names), [tuple(p.positions) for p in msg.points])
                out.setdefault((vehicle, kind), []).append((stamp, value))
    return out


def rrd_series(rrd: Path) -> dict[str, list[Any]]:
    """Entity path -> its Scalars values in time order, read with Rerun's own reader."""
    from rerun.chunk import RrdReader

    series: dict[str, list[tuple[int, Any]]] = {}
    for chunk in RrdReader(str(rrd)).stream().to_chunks():
        if chunk.is_static or not chunk.entity_path.startswith("/vehicles/"):
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        column = next((n for n in names if n.endswith("Scalars:scalars")), None)
        if column is None or "sim_time" not in names:
            continue
        times = batch.column(names.index("sim_time")).cast("int64").to_pylist()
        values = batch.column(names.index(column)).to_pylist()
        series.setdefault(chunk.entity_path, []).extend(zip(times, values))
    return {path: [v for _, v in sorted(rows, key=lambda r: r[0])] for path, rows in series.items()}


@pytest.mark.slow
def test_shared_vehicle_topics_carry_the_same_data_to_every_consumer(ros_domain_id: int, tmp_path: Path) -> None:
    own = launch(tmp_path / "own")
    shared = launch(tmp_path / "shared", "--sensors", str(TRAFFIC))

    # The bag: four vehicle topics whatever the number of vehicles, each vehicle's samples as
    # on its own topic in the per-vehicle run.
    from rosbags.highlevel import AnyReader

    with AnyReader([shared / "bag"]) as reader:
        topics = {c.topic for c in reader.connections}
    assert set(SHARED) <= topics
    assert not any(t.startswith("/vehicles/") and t.count("/") > 2 for t in topics), sorted(topics)
    expected, got = bag_streams(own / "bag", OWN), bag_streams(shared / "bag", SHARED)
    assert set(expected) == {(v, k) for v in VEHICLES for k in SHARED.values()}
    assert got == expected

    # The bag converter finds the vehicles without --sensors (the run info names the topics).
    rrds = []
    for run in (own, shared):
        rrds.append(run / "bag.rrd")
        assert main(["rerun", str(run / "bag"), "-o", str(rrds[-1])]) == 0
    from_bags = [rrd_series(r) for r in rrds]
    assert any("/imu/accel_z" in p for p in from_bags[0]) and from_bags[1] == from_bags[0]

    # The offline algorithm on the bag, and the live one, see the same samples.
    for run in (own, shared):
        assert main(["run-algorithm", "driveby", str(run / "bag"), "-o", str(run / "offline.json")]) == 0
    results = [json.loads((run / name).read_text()) for name in ("offline.json", "live.json") for run in (own, shared)]
    assert results[0]["results"] and results[1]["results"] == results[0]["results"]
    assert results[2]["results"] and results[3]["results"] == results[2]["results"]
    assert results[3]["samples_delivered"] == results[2]["samples_delivered"] > 0

    # The live Rerun bridge (shared topics subscribed before t = 0; a vehicle's own topics as
    # soon as they appear in the graph, its first samples held until then): each vehicle series
    # it streamed is the whole series of the bag, from the first sample.
    for run, bag_series in zip((own, shared), from_bags):
        live = rrd_series(run / "live.rrd")
        common = sorted(set(live) & set(bag_series))
        for vehicle in VEHICLES:
            for sub in ("imu/accel_z", "imu/pitch_rate", "contact_force/wheel1", "axle_acceleration/axle1"):
                assert f"/vehicles/{vehicle}/{sub}" in common, (run.name, vehicle, sub, sorted(live))
        for path in common:
            assert live[path] == bag_series[path], (run.name, path, len(live[path]), len(bag_series[path]))


SHALLOW = """
import json, sys
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu

rclpy.init()
node = Node("shallow")
seen = {}

def take(msg):
    seen.setdefault(msg.header.frame_id, []).append([msg.header.stamp.sec, msg.header.stamp.nanosec])

def report():
    with open(sys.argv[1] + ".tmp", "w") as f:
        json.dump(seen, f)
    import os
    os.replace(sys.argv[1] + ".tmp", sys.argv[1])

node.create_subscription(Imu, "/vehicles/imu", take, 5)  # keep last 5: under a step's 12
node.create_timer(0.2, report)
print("subscribed", flush=True)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


@pytest.mark.slow
def test_a_plain_shallow_reader_of_a_shared_topic_gets_every_vehicles_samples(
        ros_domain_id: int, tmp_path: Path) -> None:
    """Six cars at once put twelve Imu messages in each 10 ms step of /vehicles/imu, more than
    the depth (5) of the plain subscriber here. The step goes out in parts the reader can take:
    it receives every sample of every car, in order, as the bag (rosbags) has them."""
    import json
    import time

    import yaml
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    scenario = yaml.safe_load(E01.read_text(encoding="utf-8"))
    scenario["profile"]["path"] = str(SCENARIOS / scenario["profile"]["path"])  # the copy lives elsewhere
    car = next(v for v in scenario["vehicles"] if v["name"] == "two_axle_car")
    scenario["vehicles"] = [{**car, "name": f"car_{i}", "motion": {**car["motion"], "start_x": 26.0 + 3 * i}}
                            for i in range(6)]
    six = tmp_path / "six_cars.yaml"
    six.write_text(yaml.safe_dump(scenario), encoding="utf-8")
    seen_file = tmp_path / "seen.json"
    reader = subprocess.Popen([sys.executable, "-c", SHALLOW, str(seen_file)], cwd=REPO_ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        assert reader.stdout is not None and reader.stdout.readline().strip() == "subscribed"
        args = [sys.executable, "-m", "vbi_ros.cli.main", "launch", str(six), "--rtf", "0", "--duration", "1",
                "--sensors", str(TRAFFIC), "--wait-for", "shallow", "--record", str(tmp_path / "bag"),
                "--timeout", "200"]
        done = subprocess.run(args, cwd=REPO_ROOT, capture_output=True, text=True, timeout=260)
        log = done.stdout + done.stderr
        assert done.returncode == 0, log[-3000:]
        expected: dict[str, list[list[int]]] = {}
        diagnostics: dict[str, str] = {}
        with AnyReader([tmp_path / "bag"], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as bag:
            conns = [c for c in bag.connections if c.topic in ("/vehicles/imu", "/diagnostics")]
            for conn, _, raw in bag.messages(connections=conns):
                msg: Any = bag.deserialize(raw, conn.msgtype)
                if conn.topic == "/diagnostics":
                    for status in msg.status:
                        if status.name == "bridge_solver":
                            diagnostics = {kv.key: kv.value for kv in status.values}
                    continue
                expected.setdefault(msg.header.frame_id, []).append([msg.header.stamp.sec, msg.header.stamp.nanosec])
        # Only a wait before a step's first part holds sim time: at most one hold a step (100 in
        # 1 s), though the reader's window made most steps wait between parts too.
        assert int(diagnostics["held_for_subscribers"]) <= 101, diagnostics
        total = sum(map(len, expected.values()))
        assert sorted(expected) == [f"car_{i}/imu" for i in range(6)] and total >= 6 * 100
        seen: dict[str, list[list[int]]] = {}
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # the reader reports every 0.2 s; its last messages may still be queued
            if seen_file.exists():
                seen = json.loads(seen_file.read_text())
                if sum(map(len, seen.values())) >= total:
                    break
            time.sleep(0.1)
    finally:
        reader.terminate()
        reader.wait(timeout=30)
    for frame, stamps in expected.items():
        assert seen.get(frame) == stamps, (frame, len(seen.get(frame, [])), len(stamps))
