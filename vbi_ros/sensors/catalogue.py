"""The topic/sensor catalogue (``msgs_config/sensors.yaml``): schema and loader.

Positions are ``x`` [m] or ``x_fraction`` of the bridge length; rates [Hz] of sim time;
noise in the units of each signal (see :mod:`vbi_ros.sensors.noise`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from vbi_ros.errors import ScenarioError
from vbi_ros.scenario.load import validation_error
from vbi_ros.sensors.vehicle_streams import VEHICLE_FIELDS, check_template, is_shared, template_regex, vehicle_templates

QosName = Literal["sensor_stream", "clock", "latched", "diagnostics", "sensor_data"]
PositiveRate = Annotated[float, Field(gt=0, le=100000, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SensorPosition(_Strict):
    id: Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$")]
    x: float | None = None
    x_fraction: Annotated[float, Field(ge=0, le=1)] | None = None

    @model_validator(mode="after")
    def _one_position(self) -> SensorPosition:
        if (self.x is None) == (self.x_fraction is None):
            raise ValueError("give either 'x' [m] or 'x_fraction' of the bridge length")
        return self

    def position(self, length: float) -> float:
        return self.x if self.x is not None else float(self.x_fraction) * length  # type: ignore[arg-type]


class Topic(_Strict):
    type: str
    topic: str
    qos: QosName = "sensor_stream"
    unit: str = ""


class NoisyTopic(Topic):
    rate: PositiveRate
    noise_density: NonNeg = 0.0
    bias: float = 0.0
    bias_random_walk: NonNeg = 0.0
    resolution: NonNeg = 0.0


class BridgeSensorGroup(NoisyTopic):
    sensors: list[SensorPosition] = []
    gauge_length: NonNeg = 0.0
    neutral_axis_distance: float = 1.0


class VehicleImu(NoisyTopic):
    gyro_noise_density: NonNeg = 0.0


class RatedTopic(Topic):
    rate: PositiveRate
    deflection_scale: float = 1.0


class AxleDetectorPosition(_Strict):
    """An axle detector at ``x`` [m], ``x_fraction`` of the length or ``x_from_right`` [m]
    before the right end."""

    id: Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$")]
    x: float | None = None
    x_fraction: Annotated[float, Field(ge=0, le=1)] | None = None
    x_from_right: float | None = None
    lane: Literal["both", "left_to_right", "right_to_left"] = "both"
    """The lane it is in: it senses only wheels travelling that way (``both``: the whole road)."""

    @property
    def lane_sign(self) -> int:
        return {"both": 0, "left_to_right": 1, "right_to_left": -1}[self.lane]

    @model_validator(mode="after")
    def _one_position(self) -> AxleDetectorPosition:
        if sum(v is not None for v in (self.x, self.x_fraction, self.x_from_right)) != 1:
            raise ValueError("give one of 'x' [m], 'x_fraction' of the bridge length or "
                             "'x_from_right' [m]")
        return self

    def position(self, length: float) -> float:
        if self.x is not None:
            return self.x
        if self.x_fraction is not None:
            return float(self.x_fraction) * length
        return length - float(self.x_from_right)  # type: ignore[arg-type]


class AxleDetectorGroup(Topic):
    """Axle detectors (:mod:`vbi_ros.sensors.axle_detectors`): one anonymous JSON detection
    ``{detector, t, x}`` per reported event. Imperfections: Gaussian ``timing_jitter`` [s]
    (standard deviation), ``miss_probability`` per crossing and ``false_rate`` [1/s per
    detector] (these three when noise is on), ``min_separation`` [s] (dead time: a crossing
    closer than this to the detector's previous detection is merged into it; always)."""

    type: str = "std_msgs/msg/String"
    topic: str = "/bridge/axle_detections"
    unit: str = "s"
    timing_jitter: NonNeg = 0.0
    miss_probability: Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)] = 0.0
    false_rate: NonNeg = 0.0
    min_separation: NonNeg = 0.0
    sensors: list[AxleDetectorPosition] = [AxleDetectorPosition(id="ad_left", x=1.0),
                                           AxleDetectorPosition(id="ad_right", x_from_right=1.0)]


class BridgeSensors(_Strict):
    accelerometers: BridgeSensorGroup
    strain_gauges: BridgeSensorGroup
    displacements: BridgeSensorGroup
    axle_detectors: AxleDetectorGroup = AxleDetectorGroup()


class OdometryTopic(Topic):
    """The vehicle's own odometry/GNSS stream (:mod:`vbi_ros.sensors.odometry`): position of
    the front axle along the road x [m] and speed [m/s] at ``rate`` Hz, with Gaussian white
    noise ``position_noise`` [m] and ``speed_noise`` [m/s] (standard deviations, noise on)."""

    type: str = "nav_msgs/msg/Odometry"
    topic: str = "/vehicles/{name}/odometry"
    unit: str = "m, m/s"
    rate: PositiveRate = 10.0
    position_noise: NonNeg = 0.5
    speed_noise: NonNeg = 0.05


class VehicleSensors(_Strict):
    """A vehicle's sensor topics: templates with ``{name}`` (a topic per vehicle) or without
    (shared by every vehicle, told apart by frame id: :mod:`vbi_ros.sensors.vehicle_streams`)."""

    imu: VehicleImu
    axle_accelerometers: NoisyTopic
    odometry: OdometryTopic = OdometryTopic()

    @model_validator(mode="after")
    def _templates(self) -> VehicleSensors:
        for spec in (self.imu, self.axle_accelerometers, self.odometry):
            check_template(spec.topic)
        return self


