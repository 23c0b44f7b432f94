"""A recorded ROS 2 bag of the vbi_ros topics as a source of the viewer.

The bag (a folder or a bare ``.mcap``; read with :class:`vbi_ros.bag.reader.BagReader`) is
decoded with rclpy's ``deserialize_message`` into the containers of :mod:`vbi_ros.viz.scene`:

* the beam: ``/ground_truth/bridge/deflection`` (channels ``node0..nodeN`` = nodal
  displacement, positive up) at its message times; node positions from the ``bridge`` line
  strip of ``/ground_truth/markers``, else evenly spaced over the bridge length of the
  scenario stored in the bag; supports from that scenario (else the beam ends);
* the vehicles: ``/ground_truth/vehicle_list`` (axle spacing, direction, static loads) and
  ``/ground_truth/vehicles/<name>`` (``x`` of the front axle, ``speed``,
  ``contact_force_1..N``); wheel positions are x − direction · spacing. The road profile is not
  in the bag, so the wheels ride on the deflected beam (profile 0); no DOF responses;
* every sensor channel as a :class:`~vbi_ros.viz.scene.Series` grouped by type:
  ``sensors/acceleration/<id>`` (Imu ``linear_acceleration.z``, gravity included),
  ``sensors/strain/<id>``, ``sensors/displacement/<id>``; per vehicle ``imu/accel_z``,
  ``imu/pitch_rate`` and ``axle_acceleration/axle<k>``.

Times are the message stamps (sim time). Topic names and sensor positions come from the
catalogue (``msgs_config/sensors.yaml`` or ``sensors=``). A bag without the expected topics
raises one :class:`~vbi_ros.errors.VbiError` that lists everything missing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from vbi_ros.bag.epoch import bag_epoch_ns
from vbi_ros.bag.reader import BagReader, TopicInfo
from vbi_ros.bag.vehicle_layout import catalogue_for_bag
from vbi_ros.errors import VbiError
from vbi_ros.sensors.catalogue import load_catalogue
from vbi_ros.sensors.vehicle_streams import Stream, message_vehicle, shared_topics
from vbi_ros.viz import ros_decode
from vbi_ros.viz.ros_decode import IMU_TYPE, MARKERS_TYPE, STRING_TYPE, TRAJECTORY_TYPE, TopicLayout, VehicleInfo
from vbi_ros.viz.scene import BeamResponse, FloatArray, SensorPoint, Series, VehicleResponse

Warn = Callable[[str], None]

#: Units and legend suffix of each series group.
SERIES_UNITS: dict[str, str] = {
    "acceleration": "m/s², incl. g",
    "strain": "m/m",
    "displacement": "m",
}


@dataclass(frozen=True)
class BagScene:
    """A decoded bag in the viewer's containers."""

    path: Path
    beam: BeamResponse  #: deflected shape at the deflection message times
    vehicles: tuple[VehicleResponse, ...]  #: each on its own times (``t``)
    series: tuple[Series, ...]  #: bridge sensor channels, ``sensors/<group>/<id>``
    vehicle_series: tuple[tuple[Series, ...], ...]  #: per vehicle, paths relative to ``vehicles/<veh>/``
    sensors: tuple[SensorPoint, ...]  #: elevation markers
    scenario_yaml: str = ""
    vbi_ros_version: str = ""
    n_messages: int = 0
    notes: tuple[str, ...] = field(default=())
    damaged: int = 0  #: damaged chunks skipped + topics with undecodable messages (0: the whole bag)

    @property
    def groups(self) -> tuple[str, ...]:
        """Series groups present, in display order."""
        return tuple(dict.fromkeys(s.group for s in self.series))


class _Accumulator:
    """Samples of one topic, appended message by message, sorted and de-duplicated at the end."""

    def __init__(self) -> None:
        self.t: list[npt.NDArray[np.int64]] = []
        self.values: list[FloatArray] = []
        self.names: tuple[str, ...] = ()

    def add(self, names: tuple[str, ...], t: npt.NDArray[np.int64], values: FloatArray) -> None:
        if not self.names:
            self.names = names
        if names != self.names or t.size == 0:
            return
        self.t.append(t)
        self.values.append(values)

    def arrays(self) -> tuple[npt.NDArray[np.int64], FloatArray]:
        if not self.t:
            return np.empty(0, dtype=np.int64), np.empty((0, len(self.names)))
        t = np.concatenate(self.t)
        v = np.concatenate(self.values, axis=0)
        t, first = np.unique(t, return_index=True)
        return t, v[first]


