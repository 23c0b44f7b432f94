"""traffic node: injects vehicles into bridge_solver and publishes their ground truth.

Modes (parameter ``mode``):
* ``schedule``: the vehicles of the scenario file, all at t = 0 (run bridge_solver with
  ``scenario_vehicles: false`` and ``wait_for_vehicles`` = their number, as the launcher does);
* ``random``: seeded random traffic (:mod:`vbi_ros.traffic.random_traffic`): Poisson arrivals
  per direction (``flow_left_to_right``, ``flow_right_to_left`` [veh/h]), a class mix from the
  vehicle catalogue (``class_mix`` = "car:0.7,rigid_truck_2axle:0.2,..."), truncated-normal
  speeds and payloads, over ``traffic_duration`` s. Vehicles are sent ``lookahead`` s of sim time
  (from ``/clock``) before they are due, so a long stream never piles up.

Every vehicle sent is published as JSON on the ground-truth topic (class, axle spacing, static
axle loads, speed, time its front axle reaches the bridge): what a BWIM algorithm is scored
against. Injections use the JSON form ``{"vehicle": {scenario vehicle entry}, "start_time": s}``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import Any

import vbi_ros.nodes  # noqa: F401  (loopback DDS discovery by default)

# isort: split
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from vbi_ros.bag.timesource import decode_clock
from vbi_ros.errors import ScenarioError, VbiError
from vbi_ros.nodes.polling import PolledGroup, take_all
from vbi_ros.nodes.qos import profile
from vbi_ros.nodes.ros_support import declare_clock_epoch, declare_float, declare_int, declare_str, wall_timer
from vbi_ros.nodes.simclock import poll_sim_time
from vbi_ros.nodes.standalone import run_standalone
from vbi_ros.scenario import load_scenario
from vbi_ros.sensors.catalogue import load_catalogue
from vbi_ros.simtime import stamp_to_t
from vbi_ros.traffic.catalogue import load_catalogue as load_vehicles
from vbi_ros.traffic.defaults import RandomTrafficParameters, injection
from vbi_ros.traffic.random_traffic import TrafficVehicle, generate, to_ground_truth

NODE_NAME = "traffic"


class Traffic(Node):
    """The traffic ROS 2 node (see the module docstring)."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        poll_sim_time(self)
        scenario = declare_str(self, "scenario", "", "scenario YAML file (bridge length, schedule)")
        self.mode = declare_str(self, "mode", "schedule", "schedule | random")
        d = RandomTrafficParameters()
        random = RandomTrafficParameters(
            flow_left_to_right=declare_float(self, "flow_left_to_right", d.flow_left_to_right, "veh/h"),
            flow_right_to_left=declare_float(self, "flow_right_to_left", d.flow_right_to_left, "veh/h"),
            traffic_duration=declare_float(self, "traffic_duration", d.traffic_duration, "s of arrivals",
                                           strictly_positive=True),
            seed=declare_int(self, "seed", d.seed, "random seed"),
            class_mix=declare_str(self, "class_mix", d.class_mix, "class:probability,..."),
            approach=declare_float(self, "approach", d.approach, "m before the bridge at which vehicles appear"),
            min_headway=declare_float(self, "min_headway", d.min_headway, "s between arrivals in one direction"),
            lookahead=declare_float(self, "lookahead", d.lookahead, "s of sim time sent in advance"),
        )
        self.lookahead = random.lookahead
        self.run_token = declare_str(self, "run_token", "", "tag injections with this run token ('' = none)")
        sensors = declare_str(self, "sensors", "", "topic catalogue YAML ('' = msgs_config)")
        if not scenario:
            raise VbiError("parameter scenario: required (path of a scenario YAML file)")
        loaded = load_scenario(scenario)
        self.epoch_ns = declare_clock_epoch(self, loaded.scenario.clock.epoch)
        topics = load_catalogue(sensors or None).traffic
        self._inject = self.create_publisher(String, topics.inject.topic, profile(topics.inject.qos))
        self._truth = self.create_publisher(String, topics.ground_truth.topic, profile(topics.ground_truth.qos))
        self._pending: list[tuple[float, dict[str, Any], dict[str, Any]]] = []
        if self.mode == "schedule":
            for v in loaded.scenario.vehicles:
                entry = v.model_dump(mode="json", exclude_none=True)
                truth = {"name": entry.get("name"), "class_name": entry["model"], "start_time": 0.0,
                         "source": "scenario"}
                self._pending.append((0.0, entry, truth))
        elif self.mode == "random":
            spec = random.spec(loaded.scenario.bridge.length)
            for tv in generate(spec, load_vehicles()):
                self._pending.append(self._random_item(tv))
        else:
            raise ScenarioError(f"parameter mode = {self.mode!r}: must be 'schedule' or 'random'")
        self._pending.sort(key=lambda item: item[0])
        self.sent = 0
        self._t = 0.0
        # Sim time: polled with the send timer, not a callback per tick (at high real-time
        # factors /clock ticks hundreds of times a second; only the latest matters here).
        self._clock_sub = self.create_subscription(Clock, "/clock", lambda _raw: None, profile("clock"),
                                                   raw=True, callback_group=PolledGroup())
        wall_timer(self, 0.05, self._send_due)  # wall time: sim time stands still before t = 0
        self.get_logger().info(  # type: ignore[no-untyped-call]
            f"{self.mode}: {len(self._pending)} vehicles to inject")

    @staticmethod
    def _random_item(tv: TrafficVehicle) -> tuple[float, dict[str, Any], dict[str, Any]]:
        start, entry = injection(tv)
        return start, entry, to_ground_truth(tv)

    def _send_due(self) -> None:
        ticks = take_all(self._clock_sub)
        if ticks:
            self._t = stamp_to_t(decode_clock(ticks[-1][0]), self.epoch_ns)
        while self._pending and self._pending[0][0] <= self._t + self.lookahead:
            start, entry, truth = self._pending.pop(0)
            payload: dict[str, Any] = {"vehicle": entry, "start_time": start}
            if self.run_token:
                payload["run"] = self.run_token
            self._inject.publish(String(data=json.dumps(payload)))
            self._truth.publish(String(data=json.dumps(truth, sort_keys=True, default=float)))
            self.sent += 1

    @property
    def remaining(self) -> int:
        return len(self._pending)


def make_node(args: Sequence[str] | None = None, context: Any = None) -> Traffic:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return Traffic(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Run until SIGINT/SIGTERM (the launcher stops it with the graph)."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
