"""The interface between monitoring algorithms and the vbi_ros test harness.

A monitoring algorithm is one class that follows :class:`MonitoringAlgorithm`. The harness
(:mod:`vbi_ros.algorithms.runner`) calls, in this order:

1. ``configure(context)`` once, with an :class:`AlgorithmContext`: bridge length, every sensor
   group of the catalogue (ids, positions, rates, gauge data), the axle detectors, the model's
   EI and natural frequencies when a model is known.
2. ``on_samples(group, channels, t, values)`` and ``on_axle_event(detection)`` (an anonymous
   :class:`~vbi_ros.sensors.axle_detectors.AxleDetection`: detector, t, x) as data arrives, in
   roughly increasing time. ``group`` is a bridge group name (``"strain_gauges"``,
   ``"accelerometers"``, ``"displacements"``) or a vehicle group
   ``"vehicles/<name>/imu"`` (channels ``accel_z``, ``pitch_rate``) /
   ``"vehicles/<name>/axle_accelerometers"`` (channels ``axle1``..) /
   ``"vehicles/<name>/odometry"`` (channels ``x``, ``speed``: the vehicle's own odometry/GNSS,
   offline paths and bags), see :func:`vehicle_group`.
   ``t`` (m,) are sample times [s of sim time], ``values`` (m, len(channels)) in the units of the
   catalogue (strain m/m, accelerations m/s² with gravity). ``channels`` may be a subset of the
   group's channels (a bag stores one accelerometer per topic) and the chunking of the stream
   differs between sources, so an algorithm must buffer by channel and decide on sample
   *times*, never on call boundaries. Streams of different groups are only loosely
   synchronised (anti-alias delays, transport): wait until a channel's data has passed the
   time you need.
3. ``finish()`` at the end of the data (bag or result exhausted, node shut down): process
   whatever is pending.
4. ``results()`` at any time (the live node polls it): *all* results so far, a list of
   JSON-ready dicts. Each has a string ``"kind"`` (e.g. ``"bwim"``, ``"driveby"``) and, when it
   concerns one vehicle, ``"vehicle"`` (the name in the axle events) and ``"t"`` [s].

Built-in algorithms: :class:`~vbi_ros.algorithms.bwim.MosesBwim` (``bwim``) and
:class:`~vbi_ros.algorithms.driveby.DriveByFrequency` (``driveby``). Algorithms are built with
keyword parameters (``cls(**params)``), so a YAML/JSON parameter file configures them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamSpec
from vbi_ros.sensors.axle_detectors import AxleDetection, AxleDetector
from vbi_ros.sensors.catalogue import Catalogue

FloatArray = NDArray[np.float64]

VEHICLE_PREFIX = "vehicles/"


class Requirement(str, Enum):
    """Data sources an algorithm may need; the harness checks a bag for them."""

    STRAIN = "strain_gauges"
    ACCELEROMETERS = "accelerometers"
    DISPLACEMENTS = "displacements"
    AXLE_DETECTORS = "axle_detectors"
    VEHICLE_IMU = "vehicle_imu"
    VEHICLE_AXLES = "vehicle_axle_accelerometers"
    VEHICLE_ODOMETRY = "vehicle_odometry"


class VehicleGroup(str, Enum):
    """The per-vehicle sample groups."""

    IMU = "imu"
    AXLES = "axle_accelerometers"
    ODOMETRY = "odometry"  # the vehicle's own position x [m] and speed [m/s] (vbi_ros.sensors.odometry)


def vehicle_group(name: str, kind: VehicleGroup) -> str:
    """Group name of vehicle ``name``'s IMU or axle accelerometers."""
    return f"{VEHICLE_PREFIX}{name}/{kind.value}"


def parse_vehicle_group(group: str) -> tuple[str, VehicleGroup] | None:
    """(vehicle name, kind) of a vehicle group name, None for a bridge group."""
    if not group.startswith(VEHICLE_PREFIX):
        return None
    name, _, kind = group[len(VEHICLE_PREFIX):].rpartition("/")
    try:
        return name, VehicleGroup(kind)
    except ValueError:
        return None


