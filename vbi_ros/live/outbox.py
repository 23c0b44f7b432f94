"""A live event's messages, encoded and queued at their release times (no ROS).

:class:`Outbox` advances a :class:`~vbi_ros.live.event.LiveEvent` and turns each batch into
messages on a :class:`~vbi_ros.live.release.ReleaseQueue`, ready for a publisher to take step
by step (:mod:`vbi_ros.live.step_plan`):

* per-sample topics (``sensor_msgs/Imu`` accelerometers and vehicle IMUs, ``nav_msgs/Odometry``)
  as pre-encoded CDR (:mod:`vbi_ros.bag.cdr`, the offline bags' bytes), each released at its
  sample's time;
* batched topics (``JointTrajectory``) one message per publication window of ``period_ns``
  (:mod:`vbi_ros.live.chunks`), released at the window's end, never after the run's end;
* the scene markers at their sim rate (:mod:`vbi_ros.live.markers`);
* JSON text (vehicle list, axle detections with their ground truth, wheel lift-off) through
  ``text``, the publisher's string-message factory;
* queue markers: :class:`~vbi_ros.live.step_plan.Join` at a vehicle's join time and
  :class:`~vbi_ros.live.step_plan.Leave` after its last message.

Topics come from the catalogue; a vehicle topic is its own or shared by every vehicle
(:mod:`vbi_ros.sensors.vehicle_streams`), so per-vehicle state is kept by vehicle and the
batched streams by ``(topic, vehicle)``. ``group_topic`` maps the bridge groups and ground-truth keys
(``accelerometers/<id>`` for per-sensor Imu topics, ``strain_gauges``, ``bridge_shape``,
``markers``, ``vehicle_list``, ``axle_detectors``, ``axle_truth``, ``wheel_liftoff``) to theirs.
Stamps are ``epoch_ns`` + sim time; release times are ns of sim time; ``duration_s`` (0: until
stopped) is the run's end in s of sim time.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from typing import Any

from vbi_ros.bag.cdr import (
    ImuEncoder,
    MarkerEncoder,
    OdometryEncoder,
    bridge_imu_encoder,
    encode_channels,
    odometry_encoder,
    vehicle_imu_encoder,
)
from vbi_ros.live.chunks import WindowChunker
from vbi_ros.live.event import LiveBatch, LiveEvent
from vbi_ros.live.liftoff import LiftoffEvent, LiftoffKind, LiftoffLog, LiftoffTally
from vbi_ros.live.markers import MarkerSchedule, state_index
from vbi_ros.live.release import ReleaseQueue
from vbi_ros.live.step_plan import Join, Leave, Tallied
from vbi_ros.sensors.catalogue import Catalogue
from vbi_ros.sensors.stream import FloatArray, Samples
from vbi_ros.sensors.vehicle_streams import Stream, shared_topics, vehicle_topics
from vbi_ros.simtime import to_ns, to_ns_array

IMU_TYPE = "sensor_msgs/msg/Imu"
BRIDGE_GROUPS = ("accelerometers", "strain_gauges", "displacements")
"""The bridge sensor groups of the catalogue, in the order their topics are made."""
__all__ = ["BRIDGE_GROUPS", "IMU_TYPE", "Outbox", "Stream", "group_topics", "shared_topics", "vehicle_topics"]

TIME_TOLERANCE_S = 1e-12
"""Slack when sim times [s] are compared with the run's end or a release step's time."""


def group_topics(catalogue: Catalogue) -> dict[str, str]:
    """The bridge and ground-truth topics by key (see the module docstring), in the order their
    publishers are made: the bridge groups with sensors (a per-sensor ``Imu`` topic each, or one
    batched topic), the shape, markers and vehicle list, the axle detectors with their truth
    (if any) and wheel lift-off."""
    bridge, truth = catalogue.bridge, catalogue.ground_truth
    out: dict[str, str] = {}
    for group in BRIDGE_GROUPS:
        spec = getattr(bridge, group)
        if not spec.sensors:
            continue
        if spec.type == IMU_TYPE:
            for s in spec.sensors:
                out[f"{group}/{s.id}"] = spec.topic.format(id=s.id)
        else:
            out[group] = spec.topic.format(id=group)
    out.update(bridge_shape=truth.bridge_shape.topic, markers=truth.markers.topic,
               vehicle_list=truth.vehicles_list.topic)
    if bridge.axle_detectors.sensors:
        out.update(axle_detectors=bridge.axle_detectors.topic, axle_truth=truth.axle_detections.topic)
    out["wheel_liftoff"] = truth.wheel_liftoff.topic
    return out


class Outbox:
    """Encodes and queues a live event's messages (see the module docstring)."""

    def __init__(self, event: LiveEvent, catalogue: Catalogue, queue: ReleaseQueue[Any],
                 group_topic: Mapping[str, str], *, epoch_ns: int, period_ns: int, steps_per_batch: int,
                 text: Callable[[str], Any], duration_s: float = 0.0,
                 on_join: Callable[[str], None] | None = None) -> None:
        self.event = event
        self.catalogue = catalogue
        self.queue = queue
        self.group_topic = group_topic
        self.epoch_ns = epoch_ns
        self.period_ns = period_ns
        self.steps_per_batch = steps_per_batch
        self.duration_s = duration_s  #: the run's end [s of sim time]; 0: until stopped
        self._text = text
        self._on_join = on_join
        self.vehicle_topics: dict[str, dict[str, str]] = {}  #: vehicle -> topic by kind
        self._vehicle_names: dict[int, str] = {}  # vehicle id -> name, while in the event
        self._imu_encoders: dict[str, ImuEncoder] = {}  # bridge topic -> encoder
        self._vehicle_imu: dict[str, ImuEncoder] = {}  # vehicle -> encoder of its IMU
        self._odometry_encoders: dict[str, OdometryEncoder] = {}  # vehicle -> encoder
        # Batched streams by (topic, vehicle): a shared vehicle topic carries one stream per
        # vehicle, each with its own windows and frame id; the bridge's have vehicle "".
        self._chunkers: dict[Stream, WindowChunker] = {}
        self._frames: dict[Stream, tuple[str, tuple[str, ...]]] = {}  # stream -> (frame_id, channels)
        self._markers = MarkerSchedule(catalogue.ground_truth.markers.rate)
        self._marker_encoder = MarkerEncoder()
        self.liftoff_log = LiftoffLog()  #: the summaries queued so far
        self.liftoff = LiftoffTally()
        self._end_summaries_queued = False
        bridge = catalogue.bridge
        for group in BRIDGE_GROUPS:
            spec = getattr(bridge, group)
            if spec.type == IMU_TYPE:
                for s in spec.sensors:
                    self._imu_encoders[group_topic[f"{group}/{s.id}"]] = bridge_imu_encoder(spec, s.id)

    # ------------------------------------------------------------------ vehicles
    def add_vehicle(self, name: str) -> dict[str, str]:
        """Prepare a vehicle's encoders; its topics by kind (for its publishers)."""
        v = self.catalogue.vehicles
        topics = self.vehicle_topics[name] = vehicle_topics(self.catalogue, name)
        if v.imu.type == IMU_TYPE:
            self._vehicle_imu[name] = vehicle_imu_encoder(v.imu, name)
        self._odometry_encoders[name] = odometry_encoder(v.odometry, name)
        return topics

    def remove_vehicle(self, name: str) -> dict[str, str]:
        """Forget a vehicle that left (its messages are out); its topics by kind."""
        topics = self.vehicle_topics.pop(name, {})
        self._vehicle_imu.pop(name, None)
        self._odometry_encoders.pop(name, None)
        for topic in topics.values():
            self._chunkers.pop((topic, name), None)
            self._frames.pop((topic, name), None)
        return topics

    def held_streams(self) -> set[Stream]:
        """The streams ``(topic, vehicle)`` the outbox keeps state for (encoders, publication
        windows, frames; vehicle "" for the bridge's): in an endless stream only those of the
        bridge and of the vehicles still present."""
        vehicles = {*self._vehicle_imu, *self._odometry_encoders}
        return {*((t, "") for t in self._imu_encoders), *self._chunkers, *self._frames,
                *((t, name) for name in vehicles for t in self.vehicle_topics.get(name, {}).values())}

    # ------------------------------------------------------------------ engine
    def start(self) -> None:
        """Queue what the event has at t = 0."""
        self.enqueue(self.event.start())

    def fill(self, release_ns: int) -> None:
        """Advance the engine until every stream is complete through ``release_ns`` (or the
        run's end); at the end of the streams every held window goes out, and the lift-off
        summaries of the vehicles still in the event."""
        duration = self.duration_s
        target = min(release_ns * 1e-9, duration) if duration > 0 else release_ns * 1e-9
        event = self.event
        while event.complete_through < target - TIME_TOLERANCE_S:
            n = self.steps_per_batch
            if duration > 0:
                n = min(n, max(1, event.steps_to_complete(duration)))
            self.enqueue(event.advance(n))
            done = event.complete_through
            end_of_run = duration > 0 and done >= duration - TIME_TOLERANCE_S
            for stream in list(self._chunkers):
                self._flush_chunks(stream, final=end_of_run, complete=done)
            if end_of_run and not self._end_summaries_queued:
                self._end_summaries_queued = True
                self.queue_liftoff(event.end_summaries())

    def enqueue(self, batch: LiveBatch) -> None:
        """Encode a batch's messages and queue them at their release times."""
        q, epoch, topic_of = self.queue, self.epoch_ns, self.group_topic
        for rec in batch.joined:
            if self._on_join is not None:
                self._on_join(rec.name)
            self._vehicle_names[rec.vehicle_id] = rec.name
            join_ns = to_ns(rec.join_time)
            q.push("", join_ns, Join(rec.name))
            q.push(topic_of["vehicle_list"], join_ns, self._text(json.dumps(rec.as_dict(), sort_keys=True)))
        cat = self.catalogue
        for samples in batch.bridge:
            if samples.t.size == 0:
                continue
            if samples.group == "bridge_shape":
                self._queue_channels((topic_of["bridge_shape"], ""), "bridge", samples)
                self._queue_markers(batch, samples)
                continue
            spec = getattr(cat.bridge, samples.group)
            if spec.type == IMU_TYPE:
                ns = to_ns_array(samples.t)
                for c, sid in enumerate(samples.channels):
                    topic = topic_of[f"{samples.group}/{sid}"]
                    q.push_many(topic, ns, self._imu_encoders[topic].encode(samples.t, samples.values[:, c],
                                                                           epoch_ns=epoch))
            else:
                self._queue_channels((topic_of[samples.group], ""), samples.group, samples)
        for vid, groups in batch.vehicles.items():
            name = self._vehicle_names.get(vid, "")
            topics = self.vehicle_topics.get(name)
            if topics is None:
                continue
            for samples in groups:
                if samples.t.size == 0:
                    continue
                topic = topics[samples.group]
                if samples.group == "imu" and cat.vehicles.imu.type == IMU_TYPE:
                    q.push_many(topic, to_ns_array(samples.t),
                                self._vehicle_imu[name].encode(samples.t, samples.values[:, 0],
                                                               samples.values[:, 1], epoch_ns=epoch))
                else:
                    self._queue_channels((topic, name), f"{name}/{samples.group}", samples)
            odo = batch.odometry.get(vid)
            if odo is not None:  # one nav_msgs/Odometry per sample, as in the bags
                topic = topics["odometry"]
                q.push_many(topic, to_ns_array(odo.t), self._odometry_encoders[name].encode(
                    odo.t, odo.values[:, 0], odo.values[:, 1], epoch_ns=epoch))
        if "axle_detectors" in topic_of:
            topic = topic_of["axle_detectors"]
            truth_topic = topic_of["axle_truth"]
            for event in batch.axle_events:  # anonymous detection + its ground truth, JSON each
                detection = event.detection()
                if detection is not None:
                    q.push(topic, to_ns(event.t), self._text(detection.to_json()))
                q.push(truth_topic, to_ns(event.t), self._text(event.to_json()))
        self.queue_liftoff(batch.liftoff_events)
        for rec in batch.left:
            self._vehicle_names.pop(rec.vehicle_id, None)
            last = to_ns(float(batch.states.t[-1]))
            for topic in self.vehicle_topics.get(rec.name, {}).values():  # its last windows
                stream = (topic, rec.name)
                last = max(last, self._flush_chunks(stream, final=True))
                self._chunkers.pop(stream, None)
                self._frames.pop(stream, None)
            q.push("", last, Leave(rec.name))

    def queue_liftoff(self, events: list[LiftoffEvent]) -> None:
        """Lift-off events as JSON at their sim time; summaries also go to :attr:`liftoff_log`."""
        topic = self.group_topic["wheel_liftoff"]
        for ev in events:
            lifts, vehicles = self.liftoff.queued(ev)
            if ev.kind is LiftoffKind.SUMMARY:
                self.liftoff_log.add(ev)
            self.queue.push(topic, to_ns(ev.t), Tallied(self._text(ev.to_json()), lifts, vehicles))

    # ------------------------------------------------------------------ batched topics
    def _queue_channels(self, stream: Stream, frame: str, samples: Samples) -> None:
        """Batched topics: samples into publication windows; each whole window becomes one
        message, released at the window's end (never after the run's end)."""
        chunker = self._chunkers.get(stream)
        if chunker is None:
            chunker = self._chunkers[stream] = WindowChunker(self.period_ns)
        self._frames[stream] = (frame, samples.channels)
        for t, values in chunker.add(samples.t, samples.values):
            self._queue_window(stream, t, values)

    def _queue_window(self, stream: Stream, t: FloatArray, values: FloatArray) -> int:
        frame, channels = self._frames[stream]
        release = (to_ns(float(t[0])) // self.period_ns + 1) * self.period_ns
        if self.duration_s > 0:
            release = min(release, to_ns(self.duration_s))
        self.queue.push(stream[0], release, encode_channels(frame, channels, t, values, epoch_ns=self.epoch_ns))
        return release

    def _flush_chunks(self, stream: Stream, final: bool = False, complete: float | None = None) -> int:
        """Queue a stream's held window if it is complete (or ``final``); the latest release [ns]."""
        chunker = self._chunkers.get(stream)
        if chunker is None:
            return 0
        windows = chunker.flush() if final else chunker.complete(complete if complete is not None else 0.0)
        return max((self._queue_window(stream, t, v) for t, v in windows), default=0)

    def _queue_markers(self, batch: LiveBatch, shape: Samples) -> None:
        """The scene at the shape samples of the batch, at the markers' sim rate: the deflected
        beam and each vehicle's wheels at the solver step of that sample."""
        spec = self.catalogue.ground_truth.markers
        names = {st.vehicle_id: st.name for st in self.event.stepper.vehicles}
        steps = batch.states.t
        for k, t in enumerate(shape.t.tolist()):
            if not self._markers.due(t):
                continue
            j = state_index(steps, t)
            vehicles = [(names[vid], vb.wheel_x[j], vb.wheel_profile[j])
                        for vid, vb in batch.states.vehicles.items() if vid in names]
            self.queue.push(self.group_topic["markers"], to_ns(t),
                            self._marker_encoder.encode(t, self.event.beam.node_x, shape.values[k],
                                                        spec.deflection_scale, vehicles, epoch_ns=self.epoch_ns))