def _message_classes() -> dict[str, type]:
    from sensor_msgs.msg import Imu
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    return {IMU_TYPE: Imu, TRAJECTORY_TYPE: JointTrajectory, STRING_TYPE: String, MARKERS_TYPE: MarkerArray}


def _scenario_text(reader: BagReader, warn: Warn | None = None) -> str:
    for att in reader.attachments(warn):
        if att.name.lower().endswith((".yaml", ".yml")) or "yaml" in att.media_type:
            return bytes(att.data).decode("utf-8", "replace")
    return ""


def _scenario_bridge(text: str) -> tuple[float | None, FloatArray | None]:
    """Bridge length and support positions of a scenario YAML (None where unknown)."""
    try:
        data = yaml.safe_load(text) if text else None
        bridge = data.get("bridge", {}) if isinstance(data, dict) else {}
        length = float(bridge["length"]) if "length" in bridge else None
        supports = bridge.get("supports")
        xs = np.array([float(s["x"]) for s in supports], dtype=np.float64) if supports else None
        return length, xs
    except (yaml.YAMLError, TypeError, ValueError, KeyError, AttributeError):
        return None, None


def _expect(topics: dict[str, TopicInfo], name: str, type_name: str, missing: list[str]) -> bool:
    info = topics.get(name)
    if info is None or info.message_count == 0:
        missing.append(f"{name} ({type_name})" + ("" if info is None else ": no messages"))
        return False
    if info.type != type_name:
        missing.append(f"{name} ({type_name}; the bag has {info.type})")
        return False
    return True


def _missing_error(path: Path, missing: list[str]) -> VbiError:
    return VbiError(f"{path}: not a vbi_ros simulation bag; missing: {'; '.join(missing)}")