@dataclass(frozen=True)
class SensorGroupInfo:
    """A bridge sensor group of the catalogue."""

    name: str
    ids: tuple[str, ...]
    positions: tuple[float, ...]  # m from the left end
    rate: float  # Hz
    unit: str
    gauge_length: float = 0.0  # m (strain gauges)
    neutral_axis_distance: float = 1.0  # m below the neutral axis (strain gauges)

    def position_of(self, sensor_id: str) -> float:
        return self.positions[self.ids.index(sensor_id)]


@dataclass(frozen=True)
class AlgorithmContext:
    """What an algorithm may know about the instrumented bridge before any data arrives.

    ``beam_spec`` (and with it ``flexural_rigidity`` and ``frequencies_hz``) is the bridge
    *model*, None when unknown; for a damaged bridge it is the healthy baseline model the
    operator would have.
    """

    bridge_length: float
    groups: tuple[SensorGroupInfo, ...]
    axle_detectors: tuple[AxleDetector, ...]
    vehicle_imu_rate: float
    axle_accelerometer_rate: float
    flexural_rigidity: float | None = None  # N·m² (uniform EI of the model)
    beam_spec: BeamSpec | None = None
    frequencies_hz: tuple[float, ...] = ()
    source: str = ""

    def group(self, name: str) -> SensorGroupInfo | None:
        return next((g for g in self.groups if g.name == name), None)

    def as_dict(self) -> dict[str, Any]:
        return {
            "bridge_length": self.bridge_length,
            "groups": {g.name: {"ids": list(g.ids), "positions": list(g.positions), "rate": g.rate,
                                "unit": g.unit} for g in self.groups},
            "axle_detectors": {d.id: d.x for d in self.axle_detectors},
            "axle_detector_lanes": {d.id: d.lane for d in self.axle_detectors},
            "flexural_rigidity": self.flexural_rigidity,
            "frequencies_hz": list(self.frequencies_hz[:3]),
            "source": self.source,
        }


def build_context(catalogue: Catalogue, bridge_length: float, beam_spec: BeamSpec | None = None,
                  frequencies_hz: Sequence[float] = (), source: str = "") -> AlgorithmContext:
    """The context of a bridge of ``bridge_length`` instrumented as in ``catalogue``."""
    br = catalogue.bridge
    groups = []
    for name in ("accelerometers", "strain_gauges", "displacements"):
        spec = getattr(br, name)
        if not spec.sensors:
            continue
        groups.append(SensorGroupInfo(
            name, tuple(s.id for s in spec.sensors),
            tuple(float(s.position(bridge_length)) for s in spec.sensors), float(spec.rate),
            spec.unit, float(spec.gauge_length), float(spec.neutral_axis_distance)))
    detectors = tuple(AxleDetector(s.id, float(s.position(bridge_length)), s.lane_sign)
                      for s in br.axle_detectors.sensors)
    ei = beam_spec.youngs_modulus * beam_spec.second_moment_of_area if beam_spec is not None else None
    return AlgorithmContext(bridge_length, tuple(groups), detectors, float(catalogue.vehicles.imu.rate),
                            float(catalogue.vehicles.axle_accelerometers.rate), ei, beam_spec,
                            tuple(float(f) for f in frequencies_hz), source)


@runtime_checkable
class MonitoringAlgorithm(Protocol):
    """One monitoring algorithm (see the module docstring for the calling sequence).

    ``requires`` lists the :class:`Requirement` values (their strings) it cannot work without;
    a bag that lacks one of them is rejected before the run. Only the groups of ``requires``
    and of an optional ``uses`` (what it reads when present) are streamed to it and decoded
    from a bag; an algorithm declaring neither gets everything.
    """

    requires: ClassVar[tuple[str, ...]]

    def configure(self, context: AlgorithmContext) -> None:
        """Called once before any data."""

    def on_samples(self, group: str, channels: tuple[str, ...], t: FloatArray,
                   values: FloatArray) -> None:
        """Samples ``values`` (m, len(channels)) at times ``t`` (m,) of ``group``."""

    def on_axle_event(self, event: AxleDetection) -> None:
        """An axle detector reported a detection (detector id, time, position: no vehicle)."""

    def finish(self) -> None:
        """End of data: process everything still pending."""

    def results(self) -> list[dict[str, Any]]:
        """All results so far (JSON-ready dicts with a string ``"kind"``)."""
        ...


__all__ = ["AlgorithmContext", "MonitoringAlgorithm", "Requirement", "SensorGroupInfo", "VehicleGroup",
           "build_context", "parse_vehicle_group", "vehicle_group"]
