"""bridge_solver node: advances the coupled bridge–vehicle event and publishes its sensors.

Thin adapter: parameters -> engine config (:class:`~vbi_ros.live.event.LiveEvent`) -> step ->
publish. The engine runs a little ahead of what is published (the sensors' anti-alias filters
need the future); every message is queued with its release time, the time of its last sample
(:mod:`vbi_ros.live.release`). Sim time advances in ``clock.period`` steps (10 ms): for each
step the node publishes ``/clock`` first, then the step's messages, so no message carries a
sample later than the ``/clock`` published before it, and a 200 Hz ``Imu`` topic gets two
messages per step instead of a burst of ten.

The node holds only the ROS surface (parameters, publishers and subscriptions, the graph, logs
and exit statuses); the rules are plain classes of :mod:`vbi_ros.live`, tested without DDS:
:mod:`~vbi_ros.live.outbox` (encoding and queueing), :mod:`~vbi_ros.live.step_plan`,
:mod:`~vbi_ros.live.pacing`, :mod:`~vbi_ros.live.flow`, :mod:`~vbi_ros.live.probes`,
:mod:`~vbi_ros.live.gate`, :mod:`~vbi_ros.live.joins`, :mod:`~vbi_ros.live.markers`,
:mod:`~vbi_ros.live.inbox`, :mod:`~vbi_ros.live.injection`, :mod:`~vbi_ros.live.parameters`,
:mod:`~vbi_ros.live.run_info` and :mod:`~vbi_ros.live.diagnostics`.

How fast sim time advances:

* ``rtf`` > 0: step k goes out at wall time k·period/rtf after t = 0 (at most that fast);
* ``rtf`` = 0: as fast as the subscribers take the data;
* in both, never faster than every reliable subscriber takes it (:mod:`vbi_ros.live.flow`): a
  ``KEEP_LAST`` subscriber (any ``create_subscription(T, topic, cb, 10)``) is kept within 4
  messages per topic of what its executor has confirmed through the node's parameter service,
  and every writer waits for acknowledgements before its 1000-deep history could overflow.
  ``flow_control: acks`` keeps only the latter (real time first; a slow ``KEEP_LAST``
  subscriber may then lose data). Time held back by subscribers shows as ``stalled_s`` in
  ``/diagnostics``.

Start: sim time t = 0 waits (:mod:`vbi_ros.live.gate`) for ``wait_for_vehicles`` injections,
``wait_for_subscribers`` matched subscriptions, and every node named in ``wait_for_nodes`` to be
in the graph with matched subscriptions that have settled; each subscribed node must also have
answered a discovery barrier, so its first message is not lost. A vehicle that joins later is
held until the waited-for nodes that follow vehicles subscribe to its topics (at most 5 s).

End: with ``duration`` the engine runs on until every stream is complete through it, and each
stream ends with its last sample at or before ``duration``; then ``/clock`` = duration.

Stamps are ``clock_epoch`` + sim time (ISO 8601; '' = the scenario's ``clock.epoch``); JSON
ground truth keeps sim seconds. Vehicles arrive as JSON on the traffic inject topic.

Per vehicle: body IMU, axle accelerations, ground-truth state and its own odometry
(``nav_msgs/Odometry`` at the catalogue's rate, the offline paths' noise and seeds); their
publishers are created when the vehicle is queued and destroyed after it left. Wheel lift-off
(:mod:`vbi_ros.live.liftoff`) goes to ``/ground_truth/wheel_liftoff`` as JSON events, is
counted in ``/diagnostics`` and summed up in the log at the end of the run.

Parameters (validated; bad values are rejected with a clear reason):
  scenario (string, required) · sensors (string, catalogue YAML; default msgs_config) ·
  rtf (double >= 0, default 1.0) · duration (double >= 0 s of sim time; 0 = until stopped) ·
  noise (bool, true) · seed (int, 0) · scenario_vehicles (bool, true: start with the scenario's
  vehicles) · wait_for_vehicles (int, 0) · wait_for_subscribers (int, 0: matched subscriptions
  summed over the published topics) · wait_for_nodes (string array: node names) ·
  wait_for_settle (double, 0.5 s) · flow_control (string: subscribers | acks) ·
  leave_distance (double, 10 m past the bridge) · publish_period (double s; 0 = catalogue) ·
  clock_epoch (string).
"""

from __future__ import annotations

import os
import signal
import sys
import time
import uuid
from collections.abc import Sequence
from dataclasses import replace
from enum import Enum
from typing import Any

import vbi_ros.nodes  # noqa: F401  (loopback DDS discovery by default)

# isort: split
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy
from std_msgs.msg import String

