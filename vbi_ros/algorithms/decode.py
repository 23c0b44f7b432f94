"""ROS 2 messages of the catalogue's topics -> harness items (used on bags and live).

The layout is the one :mod:`vbi_ros.nodes.bridge_solver` publishes (``msgs_config/sensors.yaml``):
JointTrajectory batches (stamp + time_from_start per point, ``joint_names`` = channels) for
strain/displacement/axle accelerations, one ``sensor_msgs/Imu`` per sample for accelerometers
and vehicle IMUs, one ``nav_msgs/Odometry`` per sample for the vehicle odometry, JSON
``std_msgs/String`` for axle detections and the vehicle list. Messages
are duck-typed, so rclpy classes and any object with the same fields work.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbi_ros.algorithms.base import Requirement, VehicleGroup, vehicle_group
from vbi_ros.sensors.axle_detectors import AxleDetection, AxleEvent
from vbi_ros.sensors.catalogue import Catalogue
from vbi_ros.sensors.stream import Samples
from vbi_ros.sensors.vehicle_streams import message_vehicle, template_regex, vehicle_templates, vehicle_topics

FloatArray = NDArray[np.float64]


class TopicKind(str, Enum):
    BRIDGE_CHANNELS = "bridge_channels"  # JointTrajectory of a bridge group
    BRIDGE_IMU = "bridge_imu"  # one accelerometer
    VEHICLE_IMU = "vehicle_imu"
    VEHICLE_AXLES = "vehicle_axles"
    VEHICLE_ODOMETRY = "vehicle_odometry"
    AXLE_EVENTS = "axle_events"  # anonymous detections (what algorithms see)
    AXLE_TRUTH = "axle_truth"  # their ground truth (never given to algorithms)
    VEHICLE_LIST = "vehicle_list"


_VEHICLE_KINDS = {"imu": TopicKind.VEHICLE_IMU, "axle_accelerometers": TopicKind.VEHICLE_AXLES,
                  "odometry": TopicKind.VEHICLE_ODOMETRY}
"""The vehicle streams algorithms read (:data:`vbi_ros.sensors.vehicle_streams.VEHICLE_FIELDS`
keys; ground truth is not given to them) and their topic kinds."""
VEHICLE_KINDS = tuple(_VEHICLE_KINDS.values())
"""The topic kinds of a vehicle's own streams."""


@dataclass(frozen=True)
class VehicleItem:
    """A ground-truth vehicle record (``/ground_truth/vehicle_list``), not given to algorithms."""

    record: dict[str, Any]


Item = Samples | AxleDetection | AxleEvent | VehicleItem


@dataclass(frozen=True)
class TopicRoute:
    kind: TopicKind
    group: str = ""  # bridge group; vehicle name for a vehicle's own topic, "" on a shared one
    channel: str = ""  # accelerometer id


