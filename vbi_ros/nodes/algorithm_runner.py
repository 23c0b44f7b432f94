"""algorithm_runner node: runs a monitoring algorithm live on the bridge_solver's topics.

Subscribes to the catalogue's bridge sensor topics and the axle detections, and to each
vehicle's IMU, axle-acceleration and odometry topics — those among the algorithm's ``requires``
and ``uses`` (all when it declares neither) — and always to the ground truth (vehicle list,
axle truth). Vehicle topics: the scenario's vehicles' from the start, every other vehicle's as
soon as its topics are in the ROS graph (bridge_solver creates them when the vehicle is queued
and holds its first samples until a waited-for node that follows vehicles has subscribed, so
nothing is lost; :mod:`vbi_ros.live.gate`) or it is announced on the vehicle list.
Messages are decoded exactly as for bags (:mod:`vbi_ros.algorithms.decode`) and fed to
the algorithm through the :class:`~vbi_ros.algorithms.runner.Harness` (failures are logged and
published, the node carries on). New results are published as JSON ``std_msgs/String`` on
``/algorithm/results`` (one message per result, latched), failures as
``{"kind": "failure", ...}`` on the same topic.

Parameters: algorithm (string, required: ``bwim``, ``driveby`` or ``module:Class``) ·
params (string: YAML/JSON mapping of algorithm parameters, inline or a file path) ·
scenario (string: scenario YAML of the bridge model) · sensors (string: catalogue YAML) ·
results_topic (string, ``/algorithm/results``) · output (string: write RESULTS.json at shutdown) ·
poll_period (double s of wall time, 0.2).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import vbi_ros.nodes  # noqa: F401  (loopback DDS discovery by default)

# isort: split
import yaml
from rclpy.node import Node
from std_msgs.msg import String

from vbi_ros.algorithms.base import Requirement
from vbi_ros.algorithms.decode import VEHICLE_KINDS, MessageDecoder, SampleBatcher, TopicKind, TopicRoute, VehicleItem
from vbi_ros.algorithms.runner import Harness, context_for, healthy_model, load_algorithm, requirement_of_group
from vbi_ros.errors import VbiError
from vbi_ros.io.atomic import write_json_atomic
from vbi_ros.nodes.qos import profile
from vbi_ros.nodes.ros_support import declare_clock_epoch, declare_float, declare_str, import_message_type, wall_timer
from vbi_ros.nodes.simclock import poll_sim_time
from vbi_ros.nodes.standalone import run_standalone
from vbi_ros.scenario import load_scenario
from vbi_ros.scenario.build import vehicle_entry
from vbi_ros.sensors.axle_detectors import AxleDetection, AxleEvent
from vbi_ros.sensors.catalogue import load_catalogue
from vbi_ros.sensors.stream import Samples
from vbi_ros.sensors.vehicle_streams import shared_topics

NODE_NAME = "algorithm_runner"
LATE_START_S = 0.1
"""A first sensor sample later than this [s of sim time] means the runner missed the start."""
RESULTS_TOPIC = "/algorithm/results"
GRAPH_PERIOD_S = 0.25
"""Wall seconds between looks at the ROS graph for new vehicles' topics."""


def _scenario_epoch(text: str) -> str | None:
    data = yaml.safe_load(text)
    clock = data.get("clock") if isinstance(data, dict) else None
    epoch = clock.get("epoch") if isinstance(clock, dict) else None
    return str(epoch) if epoch is not None else None


def _params(text: str) -> dict[str, Any]:
    if not text:
        return {}
    p = Path(text)
    data = yaml.safe_load(p.read_text(encoding="utf-8")) if p.is_file() else yaml.safe_load(text)
    if not isinstance(data, dict):
        raise VbiError(f"parameter params = {text!r}: expected a mapping (inline YAML or a file)")
    return data


