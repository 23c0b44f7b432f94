"""Write the offline sensor stream to a bag, in the bridge_solver's message layout.

:class:`StreamEncoder` encodes the stream and hands every message to a destination
(:class:`RawDestination`); :class:`StreamBagSink`, the encoder with a bag as destination, is a
:class:`~vbi_ros.algorithms.runner.StreamSink`: give it to
:func:`~vbi_ros.algorithms.runner.stream_result` or :func:`~vbi_ros.algorithms.runner.stream_event`
and it writes the same topics, types and message bytes as
:mod:`vbi_ros.nodes.bridge_solver` would publish, with log time = message stamp = clock epoch
+ sim time [integer ns]. Every message is encoded by the pure-numpy CDR encoders of
:mod:`vbi_ros.bag.cdr` (the bytes rclpy's ``serialize_message`` writes, padding zeroed), so
no rclpy is needed and, with no ROS timing involved, the bag is deterministic.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from vbi_ros.algorithms.base import VehicleGroup, parse_vehicle_group
from vbi_ros.bag.cdr import (
    ImuEncoder,
    OdometryEncoder,
    bridge_imu_encoder,
    encode_channels,
    encode_string,
    odometry_encoder,
    vehicle_imu_encoder,
)
from vbi_ros.bag.metadata import BagMetadata
from vbi_ros.bag.msgdef import load_definition
from vbi_ros.bag.timesource import CLOCK_TYPE, encode_clock
from vbi_ros.bag.writer import BagWriter, Provenance, TopicSpec, WriterOptions
from vbi_ros.sensors.axle_detectors import AxleDetection, AxleEvent
from vbi_ros.sensors.catalogue import Catalogue
from vbi_ros.simtime import DEFAULT_EPOCH_NS, format_epoch, to_ns, to_ns_array

if TYPE_CHECKING:
    from vbi_ros.live.liftoff import LiftoffEvent

FloatArray = NDArray[np.float64]
IMU_TYPE = "sensor_msgs/msg/Imu"
TRAJ_TYPE = "trajectory_msgs/msg/JointTrajectory"
STRING_TYPE = "std_msgs/msg/String"
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"


class RawDestination(Protocol):
    """Where :class:`StreamEncoder` sends each encoded message (in emission order)."""

    def write(self, topic: str, type_name: str, log_ns: int, data: bytes) -> None:
        """One serialised message ``data`` of ``type_name`` on ``topic``, logged at ``log_ns``
        [ns since 1970]."""


class StreamEncoder:
    """Encodes the stream it receives (a :class:`~vbi_ros.algorithms.runner.StreamSink`) into
    serialised messages in the bridge_solver's layout and hands each, in emission order, to
    ``destination`` (:class:`StreamBagSink`: a bag; :class:`vbi_ros.campaign.live_stream.MessageCollector`:
    a list). Stamps and log times are ``epoch_ns`` + sim time [integer ns]."""

    def __init__(self, catalogue: Catalogue, epoch_ns: int, destination: RawDestination) -> None:
        self.catalogue = catalogue
        self.epoch_ns = int(epoch_ns)  #: stamps and log times are epoch + sim time
        self.destination = destination
        self._imu: dict[str, ImuEncoder] = {}  # bridge topic -> encoder
        # By vehicle, not topic: a shared vehicle topic carries every vehicle, each with its
        # own frame id (vbi_ros.sensors.vehicle_streams).
        self._vehicle_imu: dict[str, ImuEncoder] = {}
        self._odometry: dict[str, OdometryEncoder] = {}

    def _write_string(self, topic: str, t: float, text: str) -> None:
        """``text`` as a ``std_msgs/String`` logged at sim time ``t`` [s]."""
        self._write_raw(topic, STRING_TYPE, self.epoch_ns + to_ns(t), encode_string(text))

    def string(self, topic: str, t: float, text: str) -> None:
        """Write ``text`` (e.g. JSON ground truth) as a ``std_msgs/String`` on ``topic`` at sim
        time ``t`` [s]."""
        self._write_string(topic, t, text)

    def clock(self, t: float) -> None:
        """Write a ``/clock`` tick (the catalogue's clock topic) at sim time ``t`` [s]: the
        ``rosgraph_msgs/Clock`` of stamp epoch + t, logged at that stamp."""
        stamp = self.epoch_ns + to_ns(t)
        self._write_raw(self.catalogue.clock.topic, CLOCK_TYPE, stamp, encode_clock(stamp))

    def _write_raw(self, topic: str, type_name: str, stamp_ns: int, data: bytes) -> None:
        """One serialised message logged at ``stamp_ns`` [ns since 1970]."""
        self.destination.write(topic, type_name, stamp_ns, data)

    def _write_each(self, topic: str, type_name: str, t: FloatArray, raws: list[bytes]) -> None:
        """One serialised message per sample time ``t`` (m,) [s]."""
        for stamp, data in zip(to_ns_array(t).tolist(), raws):
            self._write_raw(topic, type_name, self.epoch_ns + stamp, data)

    def samples(self, group: str, channels: tuple[str, ...], t: FloatArray, values: FloatArray) -> None:
        cat = self.catalogue
        parsed = parse_vehicle_group(group)
        if parsed is None:
            spec = getattr(cat.bridge, group)
            if spec.type == IMU_TYPE:
                for c, sid in enumerate(channels):
                    topic = spec.topic.format(id=sid)
                    if topic not in self._imu:
                        self._imu[topic] = bridge_imu_encoder(spec, sid)
                    self._write_each(topic, IMU_TYPE, t,
                                     self._imu[topic].encode(t, values[:, c], epoch_ns=self.epoch_ns))
            else:
                self._write_raw(spec.topic.format(id=group), TRAJ_TYPE,
                                self.epoch_ns + to_ns(float(t[0])),
                                encode_channels(group, channels, t, values, epoch_ns=self.epoch_ns))
            return
        name, kind = parsed
        if kind == VehicleGroup.ODOMETRY:
            self._write_odometry(name, t, values)
            return
        if kind == VehicleGroup.IMU and cat.vehicles.imu.type == IMU_TYPE:
            topic = cat.vehicles.imu.topic.format(name=name)
            if name not in self._vehicle_imu:
                self._vehicle_imu[name] = vehicle_imu_encoder(cat.vehicles.imu, name)
            self._write_each(topic, IMU_TYPE, t, self._vehicle_imu[name].encode(t, values[:, 0], values[:, 1],
                                                                                epoch_ns=self.epoch_ns))
        else:
            spec = cat.vehicles.imu if kind == VehicleGroup.IMU else cat.vehicles.axle_accelerometers
            self._write_raw(spec.topic.format(name=name), TRAJ_TYPE,
                            self.epoch_ns + to_ns(float(t[0])),
                            encode_channels(f"{name}/{kind.value}", channels, t, values, epoch_ns=self.epoch_ns))

    def _write_odometry(self, name: str, t: FloatArray, values: FloatArray) -> None:
        """One nav_msgs/Odometry per sample: pose.pose.position.x = x [m] (front axle along the
        road), twist.twist.linear.x = speed [m/s], variances on the diagonals (frames ``road``
        and ``<name>/front_axle``, :func:`vbi_ros.bag.cdr.odometry_encoder`)."""
        spec = self.catalogue.vehicles.odometry
        topic = spec.topic.format(name=name)
        if name not in self._odometry:
            self._odometry[name] = odometry_encoder(spec, name)
        self._write_each(topic, ODOMETRY_TYPE, t, self._odometry[name].encode(t, values[:, 0], values[:, 1],
                                                                              epoch_ns=self.epoch_ns))

    def axle_detection(self, detection: AxleDetection) -> None:
        self._write_string(self.catalogue.bridge.axle_detectors.topic, detection.t, detection.to_json())

    def axle_truth(self, event: AxleEvent) -> None:
        self._write_string(self.catalogue.ground_truth.axle_detections.topic, event.t, event.to_json())

    def liftoff(self, event: LiftoffEvent) -> None:
        """A wheel lift-off event, as the live node publishes it (same JSON, same time)."""
        self._write_string(self.catalogue.ground_truth.wheel_liftoff.topic, event.t, event.to_json())

    def vehicle(self, record: Mapping[str, Any]) -> None:
        t = float(record.get("join_time", 0.0) or 0.0)
        self._write_string(self.catalogue.ground_truth.vehicles_list.topic, max(t, 0.0),
                           json.dumps(dict(record), sort_keys=True))


class BagDestination:
    """A :class:`RawDestination` writing to a :class:`~vbi_ros.bag.writer.BagWriter` (a topic
    is added at its first message)."""

    def __init__(self, writer: BagWriter) -> None:
        self.writer = writer
        self._ids: dict[str, int] = {}

    def write(self, topic: str, type_name: str, log_ns: int, data: bytes) -> None:
        tid = self._ids.get(topic)
        if tid is None:
            tid = self.writer.add_topic(TopicSpec(topic, type_name, load_definition(type_name)))
            self._ids[topic] = tid
        self.writer.write(tid, log_ns, data)


class StreamBagSink(StreamEncoder):
    """Writes the stream it receives to the bag folder ``path`` (must not exist).

    ``extra`` adds key/value pairs to the provenance (the ``vbi_ros`` metadata record and
    ``custom_data`` as ``vbi_ros.<key>``); ``options`` are the writer's (compression, fsync...).
    """

    def __init__(self, path: str | Path, catalogue: Catalogue, scenario_text: str = "",
                 scenario_name: str = "scenario.yaml", epoch_ns: int = DEFAULT_EPOCH_NS,
                 extra: Mapping[str, str] | None = None, options: WriterOptions | None = None) -> None:
        self.writer = BagWriter(path, options)
        self.writer.set_provenance(Provenance("sim_time", scenario_name, scenario_text,
                                              {"writer": "vbi_ros.algorithms.bagio",
                                               **{str(k): str(v) for k, v in (extra or {}).items()},
                                               "clock_epoch": format_epoch(int(epoch_ns)),
                                               "clock_epoch_ns": str(int(epoch_ns))}))
        super().__init__(catalogue, epoch_ns, BagDestination(self.writer))

    def close(self, custom_data: Mapping[str, Any] | None = None) -> BagMetadata:
        """Finish the bag (``custom_data`` goes to ``metadata.yaml`` as given); its metadata."""
        return self.writer.close(custom_data)


__all__ = ["BagDestination", "RawDestination", "StreamBagSink", "StreamEncoder"]