def load(path: str | Path, *, sensors: str | Path | None = None, warn: Warn | None = None) -> BagScene:
    """Read and decode a bag (see the module docstring); raises :class:`VbiError`."""
    from rclpy.serialization import deserialize_message

    warn = warn or (lambda _text: None)
    bag = Path(path)
    catalogue = load_catalogue(sensors)
    classes = _message_classes()
    with BagReader(bag) as reader:
        layout = TopicLayout(catalogue_for_bag(reader, catalogue))
        topics = {t.name: t for t in reader.topics}
        scenario_yaml = _scenario_text(reader, warn)
        version = reader.metadata_records().get("vbi_ros", {}).get("vbi_ros_version", "")
        epoch = bag_epoch_ns(reader)  # stamps are epoch + sim time: work in sim time
        missing: list[str] = []
        _expect(topics, layout.deflection, TRAJECTORY_TYPE, missing)
        has_list = _expect(topics, layout.vehicle_list, STRING_TYPE, missing)
        scen_length, scen_supports = _scenario_bridge(scenario_yaml)
        has_markers = topics.get(layout.markers) is not None and topics[layout.markers].type == MARKERS_TYPE
        if not has_markers and scen_length is None:
            missing.append(f"bridge geometry ({layout.markers} ({MARKERS_TYPE}) or a scenario attachment)")
        infos: dict[str, VehicleInfo] = {}
        undecodable: dict[str, int] = {}

        def decode(m: Any, cls: type) -> Any:
            """The message, or None (counted) if its bytes do not decode."""
            try:
                return deserialize_message(m.data, cls)
            except Exception:  # noqa: BLE001 - malformed bytes: skip this message
                undecodable[m.topic] = undecodable.get(m.topic, 0) + 1
                return None

        if has_list:
            for m in reader.messages([layout.vehicle_list], warn=warn):
                decoded = decode(m, classes[STRING_TYPE])
                if decoded is None:
                    continue
                info = ros_decode.vehicle_info(decoded.data)
                infos.setdefault(info.name, info)
            for name in infos:
                _expect(topics, layout.vehicle_state(name), TRAJECTORY_TYPE, missing)
        if missing:
            raise _missing_error(bag, missing)

        # One pass over every wanted topic.
        kinds: dict[str, str] = {layout.deflection: TRAJECTORY_TYPE}
        if has_markers:
            kinds[layout.markers] = MARKERS_TYPE
        bridge_rows = [r for r in layout.bridge_topics() if r[0] in topics and topics[r[0]].type == r[1]]
        for topic, type_name, _, _ in bridge_rows:
            kinds[topic] = type_name
        for name in infos:
            kinds[layout.vehicle_state(name)] = TRAJECTORY_TYPE
            for topic, type_name in ((layout.vehicle_imu(name), IMU_TYPE),
                                     (layout.vehicle_axles(name), TRAJECTORY_TYPE)):
                if topic in topics and topics[topic].type == type_name:
                    kinds[topic] = type_name
        # Samples by (topic, vehicle): on a shared vehicle topic each message names its vehicle
        # (vbi_ros.sensors.vehicle_streams); every other topic has one stream, vehicle "".
        shared = shared_topics(layout.catalogue)
        acc: dict[Stream, _Accumulator] = {(topic, ""): _Accumulator() for topic in kinds if topic not in shared}
        for name in infos:
            acc.update({(topic, name): _Accumulator() for topic in kinds if topic in shared})
        node_x: FloatArray | None = None
        n_messages = 0
        for m in reader.messages(list(kinds), warn=warn):
            kind = kinds[m.topic]
            if kind == MARKERS_TYPE:
                if node_x is None:
                    markers = decode(m, classes[MARKERS_TYPE])
                    node_x = ros_decode.marker_node_x(markers) if markers is not None else None
                continue
            msg: Any = decode(m, classes[kind])
            if msg is None:
                continue
            try:
                target = acc.get((m.topic, message_vehicle(msg) if m.topic in shared else ""))
                if target is None:
                    continue  # a vehicle the vehicle list does not have
                if kind == IMU_TYPE:
                    stamp, az, q = ros_decode.imu_sample(msg)
                    sample = (np.array([stamp - epoch], dtype=np.int64), np.array([[az, q]]))
                    target.add(("accel_z", "pitch_rate"), *sample)
                else:
                    names, t_msg, v_msg = ros_decode.trajectory_arrays(msg)
                    target.add(names, t_msg - epoch, v_msg)
            except (ValueError, TypeError, IndexError, KeyError, OverflowError):
                undecodable[m.topic] = undecodable.get(m.topic, 0) + 1  # inconsistent content
                continue
            n_messages += 1
        for topic, count in sorted(undecodable.items()):
            warn(f"{bag}: {count} message(s) on {topic} could not be decoded; skipped")
        damaged = reader.damaged_chunks + len(undecodable)

    def stream(topic: str, name: str = "") -> Stream:
        return (topic, name if topic in shared else "")

    beam, notes = _beam(bag, acc[stream(layout.deflection)], node_x, scen_length, scen_supports)
    x_range = (float(beam.x[0]), float(beam.x[-1]))
    positions = layout.sensor_x(beam.length, x_start=float(beam.x[0]))
    series: list[Series] = []
    found: dict[str, float] = {}
    for topic, type_name, group, sid in bridge_rows:
        t_ns, values = acc[stream(topic)].arrays()
        t = ros_decode.ns_to_s(t_ns)
        unit = SERIES_UNITS.get(group, "")
        channels = [(sid, values[:, 0])] if type_name == IMU_TYPE and sid else list(
            zip(acc[stream(topic)].names, values.T))
        for cid, y in channels:
            if cid is None or t.size == 0:
                continue
            where = f" (x = {positions[cid]:.2f} m)" if cid in positions else ""
            series.append(Series(path=f"sensors/{group}/{cid}", t=t, values=np.ascontiguousarray(y),
                                 name=f"{cid}{where} [{unit}]", group=group))
            if cid in positions:
                found[cid] = positions[cid]
    vehicles: list[VehicleResponse] = []
    vehicle_series: list[tuple[Series, ...]] = []
    for name, info in infos.items():
        vehicle = _vehicle(bag, info, acc[stream(layout.vehicle_state(name), name)], x_range)
        if vehicle is None:
            warn(f"{bag}: vehicle {name!r} has no state samples; left out")
            continue
        vehicles.append(vehicle)
        vehicle_series.append(tuple(_vehicle_series(info, acc.get(stream(layout.vehicle_imu(name), name)),
                                                    acc.get(stream(layout.vehicle_axles(name), name)))))
    notes.append("**Road profile:** not recorded in a bag; wheels are drawn on the deflected beam.")
    return BagScene(
        path=bag, beam=beam, vehicles=tuple(vehicles), series=tuple(series),
        vehicle_series=tuple(vehicle_series), sensors=ros_decode.sensor_markers(found),
        scenario_yaml=scenario_yaml, vbi_ros_version=version, n_messages=n_messages, notes=tuple(notes),
        damaged=damaged,
    )