class AlgorithmRunner(Node):
    """The algorithm_runner ROS 2 node (see the module docstring)."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        poll_sim_time(self)
        algorithm = declare_str(self, "algorithm", "", "bwim | driveby | module:Class")
        params = declare_str(self, "params", "", "algorithm parameters (YAML mapping or file)")
        scenario = declare_str(self, "scenario", "", "scenario YAML of the simulated run (clock epoch; the model "
                               "when it has no bridge.damage)")
        model_scenario = declare_str(self, "model_scenario", "", "scenario YAML of the healthy bridge model the "
                                     "algorithm gets ('' = scenario; required when it has bridge.damage)")
        sensors = declare_str(self, "sensors", "", "topic/sensor catalogue YAML ('' = msgs_config)")
        topic = declare_str(self, "results_topic", RESULTS_TOPIC, "where results are published")
        self.output = declare_str(self, "output", "", "RESULTS.json written at shutdown ('' = none)")
        period = declare_float(self, "poll_period", 0.2, "s of wall time between result polls")
        if not algorithm:
            raise VbiError("parameter algorithm: required (bwim, driveby or module:Class)")
        if not scenario:
            raise VbiError("parameter scenario: required (the bridge model's scenario YAML)")
        self.catalogue = load_catalogue(sensors or None)
        scenario_text = Path(scenario).read_text(encoding="utf-8")
        beam = healthy_model(scenario_text, scenario, model_scenario or None)  # never the damaged model
        self.epoch_ns = declare_clock_epoch(self, _scenario_epoch(scenario_text))
        self._scenario = scenario
        self.algorithm_name = algorithm
        self.harness = Harness(load_algorithm(algorithm, _params(params)), context_for(self.catalogue, beam, "live"),
                               algorithm)
        self.decoder = MessageDecoder(self.catalogue, self.epoch_ns)
        self._vehicles: list[dict[str, Any]] = []  # ground truth: the vehicle list records
        self._first_t: float | None = None
        self._last_t: float | None = None
        self._samples = 0
        self.batcher = SampleBatcher(block=64)
        self._reported_failures = 0
        self._pub = self.create_publisher(String, topic, profile("latched"))
        self._subs: dict[str, Any] = {}
        cat = self.catalogue
        self._shared = shared_topics(cat)
        static = [(t, r) for t, r in self.decoder._static.items()]  # noqa: SLF001 - same package family
        types = {TopicKind.BRIDGE_CHANNELS: "trajectory_msgs/msg/JointTrajectory",
                 TopicKind.BRIDGE_IMU: "sensor_msgs/msg/Imu", TopicKind.AXLE_EVENTS: "std_msgs/msg/String",
                 TopicKind.AXLE_TRUTH: "std_msgs/msg/String",
                 TopicKind.VEHICLE_LIST: "std_msgs/msg/String"}
        qos = {TopicKind.AXLE_EVENTS: cat.bridge.axle_detectors.qos,
               TopicKind.AXLE_TRUTH: cat.ground_truth.axle_detections.qos,
               TopicKind.VEHICLE_LIST: cat.ground_truth.vehicles_list.qos}
        for name, route in static:
            if self._streamed(route):
                self._subscribe(name, types[route.kind], route, qos.get(route.kind, "sensor_stream"))
        loaded = load_scenario(scenario)
        length = loaded.scenario.bridge.length
        for i, vehicle in enumerate(loaded.scenario.vehicles):  # they may join at t = 0
            self._follow(vehicle_entry(vehicle, i, length).name)
        self._follow("")  # the shared vehicle topics, if any: subscribed before t = 0
        wall_timer(self, period, self._poll)
        wall_timer(self, GRAPH_PERIOD_S, self._discover)
        self._log().info(f"{algorithm}: listening on {len(self._subs)} topics, results on {topic}")

    def _log(self) -> Any:
        return self.get_logger()  # type: ignore[no-untyped-call]

    def _streamed(self, route: TopicRoute) -> bool:
        """Whether a bridge topic is subscribed: a sensor group or the axle detectors only if
        the algorithm's ``requires``/``uses`` name it (all when it declares neither); the
        ground truth (vehicle list, axle truth) always — the results file needs it."""
        wanted = self.harness.streamed
        if wanted is None or route.kind in (TopicKind.AXLE_TRUTH, TopicKind.VEHICLE_LIST):
            return True
        if route.kind == TopicKind.AXLE_EVENTS:
            return Requirement.AXLE_DETECTORS.value in wanted
        return requirement_of_group(route.group) in wanted

    def _subscribe(self, topic: str, type_name: str, route: TopicRoute, qos: str) -> None:
        if topic in self._subs:
            return
        cls = import_message_type(type_name)

        def callback(msg: Any, r: TopicRoute = route) -> None:
            self._on_message(r, msg)

        self._subs[topic] = self.create_subscription(cls, topic, callback, profile(qos))

    def _on_message(self, route: TopicRoute, msg: Any) -> None:
        try:
            items = self.decoder.decode(route, msg)
        except (ValueError, TypeError) as exc:
            self._log().error(f"undecodable message ({route.kind.value}): {exc}")
            return
        for it in items:
            if isinstance(it, VehicleItem):
                self._vehicles.append(dict(it.record))
                self._on_vehicle(it.record)
            elif isinstance(it, AxleDetection):
                self._push(self.batcher.flush())
                self.harness.axle_detection(it)
            elif isinstance(it, AxleEvent):
                self.harness.axle_truth(it)
            elif it.t.size == 0:
                continue
            elif it.t.size == 1:
                self._push(self.batcher.add(it))
            else:
                self._push([it])

    def _push(self, items: Sequence[Samples]) -> None:
        for it in items:
            if it.t.size:
                first, last = float(it.t[0]), float(it.t[-1])
                self._first_t = first if self._first_t is None else min(self._first_t, first)
                self._last_t = last if self._last_t is None else max(self._last_t, last)
                self._samples += int(it.t.size)
            self.harness.samples(it.group, it.channels, it.t, it.values)

    def _on_vehicle(self, record: dict[str, Any]) -> None:
        name = str(record.get("name", ""))
        if name:
            self._follow(name)

    def _discover(self) -> None:
        """Follow the vehicles whose topics have appeared in the graph."""
        for topic, _types in self.get_topic_names_and_types():
            if topic in self._subs:
                continue
            route = self.decoder.route(topic)
            if route is not None and route.kind in VEHICLE_KINDS:
                self._follow(route.group)

    def _follow(self, name: str) -> None:
        """Subscribe to vehicle ``name``'s IMU, axle-acceleration and odometry topics (name "":
        the shared ones, :mod:`vbi_ros.sensors.vehicle_streams`), those
        the algorithm is streamed (its ``requires`` and ``uses``; all if it declares neither):
        a vehicle topic followed holds the joins of later vehicles until it is subscribed."""
        v = self.catalogue.vehicles
        imu_type = ("sensor_msgs/msg/Imu" if v.imu.type == "sensor_msgs/msg/Imu"
                    else "trajectory_msgs/msg/JointTrajectory")
        topics = self.decoder.vehicle_topics(name)
        wanted = self.harness.streamed
        for kind, type_name, qos, requirement in (
                (TopicKind.VEHICLE_IMU, imu_type, v.imu.qos, Requirement.VEHICLE_IMU),
                (TopicKind.VEHICLE_AXLES, "trajectory_msgs/msg/JointTrajectory", v.axle_accelerometers.qos,
                 Requirement.VEHICLE_AXLES),
                (TopicKind.VEHICLE_ODOMETRY, v.odometry.type, v.odometry.qos, Requirement.VEHICLE_ODOMETRY)):
            if (name or topics[kind] in self._shared) and (wanted is None or requirement.value in wanted):
                self._subscribe(topics[kind], type_name, self.decoder.vehicle_route(kind, name), qos)

    def _publish_new(self) -> None:
        for r in self.harness.collect():
            self._pub.publish(String(data=json.dumps(r, sort_keys=True)))
        for f in self.harness.failures[self._reported_failures:]:
            self._log().error(f"algorithm failed in {f.stage} at t = {f.t} (vehicles {list(f.vehicles)}): "
                                    f"{f.message}")
            self._pub.publish(String(data=json.dumps({"kind": "failure", **f.as_dict()}, sort_keys=True)))
        self._reported_failures = len(self.harness.failures)

    def _poll(self) -> None:
        self._push(self.batcher.flush())
        self._publish_new()

    def finish(self) -> int:
        """Flush, let the algorithm finish, publish the last results and write ``output`` with
        the source description and the ground truth (what ``vbi-ros score`` needs)."""
        self._push(self.batcher.flush())
        report = self.harness.finish()
        self._publish_new()
        late = LATE_START_S
        if self._samples == 0:
            self._log().warn("received no sensor samples: the results are empty (was the runner "
                             "started after the simulation? launch it with --algorithm, or wait for it)")
        elif self._first_t is not None and self._first_t > late:
            self._log().warn(f"the first sensor sample is at t = {self._first_t:.3f} s: the results "
                             "miss the start of the run (the runner joined late)")
        if self.output:
            doc = report.as_dict()
            doc["source"] = {"kind": "live", "scenario": self._scenario,
                             "clock_epoch_ns": self.epoch_ns, "samples": self._samples,
                             "first_sample_t": self._first_t, "last_sample_t": self._last_t}
            doc["ground_truth"] = {"vehicles": self._vehicles,
                                   "bridge": {"length": report.context.bridge_length,
                                              "frequencies_hz": list(report.context.frequencies_hz)}}
            write_json_atomic(self.output, doc)
        return 0


def make_node(args: Sequence[str] | None = None, context: Any = None) -> AlgorithmRunner:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return AlgorithmRunner(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; results are finished and written on the way out."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
