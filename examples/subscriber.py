#!/usr/bin/env python3
"""A plain rclpy subscriber of the vbi_ros virtual sensors (the README's "Subscribing" example).

It is what a BWIM or SHM developer would write: one ``create_subscription(Type, topic, cb, 10)``
per topic (default QoS: reliable, keep last 10), ``rclpy.spin``, and sim time from ``/clock``.
Nothing vbi_ros-specific is imported, so the file runs in any ROS 2 Jazzy environment::

    python examples/subscriber.py --vehicle two_axle_car --vehicle truck_2a3 --summary out.json
    vbi-ros launch scenarios/e01_example.yaml --duration 5 --wait-for vbi_subscriber

Start the subscriber first and name it in ``--wait-for``: sim time t = 0 waits until it is
subscribed, so it receives every sample from the first one. ``--discover`` subscribes to every
sensor topic as it appears in the ROS graph instead of to fixed names.

How sample times are reconstructed:

* ``sensor_msgs/Imu`` (accelerometers, vehicle IMUs): one message per sample, the sample time
  is ``header.stamp``.
* ``trajectory_msgs/JointTrajectory`` (strain, displacement, axle accelerations, ground truth):
  several samples per message; sample k is at ``header.stamp + points[k].time_from_start``
  with its values in ``points[k].positions``, in ``joint_names`` order.

Stamps are the clock epoch (``/ground_truth/run_info``; 2026-01-01T00:00:00Z unless the
scenario says otherwise) plus sim time. On exit (``--duration`` wall seconds, Ctrl-C or
SIGTERM) the node prints, and writes with ``--summary``, per topic: the number of samples and
messages, the first and last sample stamp [ns], the largest gap between samples [s] and the
largest lead of a sample over the last ``/clock`` taken before it [s].
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

NS = 1_000_000_000
BRIDGE_TOPICS = {
    "/bridge/accelerometers/acc_l4/imu": Imu,
    "/bridge/accelerometers/acc_l2/imu": Imu,
    "/bridge/accelerometers/acc_3l4/imu": Imu,
    "/bridge/strain": JointTrajectory,
    "/bridge/displacement": JointTrajectory,
}
VEHICLE_TOPICS = {
    "/vehicles/{name}/imu": Imu,
    "/vehicles/{name}/axle_acceleration": JointTrajectory,
    "/ground_truth/vehicles/{name}": JointTrajectory,
}
DISCOVERED_PREFIXES = ("/bridge/", "/vehicles/", "/ground_truth/vehicles/")
TYPES = {"sensor_msgs/msg/Imu": Imu, "trajectory_msgs/msg/JointTrajectory": JointTrajectory}


def stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


class TopicStats:
    """What arrived on one topic."""

    def __init__(self) -> None:
        self.messages = 0
        self.samples = 0
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.max_gap_s = 0.0
        self.max_lead_s = 0.0

    def add(self, times_ns: list[int], clock_ns: int | None) -> None:
        self.messages += 1
        for t in times_ns:
            if self.last_ns is not None:
                self.max_gap_s = max(self.max_gap_s, (t - self.last_ns) / NS)
            if self.first_ns is None:
                self.first_ns = t
            self.last_ns = t
            self.samples += 1
        if clock_ns is not None and times_ns:
            self.max_lead_s = max(self.max_lead_s, (times_ns[-1] - clock_ns) / NS)

    def as_dict(self) -> dict[str, Any]:
        return {"messages": self.messages, "samples": self.samples, "first_stamp_ns": self.first_ns,
                "last_stamp_ns": self.last_ns, "max_gap_s": self.max_gap_s, "max_lead_s": self.max_lead_s}


class SensorSubscriber(Node):
    """Subscribes to the sensor topics with the default QoS (reliable, depth 10)."""

    def __init__(self, vehicles: list[str], discover: bool) -> None:
        super().__init__("vbi_subscriber")
        self.stats: dict[str, TopicStats] = {}
        self.clock_ns: int | None = None
        self.run_info: dict[str, Any] = {}
        self._subscribed: set[str] = set()
        # /clock first: in each executor cycle it is taken before the data.
        self.create_subscription(Clock, "/clock", self.on_clock, 10)
        latched = rclpy.qos.QoSProfile(depth=10, durability=rclpy.qos.DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(String, "/ground_truth/run_info", self.on_run_info, latched)
        if discover:
            self.create_timer(0.1, self.discover)
            self.discover()
        else:
            for topic, kind in BRIDGE_TOPICS.items():
                self.subscribe(topic, kind)
            for name in vehicles:
                for template, kind in VEHICLE_TOPICS.items():
                    self.subscribe(template.format(name=name), kind)

    def subscribe(self, topic: str, kind: type) -> None:
        if topic in self._subscribed:
            return
        self._subscribed.add(topic)
        self.stats[topic] = TopicStats()
        self.create_subscription(kind, topic, lambda msg, t=topic: self.on_sample(t, msg), 10)

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            kind = TYPES.get(types[0]) if len(types) == 1 else None
            if kind is not None and topic.startswith(DISCOVERED_PREFIXES) and topic != "/ground_truth/vehicle_list":
                self.subscribe(topic, kind)

    def on_clock(self, msg: Clock) -> None:
        self.clock_ns = stamp_ns(msg.clock)

    def on_run_info(self, msg: String) -> None:
        self.run_info = json.loads(msg.data)

    def on_sample(self, topic: str, msg: Any) -> None:
        t0 = stamp_ns(msg.header.stamp)
        if isinstance(msg, JointTrajectory):
            times = [t0 + stamp_ns(p.time_from_start) for p in msg.points]
        else:
            times = [t0]
        self.stats[topic].add(times, self.clock_ns)

    def summary(self) -> dict[str, Any]:
        return {"node": self.get_name(), "run_info": self.run_info,
                "topics": {t: s.as_dict() for t, s in sorted(self.stats.items())}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", action="append", default=[], help="a vehicle name (repeatable)")
    parser.add_argument("--discover", action="store_true", help="subscribe to sensor topics as they appear")
    parser.add_argument("--duration", type=float, default=0.0, help="stop after this many wall seconds")
    parser.add_argument("--summary", help="write the per-topic summary (JSON) here")
    args = parser.parse_args(argv)
    rclpy.init()  # rclpy's own handlers: Ctrl-C / SIGTERM shut the context down, spin returns
    node = SensorSubscriber(args.vehicle, args.discover)
    if args.duration > 0:
        threading.Timer(args.duration, rclpy.try_shutdown).start()
    print(f"{node.get_name()}: spinning", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    summary = node.summary()
    text = json.dumps(summary, indent=1, sort_keys=True)
    if args.summary:
        with open(args.summary, "w", encoding="utf-8") as fh:
            fh.write(text)
    for topic, s in summary["topics"].items():
        print(f"{topic:42s} {s['samples']:6d} samples  max gap {s['max_gap_s'] * 1e3:7.2f} ms  "
              f"lead over /clock {s['max_lead_s'] * 1e3:6.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