def _beam(bag: Path, deflection: _Accumulator, node_x: FloatArray | None, length: float | None,
          supports: FloatArray | None) -> tuple[BeamResponse, list[str]]:
    t_ns, disp = deflection.arrays()
    n_nodes = disp.shape[1]
    if t_ns.size == 0 or n_nodes < 2:
        raise VbiError(f"{bag}: /ground_truth/bridge/deflection has no usable samples (need >= 2 nodes)")
    notes: list[str] = []
    if node_x is not None and node_x.size == n_nodes:
        x = node_x
    elif length is not None:
        x = np.linspace(0.0, length, n_nodes)
        notes.append("**Mesh:** node positions assumed evenly spaced (no bridge marker in the bag).")
    else:
        raise VbiError(f"{bag}: the bridge marker has {0 if node_x is None else node_x.size} points "
                       f"but the deflection has {n_nodes} nodes, and the bag has no scenario")
    span = float(length) if length is not None else float(x[-1] - x[0])
    sup = supports if supports is not None and supports.size else np.array([x[0], x[-1]])
    beam = BeamResponse(t=ros_decode.ns_to_s(t_ns), x=x, length=span, supports_x=sup, disp=disp)
    return beam, notes


def _vehicle(bag: Path, info: VehicleInfo, state: _Accumulator,
             x_range: tuple[float, float]) -> VehicleResponse | None:
    t_ns, values = state.arrays()
    if t_ns.size == 0:
        return None
    names = state.names
    wanted = ["x", *(f"contact_force_{k + 1}" for k in range(info.n_wheels))]
    absent = [c for c in wanted if c not in names]
    if absent:
        raise VbiError(f"{bag}: vehicle {info.name!r}: state channels missing: {', '.join(absent)}")
    col = {n: i for i, n in enumerate(names)}
    x = values[:, col["x"]]
    wheel_x = ros_decode.wheel_positions(x, info)
    n = t_ns.size
    return VehicleResponse(
        name=info.name, model=info.model, dof_names=(), u=np.zeros((n, 0)),
        axle_spacing=info.axle_spacing, wheel_x=wheel_x, wheel_profile=np.zeros_like(wheel_x),
        wheel_on_beam=(wheel_x >= x_range[0]) & (wheel_x <= x_range[1]),
        contact_force=np.column_stack([values[:, col[c]] for c in wanted[1:]]),
        x=x, speed=values[:, col["speed"]] if "speed" in col else None,
        static_wheel_loads=info.static_axle_loads, direction=info.direction,
        wheel_body=info.wheel_body(), t=ros_decode.ns_to_s(t_ns),
    )


def _vehicle_series(info: VehicleInfo, imu: _Accumulator | None, axles: _Accumulator | None) -> list[Series]:
    out: list[Series] = []
    if imu is not None:
        t_ns, v = imu.arrays()
        if t_ns.size:
            t = ros_decode.ns_to_s(t_ns)
            out.append(Series("imu/accel_z", t, np.ascontiguousarray(v[:, 0]),
                              f"{info.name} IMU a_z [m/s², incl. g]", "imu"))
            out.append(Series("imu/pitch_rate", t, np.ascontiguousarray(v[:, 1]),
                              f"{info.name} IMU pitch rate [rad/s]", "imu"))
    if axles is not None:
        t_ns, v = axles.arrays()
        if t_ns.size:
            t = ros_decode.ns_to_s(t_ns)
            for j, cid in enumerate(axles.names):
                out.append(Series(f"axle_acceleration/{cid}", t, np.ascontiguousarray(v[:, j]),
                                  f"{info.name} {cid} [m/s², incl. g]", "axle_acceleration"))
    return out