from vbi_ros.bag.timesource import encode_clock
from vbi_ros.errors import ParameterError, SolverError, VbiError
from vbi_ros.live import diagnostics, run_info
from vbi_ros.live.event import LiveEvent
from vbi_ros.live.flow import AckWindows, ConsumerKind, ConsumerWindows
from vbi_ros.live.gate import StartGate
from vbi_ros.live.heap import release_free_heap
from vbi_ros.live.inbox import Inbox, admission_refusal, run_refusal
from vbi_ros.live.injection import InjectionLimits, RejectLog, parse_injection
from vbi_ros.live.joins import JoinVerdict, JoinWaits
from vbi_ros.live.markers import WallRateLimit
from vbi_ros.live.outbox import BRIDGE_GROUPS, IMU_TYPE, Outbox, group_topics
from vbi_ros.live.pacing import Hold, RtfPacer, StallClock
from vbi_ros.live.parameters import refusal
from vbi_ros.live.probes import barrier_due, consumer_kinds, send_window_probes, start_candidates
from vbi_ros.live.release import ReleaseQueue
from vbi_ros.live.step_plan import Join, Leave, StepPlanner, Tallied
from vbi_ros.nodes import messages
from vbi_ros.nodes.consumers import ConsumerTracker
from vbi_ros.nodes.qos import profile
from vbi_ros.nodes.ros_support import (
    declare_bool,
    declare_float,
    declare_int,
    declare_str,
    declare_str_list,
    destroy_entity,
)
from vbi_ros.nodes.standalone import run_standalone
from vbi_ros.scenario import build_config, load_scenario
from vbi_ros.scenario.build import vehicle_entry
from vbi_ros.sensors.catalogue import Catalogue, Topic, load_catalogue
from vbi_ros.sensors.vehicle_streams import shared_topics, vehicle_specs, vehicle_templates
from vbi_ros.simtime import format_epoch, from_ns, parse_epoch, to_ns
from vbi_ros.stop_flag import StopFlag

NODE_NAME = "bridge_solver"
ACK_WINDOW = 400
"""Messages a publisher may have in flight (of its 1000-deep history) before waiting for acks."""
CONSUMER_WINDOW = 4
"""Unconfirmed messages per topic a probed (KEEP_LAST) subscriber may have: well below depth 10."""
HEAP_TRIM_PERIOD_S = 60.0
"""Wall seconds between returns of freed heap memory to the OS (long streams)."""
RETIRE_TIMEOUT_S = 10.0
"""Wall seconds a departed vehicle's publishers wait for acknowledgements before destruction."""
WALL_BUDGET_S = 0.02
"""Wall seconds one tick may spend publishing before it lets the executor run."""
GRAPH_PERIOD_S = 1.0
"""Wall seconds between reads of the ROS graph while streaming (new subscribers are paced from
then on; a read of every topic costs a few milliseconds)."""
CONFLICT_NOTICE_S = 3.0
"""Wall seconds a run refused beside another one waits for that run to match its run info."""
FINISH_WAIT_S = 5.0
"""Wall seconds the node waits at the end for subscribers to take the last messages."""


class FlowControl(Enum):
    """``flow_control`` parameter: what sim time waits for."""

    SUBSCRIBERS = "subscribers"  #: every reliable subscriber's executor (probes) and acks
    ACKS = "acks"                #: DDS acknowledgements only


def _text(data: str) -> String:
    """The string message of a JSON text (the outbox's text factory)."""
    return String(data=data)


class Released(Enum):
    """What one attempt at a release step published."""

    NOTHING = "nothing"  #: something holds the step
    PART = "part"        #: a part of the step; the rest follows
    STEP = "step"        #: the step (or its last part): on to the next


