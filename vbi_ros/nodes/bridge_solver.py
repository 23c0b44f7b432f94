"""bridge_solver node: advances the coupled bridge–vehicle event and publishes its sensors.

Thin adapter: parameters -> engine config (:class:`~vbi_ros.live.event.LiveEvent`) -> step ->
publish. A wall timer drives the stepping: each tick advances sim time to ``rtf`` × the wall
time elapsed (``rtf = 0``: as fast as the subscribers acknowledge, nothing lost), one
``publish_period`` batch at a time, and publishes every sample with its sim-time stamp and
``/clock`` after each batch. Vehicles arrive as JSON on the traffic inject topic.

Parameters (validated; bad values are rejected with a clear reason):
  scenario (string, required) · sensors (string, catalogue YAML; default msgs_config) ·
  rtf (double >= 0, default 1.0) · duration (double >= 0 s of sim time; 0 = until stopped) ·
  noise (bool, true) · seed (int, 0) · scenario_vehicles (bool, true: start with the scenario's
  vehicles) · wait_for_vehicles (int, 0: wait for that many injections before t = 0) ·
  wait_for_subscribers (int, 0: wait until that many subscriptions are matched, summed over
  the published topics) · wait_for_all_topics (int, 0: wait until every bridge topic has that
  many subscribers, and hold each vehicle that joins later until its topics have them too, at
  most 5 s; the launcher sets 1 when recording) · leave_distance (double, 10 m past the bridge) · publish_period
  (double s; 0 = catalogue).
"""

from __future__ import annotations

import json
import queue
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import vbi_ros.nodes  # noqa: F401  (loopback DDS discovery by default)

import rclpy
from pydantic import TypeAdapter, ValidationError
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from vbi_ros.bag.timesource import encode_clock
from vbi_ros.errors import SolverError, VbiError
from vbi_ros.launch.single_process import run_standalone
from vbi_ros.live.event import LiveBatch, LiveEvent
from vbi_ros.live.heap import release_free_heap
from vbi_ros.nodes import messages
from vbi_ros.nodes.qos import profile
from vbi_ros.nodes.serialize import ImuEncoder, bridge_imu_encoder, encode_channels, vehicle_imu_encoder
from vbi_ros.nodes.ros_support import declare_bool, declare_float, declare_int, declare_str
from vbi_ros.scenario import build_config, load_scenario
from vbi_ros.scenario.build import vehicle_entry
from vbi_ros.scenario.load import format_validation_error
from vbi_ros.scenario.vehicles import VehicleParameters
from vbi_ros.sensors.catalogue import Catalogue, load_catalogue
from vbi_ros.sensors.stream import Samples

NODE_NAME = "bridge_solver"
IMU_TYPE = "sensor_msgs/msg/Imu"
ACK_WINDOW = 400
"""Messages a publisher may have in flight (of its 1000-deep history) before waiting for acks."""
MATCH_GRACE_S = 1.0
"""Wall seconds between the subscriber counts being reached and t = 0 (see ``_tick``)."""
JOIN_WAIT_S = 5.0
"""Wall seconds a joining vehicle waits for subscribers on its topics (``wait_for_all_topics``)."""
HEAP_TRIM_PERIOD_S = 60.0
"""Wall seconds between returns of freed heap memory to the OS (long streams)."""
RETIRE_TIMEOUT_S = 10.0
"""Wall seconds a departed vehicle's publishers wait for acknowledgements before destruction."""
_VEHICLE_ADAPTER: TypeAdapter[Any] = TypeAdapter(VehicleParameters)