class MarkerTopic(RatedTopic):
    """Visualisation markers: ``rate`` Hz of sim time, and at most ``max_wall_rate`` per wall
    second (0 = no limit, the default: a recorded bag has the scene at ``rate`` for playback).
    A limit spares runs far faster than real time 3D scenes nobody watches at that rate
    (a MarkerArray costs ~0.35 ms; the data is on ``bridge_shape``)."""

    max_wall_rate: Annotated[float, Field(ge=0)] = 0.0


class GroundTruth(_Strict):
    vehicle_state: RatedTopic
    bridge_shape: RatedTopic
    markers: MarkerTopic
    vehicles_list: Topic
    run_info: Topic = Topic(type="std_msgs/msg/String", topic="/ground_truth/run_info", qos="latched")
    axle_detections: Topic = Topic(type="std_msgs/msg/String", topic="/ground_truth/axle_detections")
    """Truth of every detector event (vehicle, wheel, kind: detected/missed/merged/false)."""
    wheel_liftoff: Topic = Topic(type="std_msgs/msg/String", topic="/ground_truth/wheel_liftoff", unit="s, N")
    """Wheel lift-off events of the live run (:mod:`vbi_ros.live.liftoff`): JSON ``lift``,
    ``land`` (start, duration, min_force) and one ``summary`` per vehicle."""

    @model_validator(mode="after")
    def _template(self) -> GroundTruth:
        check_template(self.vehicle_state.topic)  # per vehicle or shared, as the sensors'
        return self


class TrafficTopics(_Strict):
    inject: Topic
    ground_truth: Topic


class Diagnostics(Topic):
    period_wall: Annotated[float, Field(gt=0)] = 1.0


class ClockTopic(Topic):
    """``/clock``: published every ``period`` s of sim time, before the messages of that period
    (none of them carries a sample later than the ``/clock`` before it)."""

    period: Annotated[float, Field(gt=0, le=1.0)] = 0.01


class Catalogue(_Strict):
    """The whole catalogue."""

    publish_period: Annotated[float, Field(gt=0, le=10)] = 0.05
    clock: ClockTopic
    bridge: BridgeSensors
    vehicles: VehicleSensors
    ground_truth: GroundTruth
    traffic: TrafficTopics
    diagnostics: Diagnostics

    @model_validator(mode="after")
    def _shared_topics_apart(self) -> Catalogue:
        """A shared vehicle topic is one publisher for every vehicle: it must be no other
        topic of the catalogue, nor look like another kind's per-vehicle topic."""
        templates = {VEHICLE_FIELDS[kind]: topic for kind, topic in vehicle_templates(self).items()}
        fixed = {self.clock.topic, self.traffic.inject.topic, self.traffic.ground_truth.topic,
                 self.diagnostics.topic, self.bridge.axle_detectors.topic}
        for group in (self.bridge.accelerometers, self.bridge.strain_gauges, self.bridge.displacements):
            fixed |= {group.topic.format(id=s.id) for s in group.sensors} | {group.topic.replace("{id}", "")}
        gt = self.ground_truth
        fixed |= {gt.bridge_shape.topic, gt.markers.topic, gt.vehicles_list.topic, gt.run_info.topic,
                  gt.axle_detections.topic, gt.wheel_liftoff.topic}
        seen: dict[str, str] = {}
        for field, topic in templates.items():
            if not is_shared(topic):
                continue
            if topic in seen or topic in fixed:
                other = seen.get(topic, "another topic of the catalogue")
                raise ValueError(f"{field}.topic = {topic!r}: a shared vehicle topic must be a topic of "
                                 f"its own, but it is also {other}'s")
            for other_field, other in templates.items():
                if not is_shared(other) and template_regex(other).match(topic):
                    raise ValueError(f"{field}.topic = {topic!r}: looks like a vehicle's topic of "
                                     f"{other_field}.topic ({other!r}); give it another name")
            seen[topic] = field
        return self


def default_catalogue_path() -> Path:
    """``$VBI_ROS_CONFIG/sensors.yaml``, else the repository's or the installed share copy."""
    env = os.environ.get("VBI_ROS_CONFIG")
    if env:
        return Path(env) / "sensors.yaml"
    repo = Path(__file__).resolve().parents[2] / "msgs_config" / "sensors.yaml"
    if repo.is_file():
        return repo
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("vbi_ros")) / "msgs_config" / "sensors.yaml"
    except Exception:  # noqa: BLE001 - not in a ROS workspace
        return repo


def load_catalogue(path: str | Path | None = None) -> Catalogue:
    """Read and validate a catalogue; one-line :class:`ScenarioError` otherwise."""
    p = Path(path) if path else default_catalogue_path()
    try:
        # libyaml's loader when present: the pure-Python one takes 0.1-0.2 s for this file
        data = yaml.load(p.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such sensor catalogue") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{p}: not valid YAML ({str(exc).splitlines()[0]})") from None
    try:
        return Catalogue.model_validate(data)
    except ValidationError as exc:
        raise validation_error(exc, str(p)) from None