class BridgeSolver(Node):
    """The bridge_solver ROS 2 node (see the module docstring)."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        # The participant is discovering the domain from now on: the discovery window (is
        # another run there?) runs while the scenario, catalogue and engine are built.
        self._created = time.monotonic()
        scenario = declare_str(self, "scenario", "", "scenario YAML file")
        sensors = declare_str(self, "sensors", "", "topic/sensor catalogue YAML ('' = msgs_config)")
        self.rtf = declare_float(self, "rtf", 1.0, "real-time factor (0 = as fast as the subscribers take)")
        self.duration = declare_float(self, "duration", 0.0, "sim seconds to run (0 = until stopped)")
        noise = declare_bool(self, "noise", True, "add sensor noise")
        seed = declare_int(self, "seed", 0, "master seed of the sensor noise")
        scenario_vehicles = declare_bool(self, "scenario_vehicles", True, "start with the scenario's vehicles")
        self.wait_for_vehicles = declare_int(self, "wait_for_vehicles", 0, "injections to wait for before t = 0")
        self.wait_for_subscribers = declare_int(self, "wait_for_subscribers", 0,
                                                "matched subscriptions (all topics) to wait for before t = 0")
        wait_for_nodes = declare_str_list(self, "wait_for_nodes", "nodes whose subscriptions t = 0 waits for")
        settle = declare_float(self, "wait_for_settle", 0.5,
                               "s a waited-for node's subscriptions must stay unchanged before t = 0")
        flow = declare_str(self, "flow_control", FlowControl.SUBSCRIBERS.value,
                           "subscribers (never faster than any subscriber takes) or acks")
        leave = declare_float(self, "leave_distance", 10.0, "m past the bridge at which vehicles leave")
        period = declare_float(self, "publish_period", 0.0, "s of sim time per batched message (0 = catalogue)")
        batch = declare_float(self, "engine_batch", 0.2, "s of sim time the engine advances per call "
                              "(longer: fewer, cheaper sensor-model calls)", strictly_positive=True)
        epoch_text = declare_str(self, "clock_epoch", "", "date-time of t = 0 ('' = the scenario's clock.epoch)")
        self.run_token = declare_str(self, "run_token", "", "accept only injections for this run ('' = any)")
        self.discovery_window = declare_float(self, "discovery_window", 2.0,
                                              "wall s to discover the domain before t = 0 (another run?)")
        self._refused_for_conflict = False
        self.max_vehicles = declare_int(self, "max_vehicles", 100, "most vehicles queued or in the event at once "
                                        "(injections beyond are refused)", minimum=1)
        self.limits = InjectionLimits(
            max_bytes=declare_int(self, "max_injection_bytes", InjectionLimits.max_bytes,
                                  "longest injection message, characters", minimum=256),
            horizon_s=declare_float(self, "injection_horizon", InjectionLimits.horizon_s,
                                    "latest start time of an injection, s after now (runs without a duration)",
                                    strictly_positive=True))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if not scenario:
            raise VbiError("parameter scenario: required (path of a scenario YAML file)")
        try:
            self.flow = FlowControl(flow.strip().lower())
        except ValueError:
            raise ParameterError(f"parameter flow_control = {flow!r}: one of subscribers, acks") from None
        loaded = load_scenario(scenario)
        config = build_config(loaded)
        if not scenario_vehicles:
            config = replace(config, vehicles=())
        self.epoch_ns = parse_epoch(epoch_text or loaded.scenario.clock.epoch,
                                    "clock_epoch" if epoch_text else "clock.epoch")
        self.catalogue: Catalogue = load_catalogue(sensors or None)
        self.event = LiveEvent(config, self.catalogue, seed=seed, noise=noise, leave_distance=leave)
        self.bridge_length = config.beam.length
        self.dt = config.options.dt
        self.period = period or self.catalogue.publish_period
        self.steps_per_batch = max(1, int(round(max(batch, self.period) / self.dt)))
        self.queue: ReleaseQueue[Any] = ReleaseQueue(to_ns(self.catalogue.clock.period))
        self.acks = AckWindows(ACK_WINDOW)
        self.windows = ConsumerWindows(window=CONSUMER_WINDOW, max_in_flight=CONSUMER_WINDOW)
        self.gate = StartGate(wait_for_nodes, settle)
        self._inbox = Inbox()
        self._inject_lost = 0  # injections DDS reports lost before they reached us
        self._rejects = RejectLog()
        self._last_error = ""
        self.hurry = StopFlag()  # set by a second stop signal: skip optional waits
        self._clock_conflict = ""
        self._run_id = uuid.uuid4().hex  # tells this run's run info from another run's
        self._other_runs = run_info.OtherRuns(self._run_id)
        self._started = False
        self._finished = False
        self._step = 0  # next release step
        self._end_step: int | None = None
        self.pacer = RtfPacer(self.queue.step_ns)
        self.stalls = StallClock()
        self.joins = JoinWaits()
        self.planner = StepPlanner(self.catalogue.clock.topic)
        self._run_started_wall: float | None = None
        self._stopped_wall: float | None = None
        self._sent = 0  # messages published on the stream topics (all but /diagnostics)
        self._released_ns = 0  # sim time of the last /clock
        self._warned: set[str] = set()
        self._next_waiting_log = 0.0
        self._waiting = "starting"
        self._marker_limit = WallRateLimit(self.catalogue.ground_truth.markers.max_wall_rate)
        self._liftoff_logged = False
        self.exit_status = 0
        self._make_publishers()
        self.outbox = Outbox(self.event, self.catalogue, self.queue, self._group_topic, epoch_ns=self.epoch_ns,
                             period_ns=to_ns(self.period), steps_per_batch=self.steps_per_batch,
                             text=_text, duration_s=self.duration, on_join=self._vehicle_publishers)
        for entry in config.vehicles:
            self._vehicle_publishers(entry.name)
        self.tracker = ConsumerTracker(self, self._topic_publishers, self._on_probe_answer,
                                       self.catalogue.clock.topic)
        self._vehicle_epochs: dict[str, int] = {n: self.tracker.epoch for n in self._vehicle_pubs}
        cat = self.catalogue
        # KEEP_ALL: a flood of injections waits in DDS instead of silently replacing itself;
        # what the publisher's own history dropped is reported as lost and counted.
        inject_qos = profile(cat.traffic.inject.qos)
        inject_qos.history = HistoryPolicy.KEEP_ALL
        try:
            events = SubscriptionEventCallbacks(message_lost=self._on_inject_lost)
            self.create_subscription(String, cat.traffic.inject.topic, self._on_inject, inject_qos,
                                     event_callbacks=events)
        except Exception:  # noqa: BLE001 - an RMW without the message-lost event
            self.create_subscription(String, cat.traffic.inject.topic, self._on_inject, inject_qos)
        self._run_info_pub.publish(messages.json_string(run_info.run_info_payload(
            self._run_id, loaded.scenario.name, self.epoch_ns, self.dt, cat.clock.period, self.period,
            self.bridge_length, vehicle_templates(cat))))
        self._sent += 1
        self.create_subscription(String, cat.ground_truth.run_info.topic, self._on_run_info,
                                 profile(cat.ground_truth.run_info.qos))
        self._diag_timer = self.create_timer(cat.diagnostics.period_wall, self._publish_diagnostics)
        tick = 0.001 if self.rtf <= 0 else min(0.005, max(0.001, cat.clock.period / self.rtf / 4))
        self._tick_timer = self.create_timer(tick, self._tick)
        self._graph_timer = self.create_timer(0.1, self._refresh_graph)
        # Freed batch arrays would otherwise keep the resident set creeping up over hours.
        self._heap_timer = self.create_timer(HEAP_TRIM_PERIOD_S, release_free_heap)
        self._rate = diagnostics.RateMeter(time.monotonic())
        self._graph_refreshed = 0.0
        self.get_logger().info(  # type: ignore[no-untyped-call]
            f"{loaded.scenario.name}: dt {self.dt:g} s, {self.steps_per_batch} steps per batch, /clock every "
            f"{cat.clock.period:g} s, rtf {self.rtf:g}, {len(config.vehicles)} scenario vehicles, "
            f"t = 0 at {format_epoch(self.epoch_ns)}")

    # ------------------------------------------------------------------ set-up
    def _make_publishers(self) -> None:
        cat = self.catalogue
        br = cat.bridge
        self._clock_pub = self.create_publisher(messages.Clock, cat.clock.topic, profile(cat.clock.qos))
        gt = cat.ground_truth
        truth: dict[str, tuple[Topic, Any]] = {
            "bridge_shape": (gt.bridge_shape, messages.JointTrajectory), "markers": (gt.markers, messages.MarkerArray),
            "vehicle_list": (gt.vehicles_list, String), "axle_detectors": (br.axle_detectors, String),
            "axle_truth": (gt.axle_detections, String),  # the truth pairing of the anonymous detections
            "wheel_liftoff": (gt.wheel_liftoff, String)}
        self._pubs: dict[str, Any] = {}  # topic -> publisher (bridge and ground truth)
        self._group_topic = group_topics(cat)  # bridge group / sensor / truth key -> topic
        for key, topic in self._group_topic.items():
            group = key.split("/")[0]
            if group in BRIDGE_GROUPS:
                spec = getattr(br, group)
                kind, qos = (messages.Imu if spec.type == IMU_TYPE else messages.JointTrajectory), spec.qos
            else:
                kind, qos = truth[key][1], truth[key][0].qos
            self._pubs[topic] = self.create_publisher(kind, topic, profile(qos))
        self._run_info_pub = self.create_publisher(String, gt.run_info.topic, profile(gt.run_info.qos))
        self._diag_pub = self.create_publisher(messages.DiagnosticArray, cat.diagnostics.topic,
                                               profile(cat.diagnostics.qos))
        # Per vehicle name, created when the vehicle is queued (so subscribers can match them
        # before it joins) and destroyed after it has left and its last samples are acknowledged.
        self._vehicle_pubs: dict[str, dict[str, Any]] = {}
        self._retiring: list[tuple[float, list[tuple[str, Any]]]] = []
        self._by_topic: dict[str, Any] = {**self._pubs, cat.clock.topic: self._clock_pub}
        # Vehicle topics every vehicle shares: one publisher each, made here with the bridge's
        # (so the start gate has every consumer match them before t = 0) and kept for the run.
        self._shared_topics = shared_topics(cat)
        for kind, template in vehicle_templates(cat).items():
            if template in self._shared_topics:
                self._by_topic[template] = self._vehicle_publisher(kind, template)

    def _vehicle_publisher(self, kind: str, topic: str) -> Any:
        """A publisher of a vehicle stream ``kind`` (imu, axle_accelerometers, vehicle_state, odometry)."""
        spec = vehicle_specs(self.catalogue)[kind]
        # What the outbox encodes: an Imu per sample only for an Imu-typed IMU, else batches.
        msg_type = (messages.Odometry if kind == "odometry"
                    else messages.Imu if kind == "imu" and spec.type == IMU_TYPE else messages.JointTrajectory)
        return self.create_publisher(msg_type, topic, profile(spec.qos))

    def _vehicle_publishers(self, name: str) -> None:
        """A queued vehicle's publishers on its own topics (a shared topic's exists already:
        :mod:`vbi_ros.sensors.vehicle_streams`)."""
        if name in self._vehicle_pubs:
            return
        topics = self.outbox.add_vehicle(name)
        pubs = self._vehicle_pubs[name] = {}
        for kind, topic in topics.items():
            if topic not in self._shared_topics:
                pubs[kind] = self._by_topic[topic] = self._vehicle_publisher(kind, topic)
        tracker = getattr(self, "tracker", None)
        if tracker is not None:  # no new writers: the current barrier epoch covers the shared ones
            self._vehicle_epochs[name] = tracker.new_writers() if pubs else tracker.epoch

    def _topic_publishers(self) -> dict[str, Any]:
        """Every stream publisher by topic: bridge, ground truth, /clock and the vehicles'."""
        return self._by_topic

    # ------------------------------------------------------------------ callbacks
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            reason = refusal(p.name, p.value, self._started, from_ns(self._released_ns))
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        for p in params:
            if p.name == "rtf":
                self.rtf = float(p.value)
                self._restart_pacing()
            elif p.name == "duration":
                self.duration = self.outbox.duration_s = float(p.value)
                self._end_step = None
        return SetParametersResult(successful=True)

    def _restart_pacing(self) -> None:
        self.pacer.restart(time.monotonic(), self._step)

    def _on_inject(self, msg: String) -> None:
        dropped = self._inbox.put(msg.data)
        if dropped is not None:
            self._reject(dropped)

    def _on_inject_lost(self, info: Any) -> None:
        lost = int(getattr(info, "total_count_change", 0) or 0)
        self._inject_lost += lost
        self._reject(f"{lost} injections were lost before they reached the solver")

    def _reject(self, why: str) -> None:
        self._last_error = why
        for line in self._rejects.reject(why, time.monotonic()):
            self.get_logger().error(line)  # type: ignore[no-untyped-call]

    def _drain_inbox(self) -> None:
        """Parse and queue the injections the inbox hands out (a flood is taken in small
        portions, so the stream keeps going)."""
        for raw in self._inbox.take():
            full = admission_refusal(self.event.vehicles_in_event + self.event.pending, self.max_vehicles)
            if full is not None:
                self._reject(full)
                continue
            try:
                end = self.duration if self.duration > 0 else None
                injection = parse_injection(raw, self.event.t, end, self.limits)
                other_run = run_refusal(injection.run, self.run_token)
                if other_run is not None:
                    raise VbiError(other_run)
                entry = vehicle_entry(injection.vehicle, self.event.vehicles_in_event + self.event.pending,
                                      self.bridge_length)
                self.event.queue(entry, injection.start_time)
                self._vehicle_publishers(entry.name)
            except VbiError as exc:
                self._reject(str(exc))
            except (ValueError, TypeError, ArithmeticError, RecursionError) as exc:  # never die of input
                self._reject(f"injection: {type(exc).__name__}: {str(exc)[:80]}")

    def _on_probe_answer(self, name: str) -> None:
        self.windows.answered(name)
        if self._started and not self._finished:
            self._pump()

    # ------------------------------------------------------------------ graph and gate
    def _refresh_graph(self) -> None:
        now = time.monotonic()
        if self._started and not self._clock_conflict:
            self._check_clock_sources()  # every tick (one graph query): a refused newcomer is short-lived
        if self._started and now - self._graph_refreshed < GRAPH_PERIOD_S:
            self._expire_probes(now)
            return
        self._graph_refreshed = now
        tracker = self.tracker
        tracker.refresh(self.gate.waited)
        tracker.forget_absent()
        kinds = consumer_kinds(tracker.kinds(), tracker.topics_by_node, tracker.best_effort,
                               acks_only=self.flow is FlowControl.ACKS)
        self.windows.update({**tracker.topics_by_node, **tracker.best_effort}, kinds)
        for key, obs in tracker.observations.items():
            self.gate.observe(key, obs, now)
        self._send_barriers(tracker.epoch, now)
        for key in tracker.best_effort:
            self._warn_once(f"best-effort:{key}", f"{key} subscribes best-effort: it is not waited for "
                            "and loses what it cannot take in time (counted as unpaced_subscribers)")
        self._expire_probes(now)

    def _send_barriers(self, epoch: int, now: float) -> None:
        """Probe the subscribed nodes that have not confirmed the writers of ``epoch`` yet."""
        for key in barrier_due(self.tracker.observations, epoch, self.tracker.in_flight):
            self.tracker.probe(key, now)

    def _expire_probes(self, now: float) -> None:
        lost, silent = self.tracker.expire(now)
        for key in lost:
            self.windows.timed_out(key)
        for key in silent:
            self.windows.release(key)
            self._warn_once(f"silent:{key}", f"{key} answers no probe of its parameter service: no longer "
                            "waited for; it may lose messages it cannot take in time")

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warn(text)  # type: ignore[no-untyped-call]

    def _stream_topics(self) -> list[str]:
        """The published data topics (``/clock`` aside: every use_sim_time node reads it)."""
        clock = self.catalogue.clock.topic
        return [t for t in self._by_topic if t != clock]

    def _clock_publishers(self) -> list[run_info.NodeName]:
        return [(i.node_namespace, i.node_name) for i in self.get_publishers_info_by_topic(self.catalogue.clock.topic)]

    def _conflict_noticed(self) -> bool:
        """Whether the other run has our (latched) run info (:func:`run_info.conflict_noticed`)."""
        subscribers = [(i.node_namespace, i.node_name)
                       for i in self.get_subscriptions_info_by_topic(self.catalogue.ground_truth.run_info.topic)]
        pub = self._run_info_pub
        return run_info.conflict_noticed(self._clock_publishers(), subscribers, pub.get_subscription_count(),
                                         lambda: bool(pub.wait_for_all_acked(Duration(seconds=0))))

    def _on_run_info(self, msg: String) -> None:
        self._other_runs.receive(msg.data)

    def _check_clock_sources(self) -> bool:
        """Refuse to start (before t = 0) or warn loudly (after) when another clock source is on
        the domain: two runs would mix their data and /clock would jump. True if one is."""
        others = run_info.other_clocks(self._other_runs.labels, self._clock_publishers())
        if not others:
            return False
        text = run_info.conflict_text(self.catalogue.clock.topic, os.environ.get("ROS_DOMAIN_ID", "0"), others)
        if not self._started:
            self.get_logger().error(text)  # type: ignore[no-untyped-call]
            self._last_error = text
            self.exit_status = run_info.REFUSED_STATUS
            self._refused_for_conflict = True
            self._end_run()
        else:
            self._warn_once("clock-conflict", text)
            self._clock_conflict = text
        return True

    def _ready_to_start(self) -> bool:
        if self._check_clock_sources():
            return False
        if time.monotonic() - self._created < self.discovery_window:
            self._waiting_log("discovering the ROS domain")
            return False
        if self.event.pending < self.wait_for_vehicles:
            self._waiting_log(f"waiting for vehicles: {self.event.pending} of {self.wait_for_vehicles} injected")
            return False
        if self.wait_for_subscribers:
            every = [*self._by_topic.values(), self._diag_pub, self._run_info_pub]
            count = sum(p.get_subscription_count() for p in every)
            if count < self.wait_for_subscribers:
                self._waiting_log(f"waiting for subscribers: {count} of {self.wait_for_subscribers} matched")
                return False
        now = time.monotonic()
        considered = start_candidates(self.tracker.observations, self.tracker.kinds(), self.gate.waited)
        blockers = self.gate.start_blockers(considered, self._stream_topics(), self.tracker.epoch, now)
        if blockers:
            self._waiting_log("waiting: " + "; ".join(blockers[:3]))
            return False
        return True

    def _waiting_log(self, text: str) -> None:
        now = time.monotonic()
        self._last_error = ""
        self._waiting = text
        if now >= self._next_waiting_log:
            if self._next_waiting_log:
                self.get_logger().info(text)  # type: ignore[no-untyped-call]
            self._next_waiting_log = now + 5.0

    # ------------------------------------------------------------------ stepping
    def _tick(self) -> None:
        if self._retiring:
            self._destroy_retired()
        if self._finished:
            return
        self._drain_inbox()
        if not self._started:
            if self._ready_to_start():
                self._start()
            return
        self._pump()

    def _start(self) -> None:
        self.outbox.start()
        self._started = True
        self._run_started_wall = time.monotonic()
        self.pacer.restart(self._run_started_wall, 0)
        self._graph_refreshed = 0.0
        self.get_logger().info("t = 0: streaming")  # type: ignore[no-untyped-call]

    def _pump(self) -> None:
        """Release as many steps as the pacing and the subscribers allow (bounded wall time)."""
        try:
            now = time.monotonic()
            budget_end = now + WALL_BUDGET_S
            while not self._finished and time.monotonic() < budget_end:
                k = self._step
                end = self._end()
                if end is not None and k > end:
                    self._end_run()
                    break
                if self.rtf > 0 and time.monotonic() < self.pacer.due(k, self.rtf):
                    break
                self.outbox.fill(self.queue.time_of(k))
                released = self._release(k, end)
                if released is Released.NOTHING:
                    break
                if released is Released.STEP:
                    self._step += 1
        except SolverError as exc:
            self.get_logger().error(f"solver stopped: {exc}")  # type: ignore[no-untyped-call]
            self._last_error = str(exc)
            self.exit_status = 1
            self._end_run()
            self._publish_diagnostics()

    def _end(self) -> int | None:
        """The last release step of the run (None: run until stopped)."""
        if self.duration <= 0:
            return None
        if self._end_step is None:
            self._end_step = self.queue.step_of(to_ns(self.duration))
            self.event.stop_at(self.duration)
        return self._end_step

    # ------------------------------------------------------------------ release
    def _release(self, step: int, end: int | None) -> Released:
        """Publish one release step (``/clock`` first), or its next part, if nothing holds it.

        On a shared vehicle topic a step carries every vehicle's samples. There it goes out in
        parts that keep each probed reader within its consumer window, as a topic per vehicle
        does, so a plain keep-last reader loses none of them however many vehicles are on the
        bridge (:meth:`ConsumerWindows.room`, :mod:`vbi_ros.live.step_plan`). Only a wait
        before a step's first part holds sim time: the wait for room between parts neither
        counts as a stall nor restarts the pacing."""
        limits = self.windows.room(self._shared_topics) if self._shared_topics else None
        plan = self.planner.plan(self.queue, step, limits)
        items, counts, joins = plan.items, plan.counts, plan.joins
        now = time.monotonic()
        stall = plan.first
        if not items and not plan.last:  # the next shared-topic message has no room yet
            assert limits is not None  # only limits leave a step's rest without a part
            # the readers with no room: those one more message there would block
            self.windows.held(self.windows.blocking(dict.fromkeys((t for t, n in limits.items() if n == 0), 1)))
            self._send_probes(now)
            return self._hold(Hold.SUBSCRIBERS, now, stall)
        for name in joins:
            if not self._join_ready(name, now):
                return self._hold(Hold.JOIN, now, stall)
        if joins and limits is not None and self.windows.room(self._shared_topics) != limits:
            return Released.NOTHING  # the join checks found a reader: plan again with it
        for topic in self.acks.would_overflow(counts):
            pub = self._by_topic.get(topic)
            if pub is None or pub.get_subscription_count() == 0 or pub.wait_for_all_acked(Duration(seconds=0.002)):
                self.acks.acknowledged(topic)
        if self.acks.would_overflow(counts):
            return self._hold(Hold.ACKS, now, stall)
        blocking = self.windows.blocking(counts)
        if blocking:
            self.windows.held(blocking)
            self._send_probes(now)
            return self._hold(Hold.SUBSCRIBERS, now, stall)
        if stall and self.stalls.resume(now):
            self._restart_pacing()
        if plan.last:
            self.queue.pop(step)
        self.planner.released(plan)
        sent = 0
        if plan.first:
            sim_ns = self.queue.time_of(step)
            if end is not None and step == end:
                sim_ns = min(sim_ns, to_ns(self.duration))
            self._released_ns = sim_ns
            self._clock_pub.publish(encode_clock(self.epoch_ns + sim_ns))
            sent = 1
        pubs = self._by_topic
        markers = self._group_topic["markers"]
        for item in items:
            payload = item.payload
            if isinstance(payload, Join):
                self.joins.joined(payload.name)
                continue
            if isinstance(payload, Leave):
                self._retire(payload.name)
                continue
            if isinstance(payload, Tallied):
                self.outbox.liftoff.published(payload.lifts, payload.vehicles)
                payload = payload.message
            pub = pubs.get(item.topic)
            if pub is None or (item.topic == markers and self._marker_limit.skip(now)):
                continue
            pub.publish(payload)
            sent += 1
        self._sent += sent
        self.acks.sent(counts)
        self.windows.sent(counts)
        self._send_probes(now)
        return Released.STEP if plan.last else Released.PART

    def _hold(self, why: Hold, now: float, stall: bool = True) -> Released:
        """Nothing goes out now; ``stall``: sim time waits (counted in the diagnostics)."""
        if stall:
            self.stalls.hold(why, now)
        return Released.NOTHING

    def _send_probes(self, now: float) -> None:
        send_window_probes(self.windows, lambda name: self.tracker.probe(name, now))

    def _join_ready(self, name: str, now: float) -> bool:
        """Whether a joining vehicle's first samples may go out (see the gate)."""
        self.joins.tried(name, now)
        if now - self._graph_refreshed > 0.1:
            self._refresh_graph_now(now)
        epoch = self._vehicle_epochs.get(name, 0)
        self._send_barriers(epoch, now)
        blockers = self.gate.join_blockers(name, self.outbox.vehicle_topics, self.tracker.observations, epoch)
        verdict = self.joins.verdict(name, blockers, now)
        if verdict is JoinVerdict.LATE:
            self.get_logger().warn(self.joins.late_text(name, blockers))  # type: ignore[no-untyped-call]
        return verdict is not JoinVerdict.WAIT

    def _refresh_graph_now(self, now: float) -> None:
        self._graph_refreshed = 0.0
        self._refresh_graph()

    def _retire(self, name: str) -> None:
        topics = self.outbox.remove_vehicle(name)
        pubs = self._vehicle_pubs.pop(name, {})
        self._vehicle_epochs.pop(name, None)
        for t in topics.values():
            if t in self._shared_topics:
                continue  # other vehicles' messages go on it
            self.acks.forget(t)
            self._by_topic.pop(t, None)
        if pubs:
            self._retiring.append((time.monotonic() + RETIRE_TIMEOUT_S,
                                   [(topics[k], p) for k, p in pubs.items()]))

    def _destroy_retired(self) -> None:
        """Destroy the publishers of departed vehicles whose samples are all acknowledged."""
        keep = []
        now = time.monotonic()
        for deadline, pubs in self._retiring:
            if now >= deadline or all(p.wait_for_all_acked(Duration(seconds=0)) for _, p in pubs):
                for _, pub in pubs:
                    destroy_entity(self, pub)
            else:
                keep.append((deadline, pubs))
        self._retiring = keep

    def _end_run(self) -> None:
        first = not self._finished
        self._finished = True
        if self._stopped_wall is None:
            self._stopped_wall = time.monotonic()
        if first and self._run_started_wall is not None:
            wall = self._stopped_wall - self._run_started_wall
            self.get_logger().info(  # type: ignore[no-untyped-call]
                diagnostics.run_summary(from_ns(self._released_ns), wall, self.stalls.stalled_s, self._sent))

    # ------------------------------------------------------------------ diagnostics
    def _status(self, now: float) -> diagnostics.StreamStatus:
        """The counters of ``/diagnostics`` at wall time ``now`` (starts a new rate interval)."""
        running = 0.0 if self._run_started_wall is None else (self._stopped_wall or now) - self._run_started_wall
        consumers = self.windows.consumers.values()
        holds = self.stalls.holds
        event = self.event
        return diagnostics.StreamStatus(
            sim_time=from_ns(self._released_ns), engine_time=event.t, rtf_target=self.rtf,
            rtf_achieved=self._rate.read(now, self._released_ns), wall_time_running=running,
            stalled_s=self.stalls.stalled(now), held_for_subscribers=holds[Hold.SUBSCRIBERS],
            held_for_acks=holds[Hold.ACKS], held_for_joins=holds[Hold.JOIN], steps=event.stepper.step_index,
            vehicles_in_event=event.vehicles_in_event, vehicles_on_bridge=event.vehicles_on_bridge(),
            vehicles_pending=event.pending, vehicles_joined_late=self.joins.late,
            wheel_liftoffs=self.outbox.liftoff.lifts, vehicles_lifted=self.outbox.liftoff.vehicles,
            rejected_injections=self._rejects.count, injections_dropped=self._inbox.dropped,
            injections_lost=self._inject_lost, injections_waiting=len(self._inbox),
            max_vehicles=self.max_vehicles, messages_published=self._sent, messages_queued=len(self.queue),
            subscriber_nodes=len(self.windows.consumers), slowest_subscriber=diagnostics.slowest(consumers),
            unpaced_subscribers=tuple(diagnostics.unpaced(consumers)), probes_sent=self.tracker.probes_sent,
            probes_lost=self.tracker.probes_lost, clock_epoch=format_epoch(self.epoch_ns))

    def _publish_diagnostics(self) -> None:
        status = self._status(time.monotonic())
        level = diagnostics.level(bool(self.exit_status), bool(self._clock_conflict), status.rejected_injections,
                                  status.vehicles_joined_late, status.unpaced_subscribers)
        message = diagnostics.message(self._clock_conflict, self._last_error, self._started, self._waiting)
        self._diag_pub.publish(messages.diagnostics(status.sim_time, NODE_NAME, level, message, status.values(),
                                                    epoch_ns=self.epoch_ns))

    def _log_liftoff(self) -> None:
        """The run's wheel lift-off, once, as ``vbi-ros simulate`` lists it (vehicles still in
        the event count with what they did so far)."""
        if self._liftoff_logged or not self._started:
            return
        self._liftoff_logged = True
        log = self.outbox.liftoff_log
        for ev in self.event.end_summaries():
            log.add(ev)
        for line in log.lines():
            self.get_logger().info(line)  # type: ignore[no-untyped-call]

    @property
    def finished(self) -> bool:
        return self._finished

    def stopped_by(self, signal_name: str) -> int:
        """Exit status when a signal (or the death of the launcher) stops the node: 0 for a run
        without ``duration`` (it runs until stopped), else 128 + the signal number if the run
        was cut short of its duration."""
        if self.duration <= 0 or self._finished:
            return 0
        t = from_ns(self._released_ns)
        self.get_logger().error(  # type: ignore[no-untyped-call]
            f"stopped by {signal_name} at sim time {t:.3f} s of {self.duration:g} s: the run is incomplete")
        try:
            return 128 + int(signal.Signals[signal_name])
        except KeyError:
            return 1

    def finish(self) -> int:
        """Publish the final diagnostics and wait (up to :data:`FINISH_WAIT_S`) until every
        subscriber has acknowledged — and every probed one has taken — what was published."""
        self._publish_diagnostics()
        self._log_liftoff()
        deadline = time.monotonic() + (0.0 if self.hurry.is_set() else FINISH_WAIT_S)
        executor = self.executor
        if self._refused_for_conflict:
            # Refused beside another run: stay until that run has our (latched) run info, so it
            # reports the attempt too, whoever of the two discovered the other first.
            notice = min(deadline, time.monotonic() + CONFLICT_NOTICE_S)
            while time.monotonic() < notice and not self.hurry.is_set() and not self._conflict_noticed():
                if executor is None:
                    break
                executor.spin_once(timeout_sec=0.05)
        while time.monotonic() < deadline and not self.hurry.is_set():
            waiting = [c for c in self.windows.consumers.values()
                       if c.kind is ConsumerKind.PROBED and c.unconfirmed > 0]
            if not waiting:
                break
            self._send_probes(time.monotonic())
            if executor is None:
                break
            executor.spin_once(timeout_sec=0.01)
            self._expire_probes(time.monotonic())
        for pub in [*self._topic_publishers().values(), self._diag_pub]:  # the final counts too
            left = deadline - time.monotonic()
            if left > 0 and pub.get_subscription_count() > 0:
                pub.wait_for_all_acked(Duration(seconds=left))
        if self._clock_conflict and not self.exit_status:
            # Another run streamed on this domain while this one ran: its subscribers and bags
            # may hold both runs' data. The run went to its end, but it is not a clean one.
            self.get_logger().error(  # type: ignore[no-untyped-call]
                run_info.mixed_run_text(self._clock_conflict))
            self.exit_status = run_info.MIXED_STATUS
        return self.exit_status


def make_node(args: Sequence[str] | None = None, context: Any = None) -> BridgeSolver:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return BridgeSolver(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Run the node until ``duration`` is reached, SIGINT/SIGTERM, or a solver error."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