class BridgeSolver(Node):
    """The bridge_solver ROS 2 node (see the module docstring)."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        scenario = declare_str(self, "scenario", "", "scenario YAML file")
        sensors = declare_str(self, "sensors", "", "topic/sensor catalogue YAML ('' = msgs_config)")
        self.rtf = declare_float(self, "rtf", 1.0, "real-time factor (0 = as fast as possible)")
        self.duration = declare_float(self, "duration", 0.0, "sim seconds to run (0 = until stopped)")
        noise = declare_bool(self, "noise", True, "add sensor noise")
        seed = declare_int(self, "seed", 0, "master seed of the sensor noise")
        scenario_vehicles = declare_bool(self, "scenario_vehicles", True, "start with the scenario's vehicles")
        self.wait_for_vehicles = declare_int(self, "wait_for_vehicles", 0, "injections to wait for before t = 0")
        self.wait_for_subscribers = declare_int(self, "wait_for_subscribers", 0,
                                                "matched subscriptions (all topics) to wait for before t = 0")
        self.wait_for_all_topics = declare_int(self, "wait_for_all_topics", 0,
                                               "subscribers every published topic needs before t = 0 "
                                               "(1 with a recorder attached)")
        leave = declare_float(self, "leave_distance", 10.0, "m past the bridge at which vehicles leave")
        period = declare_float(self, "publish_period", 0.0, "s of sim time per publication (0 = catalogue)")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if not scenario:
            raise VbiError("parameter scenario: required (path of a scenario YAML file)")
        loaded = load_scenario(scenario)
        config = build_config(loaded)
        if not scenario_vehicles:
            config = replace(config, vehicles=())
        self.catalogue: Catalogue = load_catalogue(sensors or None)
        self.event = LiveEvent(config, self.catalogue, seed=seed, noise=noise, leave_distance=leave)
        self.bridge_length = config.beam.length
        self.dt = config.options.dt
        self.period = period or self.catalogue.publish_period
        self.steps_per_batch = max(1, int(round(self.period / self.dt)))
        self._inbox: queue.Queue[str] = queue.Queue()
        self._rejected = 0
        self._last_error = ""
        self._late = 0
        self._since_ack = 0
        self._started_wall: float | None = None
        self._finished = False
        self._stopped_wall: float | None = None  # monotonic time the run ended
        self._run_started_wall: float | None = None  # monotonic time of t = 0 (pacing restarts aside)
        self._gate_since: dict[str, float] = {}  # vehicle -> monotonic time it started waiting
        self._gave_up: set[str] = set()  # vehicles that waited JOIN_WAIT_S and joined anyway
        self._ready_since = 0.0  # monotonic time the start conditions were first all met
        self._next_marker = (0.0, 0.0)  # (sim s, monotonic s) before which no markers go out
        self._sent = 0  # messages published on the stream topics (all but /diagnostics)
        self.exit_status = 0
        self._make_publishers()
        for entry in config.vehicles:
            self._vehicle_publishers(entry.name)
        # Most messages one publisher can get per batch (Imu: one per sample).
        # Most messages one publisher gets per batch: one per sample for Imu topics, one
        # message per batch for batched (JointTrajectory) topics.
        imu_rates = [g.rate for g in (self.catalogue.bridge.accelerometers, self.catalogue.vehicles.imu)
                     if g.type == IMU_TYPE]
        self._max_per_batch = max(1, int(max(imu_rates, default=0.0) * self.steps_per_batch * self.dt) + 1)
        cat = self.catalogue
        self.create_subscription(String, cat.traffic.inject.topic, self._on_inject,
                                 profile(cat.traffic.inject.qos))
        self._diag_timer = self.create_timer(cat.diagnostics.period_wall, self._publish_diagnostics)
        self._tick_timer = self.create_timer(0.005 if self.rtf > 0 else 0.0, self._tick)
        # Freed batch arrays would otherwise keep the resident set creeping up over hours.
        self._heap_timer = self.create_timer(HEAP_TRIM_PERIOD_S, release_free_heap)
        self._diag_last = (time.monotonic(), 0.0)
        self.get_logger().info(  # type: ignore[no-untyped-call]
            f"{loaded.scenario.name}: dt {self.dt:g} s, {self.steps_per_batch} steps per publication, "
            f"rtf {self.rtf:g}, {len(config.vehicles)} scenario vehicles")

    # ------------------------------------------------------------------ set-up
    def _make_publishers(self) -> None:
        cat = self.catalogue
        br = cat.bridge
        self._clock_pub = self.create_publisher(messages.Clock, cat.clock.topic, profile(cat.clock.qos))
        self._pubs: dict[str, Any] = {}
        self._imu_encoders: dict[str, ImuEncoder] = {}
        for group, spec in (("accelerometers", br.accelerometers), ("strain_gauges", br.strain_gauges),
                            ("displacements", br.displacements)):
            if not spec.sensors:
                continue
            if spec.type == IMU_TYPE:
                for s in spec.sensors:
                    self._pubs[f"{group}/{s.id}"] = self.create_publisher(
                        messages.Imu, spec.topic.format(id=s.id), profile(spec.qos))
                    self._imu_encoders[f"{group}/{s.id}"] = bridge_imu_encoder(spec, s.id)
            else:
                self._pubs[group] = self.create_publisher(
                    messages.JointTrajectory, spec.topic.format(id=group), profile(spec.qos))
        gt = cat.ground_truth
        self._pubs["bridge_shape"] = self.create_publisher(messages.JointTrajectory, gt.bridge_shape.topic,
                                                          profile(gt.bridge_shape.qos))
        self._pubs["markers"] = self.create_publisher(messages.MarkerArray, gt.markers.topic, profile(gt.markers.qos))
        self._pubs["vehicle_list"] = self.create_publisher(String, gt.vehicles_list.topic,
                                                          profile(gt.vehicles_list.qos))
        ad = br.axle_detectors
        if ad.sensors:
            self._pubs["axle_detectors"] = self.create_publisher(String, ad.topic, profile(ad.qos))
        self._diag_pub = self.create_publisher(messages.DiagnosticArray, cat.diagnostics.topic,
                                           profile(cat.diagnostics.qos))
        # Per vehicle name, created when the vehicle is queued (so subscribers, e.g. a
        # recorder, can match them before it joins) and destroyed when it leaves.
        self._vehicle_pubs: dict[str, dict[str, Any]] = {}
        # Publishers of vehicles that left, with the wall deadline for their destruction:
        # destroying a reliable writer before its readers have acknowledged its last samples
        # would lose them, so they are destroyed once acknowledged (or at the deadline).
        self._retiring: list[tuple[float, list[Any]]] = []
        self._vehicle_names: dict[int, str] = {}

    def _vehicle_publishers(self, name: str) -> None:
        if name in self._vehicle_pubs:
            return
        v = self.catalogue.vehicles
        gt = self.catalogue.ground_truth.vehicle_state
        imu_type = messages.Imu if v.imu.type == IMU_TYPE else messages.JointTrajectory
        if v.imu.type == IMU_TYPE:
            self._imu_encoders[f"vehicle/{name}"] = vehicle_imu_encoder(v.imu, name)
        self._vehicle_pubs[name] = {
            "imu": self.create_publisher(imu_type, v.imu.topic.format(name=name), profile(v.imu.qos)),
            "axle_accelerometers": self.create_publisher(
                messages.JointTrajectory, v.axle_accelerometers.topic.format(name=name),
                profile(v.axle_accelerometers.qos)),
            "vehicle_state": self.create_publisher(messages.JointTrajectory, gt.topic.format(name=name),
                                                   profile(gt.qos)),
        }

    # ------------------------------------------------------------------ callbacks
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == "rtf":
                value = p.value
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < 1e9:
                    return SetParametersResult(successful=False, reason=f"rtf = {value!r}: must be a number >= 0")
            elif p.name == "duration":
                value = p.value
                if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                    return SetParametersResult(successful=False,
                                               reason=f"duration = {value!r}: must be a number >= 0 s")
            elif p.name in ("scenario", "sensors", "seed", "noise", "scenario_vehicles", "publish_period",
                            "leave_distance", "wait_for_vehicles") and self._started_wall is not None:
                return SetParametersResult(successful=False, reason=f"{p.name} cannot change while running")
        for p in params:
            if p.name == "rtf":
                self.rtf = float(p.value)
                self._restart_pacing()
            elif p.name == "duration":
                self.duration = float(p.value)
        return SetParametersResult(successful=True)

    def _restart_pacing(self) -> None:
        if self._started_wall is not None:
            self._started_wall = time.monotonic()
            self._pace_origin = self.event.t

    def _on_inject(self, msg: String) -> None:
        self._inbox.put(msg.data)

    def _reject(self, why: str) -> None:
        self._rejected += 1
        self._last_error = why
        self.get_logger().error(  # type: ignore[no-untyped-call]
            f"vehicle injection rejected: {why}")

    def _drain_inbox(self) -> None:
        while True:
            try:
                raw = self._inbox.get_nowait()
            except queue.Empty:
                return
            try:
                payload = json.loads(raw)
                if not isinstance(payload, dict) or "vehicle" not in payload:
                    raise VbiError("expected a JSON object {\"vehicle\": {...}, \"start_time\": s}")
                start_time = float(payload.get("start_time", self.event.t))
                vehicle = _VEHICLE_ADAPTER.validate_python(payload["vehicle"])
                entry = vehicle_entry(vehicle, self.event.vehicles_in_event + self.event.pending,
                                      self.bridge_length)
                self.event.queue(entry, start_time)
                self._vehicle_publishers(entry.name)
            except ValidationError as exc:
                self._reject(format_validation_error(exc, "vehicle"))
            except (VbiError, ValueError, TypeError) as exc:
                self._reject(str(exc))

    def _tick(self) -> None:
        if self._retiring:
            self._destroy_retired()
        if self._finished:
            return
        self._drain_inbox()
        if self._started_wall is None:
            ready = (self.event.pending >= self.wait_for_vehicles
                     and (not self.wait_for_subscribers
                          or self._subscriber_count() >= self.wait_for_subscribers)
                     and (not self.wait_for_all_topics
                          or min(p.get_subscription_count() for p in self._all_stream_pubs())
                          >= self.wait_for_all_topics))
            if not ready:
                self._ready_since = 0.0
                return
            if self.wait_for_subscribers or self.wait_for_all_topics:
                # Discovery is not symmetric: a reader we count as matched may not have matched
                # us yet and would drop what we send now (volatile QoS never resends it).
                now = time.monotonic()
                self._ready_since = self._ready_since or now
                if now - self._ready_since < MATCH_GRACE_S:
                    return
            self._publish(self.event.start())
            self._started_wall = self._run_started_wall = time.monotonic()
            self._pace_origin = 0.0
            self._publish_clock()
            return
        try:
            if self.rtf > 0:
                target = self._pace_origin + (time.monotonic() - self._started_wall) * self.rtf
                batches = 0
                while self.event.t + 0.5 * self.dt < target and not self._finished:
                    if not self._run_batch():
                        break
                    batches += 1
                    if batches >= 50:  # stay responsive; fall behind visibly
                        self._late += 1
                        break
            else:
                # As fast as possible: several batches per tick keeps executor overhead low.
                end = time.monotonic() + 0.02
                while not self._finished and time.monotonic() < end:
                    if not self._run_batch():
                        break
                    self._wait_for_acks()
        except SolverError as exc:
            self.get_logger().error(  # type: ignore[no-untyped-call]
            f"solver stopped: {exc}")
            self._last_error = str(exc)
            self.exit_status = 1
            self._end_run()
            self._publish_diagnostics()

    def _run_batch(self) -> bool:
        """Advance and publish one batch; False if it has to wait (see :meth:`_joiners_heard`)."""
        n = self.steps_per_batch
        if self.duration > 0:
            remaining = int(round((self.duration - self.event.t) / self.dt))
            if remaining <= 0:
                self._end_run()
                return False
            n = min(n, remaining)
        if self.wait_for_all_topics and not self._joiners_heard():
            time.sleep(0.005)  # held for a subscriber's discovery: do not spin the core it needs
            return False
        batch = self.event.advance(n)
        self._publish(batch)
        self._publish_clock()
        if self.duration > 0 and self.event.t >= self.duration - 0.5 * self.dt:
            self._end_run()
        return True

    def _joiners_heard(self) -> bool:
        """With ``wait_for_all_topics``: whether every vehicle that joins in the next batch has
        that many subscribers on each of its topics (a recorder discovers a vehicle's topics
        some time after it is queued; streaming it before would lose its first samples). A
        vehicle waits at most :data:`JOIN_WAIT_S` wall seconds, then joins anyway (counted late)."""
        now = time.monotonic()
        waiting = False
        for name in self.event.queued_before(self.event.t):  # what advance() joins first
            pubs = self._vehicle_pubs.get(name, {})
            if all(p.get_subscription_count() >= self.wait_for_all_topics for p in pubs.values()):
                continue
            since = self._gate_since.setdefault(name, now)
            if now - since < JOIN_WAIT_S:
                waiting = True
            elif name not in self._gave_up:
                self._gave_up.add(name)
                self._late += 1
                self.get_logger().warn(  # type: ignore[no-untyped-call]
                    f"vehicle {name} joins without subscribers on all its topics after {JOIN_WAIT_S:g} s")
        if waiting:
            return False
        if self._gate_since:  # held: the wait is not lag, restart the pacing from here
            self._gate_since.clear()
            self._gave_up.clear()
            self._restart_pacing()
        return True

    def _end_run(self) -> None:
        self._finished = True
        if self._stopped_wall is None:
            self._stopped_wall = time.monotonic()

    def _all_stream_pubs(self) -> list[Any]:
        """Every publisher: the bridge's, those of the vehicles queued or in the event, and
        those of departed vehicles not yet destroyed."""
        return [*self._pubs.values(), self._clock_pub, self._diag_pub,
                *(p for pubs in self._vehicle_pubs.values() for p in pubs.values()),
                *(p for _, pubs in self._retiring for p in pubs)]

    def _subscriber_count(self) -> int:
        return sum(p.get_subscription_count() for p in self._all_stream_pubs())

    def _wait_for_acks(self) -> None:
        """Back-pressure for ``rtf = 0``: before a reliable publisher's history (depth 1000)
        could overflow, wait until its subscribers have acknowledged everything."""
        self._since_ack += 1
        if self._since_ack * self._max_per_batch < ACK_WINDOW:
            return
        self._since_ack = 0
        for pub in self._all_stream_pubs():
            if pub.get_subscription_count() > 0 and not pub.wait_for_all_acked(Duration(seconds=10.0)):
                self._late += 1

    # ------------------------------------------------------------------ publishing
    def _publish(self, batch: LiveBatch) -> None:
        for rec in batch.joined:
            self._vehicle_publishers(rec.name)
            self._vehicle_names[rec.vehicle_id] = rec.name
            self._send(self._pubs["vehicle_list"], messages.json_string(rec.as_dict()))
        cat = self.catalogue
        for samples in batch.bridge:
            if samples.t.size == 0:
                continue
            if samples.group == "bridge_shape":
                self._send(self._pubs["bridge_shape"], encode_channels("bridge", samples.channels, samples.t,
                                                                   samples.values))
                self._publish_markers(batch, samples)
                continue
            spec = getattr(cat.bridge, samples.group)
            if spec.type == IMU_TYPE:
                for c, sid in enumerate(samples.channels):
                    key = f"{samples.group}/{sid}"
                    self._send_all(self._pubs[key], self._imu_encoders[key].encode(samples.t, samples.values[:, c]))
            else:
                self._send(self._pubs[samples.group], encode_channels(samples.group, samples.channels,
                                                                  samples.t, samples.values))
        for vid, groups in batch.vehicles.items():
            name = self._vehicle_names.get(vid, "")
            pubs = self._vehicle_pubs.get(name)
            if pubs is None:
                continue
            for samples in groups:
                if samples.t.size == 0:
                    continue
                if samples.group == "imu" and cat.vehicles.imu.type == IMU_TYPE:
                    encoder = self._imu_encoders[f"vehicle/{name}"]
                    self._send_all(pubs["imu"], encoder.encode(samples.t, samples.values[:, 0], samples.values[:, 1]))
                else:
                    self._send(pubs[samples.group], encode_channels(f"{name}/{samples.group}", samples.channels,
                                                                samples.t, samples.values))
        if "axle_detectors" in self._pubs:
            for event in batch.axle_events:  # one JSON String per wheel crossing
                self._send(self._pubs["axle_detectors"], String(data=event.to_json()))
        for rec in batch.left:
            self._vehicle_names.pop(rec.vehicle_id, None)
            self._imu_encoders.pop(f"vehicle/{rec.name}", None)
            retired = list(self._vehicle_pubs.pop(rec.name, {}).values())
            if retired:
                self._retiring.append((time.monotonic() + RETIRE_TIMEOUT_S, retired))

    def _destroy_retired(self) -> None:
        """Destroy the publishers of departed vehicles whose samples are all acknowledged."""
        keep = []
        now = time.monotonic()
        for deadline, pubs in self._retiring:
            if now >= deadline or all(
                    p.wait_for_all_acked(Duration(seconds=0)) for p in pubs):
                for pub in pubs:
                    self.destroy_publisher(pub)
            else:
                keep.append((deadline, pubs))
        self._retiring = keep

    def _send(self, publisher: Any, msg: Any) -> None:
        publisher.publish(msg)
        self._sent += 1

    def _send_all(self, publisher: Any, raws: list[bytes]) -> None:
        publish = publisher.publish
        for raw in raws:
            publish(raw)
        self._sent += len(raws)

    def _publish_clock(self) -> None:
        self._send(self._clock_pub, encode_clock(messages.to_ns(self.event.t)))

    def _publish_markers(self, batch: LiveBatch, shape: Samples) -> None:
        """The scene at the batch's last shape sample, at the markers' sim rate and at most
        ``max_wall_rate`` per wall second."""
        spec = self.catalogue.ground_truth.markers
        t, now = float(shape.t[-1]), time.monotonic()
        next_sim, next_wall = self._next_marker
        if t < next_sim - 1e-9 or now < next_wall:
            return
        self._next_marker = (t + 1.0 / spec.rate,
                             now + 1.0 / spec.max_wall_rate if spec.max_wall_rate > 0 else 0.0)
        scale = spec.deflection_scale
        vehicles = []
        for vid, vb in batch.states.vehicles.items():
            st = next((s for s in self.event.stepper.vehicles if s.vehicle_id == vid), None)
            if st is None:
                continue
            vehicles.append((st.name, vb.wheel_x[-1], vb.wheel_profile[-1]))
        self._send(self._pubs["markers"], messages.markers(float(shape.t[-1]), self.event.beam.node_x,
                                                      shape.values[-1], scale, vehicles))

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        last_wall, last_sim = self._diag_last
        achieved = (self.event.t - last_sim) / (now - last_wall) if now > last_wall else 0.0
        self._diag_last = (now, self.event.t)
        # Wall seconds from t = 0 to now, or to the end of the run once it has ended.
        running = 0.0 if self._run_started_wall is None else (self._stopped_wall or now) - self._run_started_wall
        level = 2 if self.exit_status else (1 if self._rejected or self._late else 0)
        message = self._last_error or ("running" if self._started_wall is not None else "waiting for vehicles")
        self._diag_pub.publish(messages.diagnostics(self.event.t, NODE_NAME, level, message, {
            "sim_time": f"{self.event.t:.6f}",
            "rtf_target": self.rtf,
            "rtf_achieved": f"{achieved:.3f}",
            "wall_time_running": f"{running:.6f}",
            "steps": self.event.stepper.step_index,
            "vehicles_in_event": self.event.vehicles_in_event,
            "vehicles_on_bridge": self.event.vehicles_on_bridge(),
            "vehicles_pending": self.event.pending,
            "late_ticks": self._late,
            "rejected_injections": self._rejected,
            "dropped_samples": 0,
            "messages_published": self._sent,
        }))

    @property
    def finished(self) -> bool:
        return self._finished

    def finish(self) -> int:
        """Publish the final diagnostics and wait (up to 5 s) until every matched subscriber
        has acknowledged what was published, so nothing is lost when the process exits."""
        self._publish_diagnostics()
        # Discovery is not symmetric: a reader we count as matched may not have matched us
        # yet, and would then ignore our data. Give such late matches a moment first.
        time.sleep(MATCH_GRACE_S)
        deadline = time.monotonic() + 5.0
        for pub in self._all_stream_pubs():
            left = deadline - time.monotonic()
            if left > 0 and pub.get_subscription_count() > 0:
                pub.wait_for_all_acked(Duration(seconds=left))
        return self.exit_status


def make_node(args: Sequence[str] | None = None, context: Any = None) -> BridgeSolver:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return BridgeSolver(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until ``duration`` is reached, SIGINT/SIGTERM, or a solver error."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