def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class MessageDecoder:
    """Routes topics of ``catalogue`` and decodes their messages."""

    def __init__(self, catalogue: Catalogue, epoch_ns: int = 0) -> None:
        self.catalogue = catalogue
        self.epoch_ns = int(epoch_ns)  #: stamps are epoch + sim time (vbi_ros.simtime)
        br = catalogue.bridge
        self._static: dict[str, TopicRoute] = {}
        for group in ("accelerometers", "strain_gauges", "displacements"):
            spec = getattr(br, group)
            if not spec.sensors:
                continue
            if spec.type == "sensor_msgs/msg/Imu":
                for s in spec.sensors:
                    self._static[spec.topic.format(id=s.id)] = TopicRoute(TopicKind.BRIDGE_IMU, group, s.id)
            else:
                self._static[spec.topic.format(id=group)] = TopicRoute(TopicKind.BRIDGE_CHANNELS, group)
        self._static[br.axle_detectors.topic] = TopicRoute(TopicKind.AXLE_EVENTS)
        self._static[catalogue.ground_truth.axle_detections.topic] = TopicRoute(TopicKind.AXLE_TRUTH)
        self._static[catalogue.ground_truth.vehicles_list.topic] = TopicRoute(TopicKind.VEHICLE_LIST)
        templates = vehicle_templates(catalogue)
        self._vehicle = [(template_regex(templates[stream]), kind) for stream, kind in _VEHICLE_KINDS.items()]

    def route(self, topic: str) -> TopicRoute | None:
        """How to decode ``topic``; None for topics algorithms do not see."""
        r = self._static.get(topic)
        if r is not None:
            return r
        for rx, kind in self._vehicle:
            m = rx.match(topic)
            if m:
                return TopicRoute(kind, m.group("name"))
        return None

    def vehicle_topics(self, name: str) -> dict[TopicKind, str]:
        """Vehicle ``name``'s topics that algorithms read, by kind."""
        topics = vehicle_topics(self.catalogue, name)
        return {kind: topics[stream] for stream, kind in _VEHICLE_KINDS.items()}

    def vehicle_route(self, kind: TopicKind, name: str) -> TopicRoute:
        """The route of vehicle ``name``'s topic of ``kind``: on a shared topic every message
        names its vehicle (:mod:`vbi_ros.sensors.vehicle_streams`)."""
        return self.route(self.vehicle_topics(name)[kind]) or TopicRoute(kind, name)

    def requirement_topics(self, requirement: Requirement) -> tuple[str, ...]:
        """Topic names (or patterns with ``{name}``) that satisfy ``requirement``."""
        br = self.catalogue.bridge
        v = self.catalogue.vehicles
        if requirement in (Requirement.STRAIN, Requirement.DISPLACEMENTS, Requirement.ACCELEROMETERS):
            spec = getattr(br, requirement.value)
            if spec.type == "sensor_msgs/msg/Imu":
                return tuple(spec.topic.format(id=s.id) for s in spec.sensors)
            return (spec.topic.format(id=requirement.value),)
        if requirement == Requirement.AXLE_DETECTORS:
            return (br.axle_detectors.topic,)
        if requirement == Requirement.VEHICLE_IMU:
            return (v.imu.topic,)
        if requirement == Requirement.VEHICLE_ODOMETRY:
            return (v.odometry.topic,)
        return (v.axle_accelerometers.topic,)

    def missing(self, requirements: Iterable[str], topics: Iterable[str]) -> list[str]:
        """Human-readable list of the requirements none of ``topics`` satisfies."""
        present = set(topics)
        out = []
        for req in requirements:
            r = Requirement(req)
            wanted = self.requirement_topics(r)
            if any("{name}" in w for w in wanted):
                rx = [template_regex(w) for w in wanted]
                ok = any(x.match(t) for x in rx for t in present)
            else:
                ok = any(w in present for w in wanted)
            if not ok:
                out.append(f"{r.value} ({', '.join(wanted)})")
        return out

    def decode(self, route: TopicRoute, msg: Any) -> list[Item]:
        """The items of one message on a topic routed as ``route``."""
        kind = route.kind
        if kind in VEHICLE_KINDS and not route.group:  # a shared topic: the frame id names the vehicle
            name = message_vehicle(msg)
            if not name:
                return []  # names no vehicle: not a vbi_ros vehicle stream's message
            route = TopicRoute(kind, name)
        if kind in (TopicKind.BRIDGE_CHANNELS, TopicKind.VEHICLE_AXLES):
            points = list(msg.points)
            if not points:
                return []
            t0 = _stamp(msg) - self.epoch_ns
            t = np.array([(t0 + int(p.time_from_start.sec) * 1_000_000_000 + int(p.time_from_start.nanosec))
                          * 1e-9 for p in points])
            values = np.array([list(p.positions) for p in points], dtype=np.float64)
            group = route.group if kind == TopicKind.BRIDGE_CHANNELS else vehicle_group(route.group, VehicleGroup.AXLES)
            return [Samples(group, tuple(msg.joint_names), t, values.reshape(t.size, -1))]
        if kind == TopicKind.BRIDGE_IMU:
            return [Samples(route.group, (route.channel,), np.array([(_stamp(msg) - self.epoch_ns) * 1e-9]),
                               np.array([[float(msg.linear_acceleration.z)]]))]
        if kind == TopicKind.VEHICLE_IMU:
            return [Samples(vehicle_group(route.group, VehicleGroup.IMU), ("accel_z", "pitch_rate"),
                               np.array([(_stamp(msg) - self.epoch_ns) * 1e-9]),
                               np.array([[float(msg.linear_acceleration.z), float(msg.angular_velocity.y)]]))]
        if kind == TopicKind.VEHICLE_ODOMETRY:
            return [Samples(vehicle_group(route.group, VehicleGroup.ODOMETRY), ("x", "speed"),
                            np.array([(_stamp(msg) - self.epoch_ns) * 1e-9]),
                            np.array([[float(msg.pose.pose.position.x), float(msg.twist.twist.linear.x)]]))]
        if kind == TopicKind.AXLE_EVENTS:
            return [AxleDetection.from_json(str(msg.data))]
        if kind == TopicKind.AXLE_TRUTH:
            return [AxleEvent.from_json(str(msg.data))]
        data = json.loads(str(msg.data))
        return [VehicleItem(data)] if isinstance(data, dict) else []


class SampleBatcher:
    """Merges single-sample items of a key into blocks (one Imu message per sample would
    otherwise mean one algorithm call per sample)."""

    def __init__(self, block: int = 256) -> None:
        self.block = block
        self._pending: dict[tuple[str, tuple[str, ...]], list[Samples]] = {}
        self._count: dict[tuple[str, tuple[str, ...]], int] = {}

    def add(self, item: Samples) -> list[Samples]:
        key = (item.group, item.channels)
        self._pending.setdefault(key, []).append(item)
        self._count[key] = self._count.get(key, 0) + item.t.size
        if self._count[key] >= self.block:
            return [self._take(key)]
        return []

    def _take(self, key: tuple[str, tuple[str, ...]]) -> Samples:
        items = self._pending.pop(key)
        self._count.pop(key, None)
        if len(items) == 1:
            return items[0]
        return Samples(key[0], key[1], np.concatenate([i.t for i in items]),
                          np.vstack([i.values for i in items]))

    def flush(self) -> list[Samples]:
        return [self._take(k) for k in list(self._pending)]


__all__ = ["Item", "MessageDecoder", "SampleBatcher", "Samples", "TopicKind", "TopicRoute", "VehicleItem"]
