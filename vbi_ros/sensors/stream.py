"""Turn batches of engine states into sensor samples, group by group (no ROS).

:class:`SensorStream` owns, for each sensor group of the catalogue, the probe (physical
signal at the sensor positions), a :class:`~vbi_ros.sensors.sampling.StreamResampler` and a
:class:`~vbi_ros.sensors.noise.NoiseModel`. Feed it every :class:`~vbi_ros.core.stepper.StepBatch`
(in order, starting with the t = 0 snapshot); it returns the samples each group produced.
Vehicles join and leave with :meth:`add_vehicle`/:meth:`remove_vehicle`. Seeds are derived from
one master seed and the group (and vehicle) names, so a run is reproducible.

This is the one sensor pipeline of the package: the live node (through
:class:`~vbi_ros.live.event.LiveEvent`), ``run_on_result``/``run_on_event`` and ``vbi-ros sweep``
(one batch per crossing, only the groups it stores: ``groups``) all use it. Every stage works
on whole batches (FIR and interpolation in numpy, noise drawn per batch) and the samples do not
depend on the batching, so a sweep's crossing is bit for bit the live event's.
"""

from __future__ import annotations

import zlib
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.stepper import StepBatch
from vbi_ros.core.vehicle import VehicleModel
from vbi_ros.errors import ScenarioError, field_error
from vbi_ros.sensors.catalogue import BridgeSensorGroup, Catalogue, NoisyTopic
from vbi_ros.sensors.noise import NoiseModel, NoiseSpec
from vbi_ros.sensors.probes import BridgeProbe, VehicleProbe
from vbi_ros.sensors.sampling import StreamResampler

FloatArray = NDArray[np.float64]

BRIDGE_GROUPS = ("accelerometers", "strain_gauges", "displacements")
"""Bridge sensor groups of the catalogue (``catalogue.bridge.<name>``)."""
VEHICLE_GROUPS = ("imu", "axle_accelerometers", "vehicle_state")
"""Per-vehicle groups (vehicle_state is the vehicle's ground truth, never filtered)."""
GROUPS = (*BRIDGE_GROUPS, "bridge_shape", *VEHICLE_GROUPS)
"""Every group a :class:`SensorStream` produces (``bridge_shape``: ground-truth deflected shape)."""


@dataclass(frozen=True)
class Samples:
    """Samples of one group: times ``t`` (m,) [s] and ``values`` (m, channels)."""

    group: str
    channels: tuple[str, ...]
    t: FloatArray
    values: FloatArray


def _seed(master: int, *names: str) -> int:
    """The noise seed of a group (and vehicle) from the master seed."""
    return (master * 1_000_003 + zlib.crc32("/".join(names).encode())) % (2**32)


@dataclass
class _Channel:
    """A resampler and noise model over a set of channels."""

    name: str
    channels: tuple[str, ...]
    resampler: StreamResampler
    noise: NoiseModel | None

    def push(self, t: FloatArray, values: FloatArray) -> Samples:
        ts, vs = self.resampler.push(t, values)
        if self.noise is not None:
            vs = self.noise.apply(vs)
        return Samples(self.name, self.channels, ts, vs)


@dataclass
class _VehicleChannels:
    """A vehicle's groups; None for a group the stream does not produce."""

    name: str
    probe: VehicleProbe
    imu: _Channel | None  # channels: accel_z, pitch_rate
    axles: _Channel | None
    truth: _Channel | None
    n_wheels: int


@dataclass
class SensorStream:
    """Sensor samples from engine batches for the catalogue's sensor layout.

    ``dt`` [s] is the solver step of the batches; ``seed`` the master noise seed; ``noise``
    False gives the clean signals. ``groups`` (names of :data:`GROUPS`, None = all) limits the
    work to the groups a caller keeps: the others are neither computed nor returned. ``probes``
    gives prebuilt :class:`BridgeProbe` of bridge groups by name (:meth:`BridgeProbe.build`,
    best already :meth:`~BridgeProbe.on_free_dofs`; e.g. cached across runs that share
    ``beam``); those missing are built here."""

    beam: BeamModel
    catalogue: Catalogue
    dt: float
    seed: int = 0
    noise: bool = True
    groups: Collection[str] | None = None
    probes: Mapping[str, BridgeProbe] | None = None
    _bridge: dict[str, tuple[_Channel, BridgeProbe, str]] = field(default_factory=dict)
    _vehicles: dict[int, _VehicleChannels] = field(default_factory=dict)
    _shape: _Channel | None = None
    _wanted: frozenset[str] = field(default=frozenset(GROUPS), init=False)
    _shape_cols: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, np.intp), init=False)
    _shape_fixed: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool), init=False)

    def __post_init__(self) -> None:
        if self.groups is not None:
            unknown = sorted(set(self.groups) - set(GROUPS))
            if unknown:
                raise ScenarioError(f"sensor groups {unknown}: unknown (one of {list(GROUPS)})")
            self._wanted = frozenset(self.groups)
        groups: list[tuple[str, BridgeSensorGroup, str]] = [
            ("accelerometers", self.catalogue.bridge.accelerometers, "acceleration"),
            ("strain_gauges", self.catalogue.bridge.strain_gauges, "strain"),
            ("displacements", self.catalogue.bridge.displacements, "displacement"),
        ]
        for name, spec, signal in groups:
            if not spec.sensors or name not in self._wanted:
                continue
            xs = np.array([s.position(self.beam.length) for s in spec.sensors])
            for s, x in zip(spec.sensors, xs):
                if not 0.0 <= x <= self.beam.length:
                    raise field_error(ScenarioError, f"sensors.bridge.{name}.{s.id}.x", float(x),
                                      f"must lie on the bridge, 0 <= x <= {self.beam.length:g} m")
            probe = self.probes.get(name) if self.probes is not None else None
            if probe is None:
                probe = BridgeProbe.build(self.beam, xs, np.full(xs.size, spec.gauge_length),
                                          np.full(xs.size, spec.neutral_axis_distance))
            probe = probe.on_free_dofs(self.beam)  # reads the batches' free-DOF states
            ids = tuple(s.id for s in spec.sensors)
            noise = self._noise_for(spec, name, len(ids))
            self._bridge[name] = (_Channel(name, ids, StreamResampler(spec.rate, self.dt, len(ids),
                                                                      f"sensors.bridge.{name}.rate"),
                                           noise), probe, signal)
        # Nodal vertical displacements from free-DOF states: gather, zero at fixed DOFs.
        vertical = self.beam.full_to_free[0::2]
        self._shape_fixed = vertical >= self.beam.free_dofs.size
        self._shape_cols = np.where(self._shape_fixed, 0, vertical).astype(np.intp)
        if "bridge_shape" in self._wanted:
            shape = self.catalogue.ground_truth.bridge_shape
            nodes = tuple(f"node{j}" for j in range(self.beam.n_nodes))
            self._shape = _Channel("bridge_shape", nodes,
                                   StreamResampler(shape.rate, self.dt, len(nodes), antialias=False),
                                   None)

    def _noise_for(self, spec: NoisyTopic, name: str, n: int, density: float | None = None,
                   *extra: str) -> NoiseModel | None:
        if not self.noise:
            return None
        ns = NoiseSpec(spec.noise_density if density is None else density, spec.bias,
                       spec.bias_random_walk, spec.resolution, _seed(self.seed, name, *extra))
        return None if ns.is_clean else NoiseModel(ns, spec.rate, n)

    @property
    def bridge_groups(self) -> dict[str, tuple[str, ...]]:
        """Channel names of each bridge sensor group."""
        return {name: ch.channels for name, (ch, _, _) in self._bridge.items()}

    def sensor_positions(self, group: str) -> FloatArray:
        spec = getattr(self.catalogue.bridge, group)
        return np.array([s.position(self.beam.length) for s in spec.sensors])

    @property
    def max_delay(self) -> float:
        """The longest anti-alias filter delay [s] of any group produced, vehicles' included:
        samples up to t are all out once the engine has reached t + max_delay."""
        cat = self.catalogue
        rates = [getattr(cat.bridge, name).rate for name in BRIDGE_GROUPS
                 if getattr(cat.bridge, name).sensors and name in self._wanted]
        rates += [getattr(cat.vehicles, name).rate for name in ("imu", "axle_accelerometers")
                  if name in self._wanted]
        delays = [StreamResampler(r, self.dt, 1).delay for r in rates]
        return max(delays, default=0.0)

    def add_vehicle(self, vehicle_id: int, name: str, model: VehicleModel, start_time: float = 0.0) -> None:
        """Sensors of a vehicle that joins at ``start_time`` [s] (its first sample is there)."""
        if not self._wanted & set(VEHICLE_GROUPS):
            return  # no vehicle group produced
        cat = self.catalogue.vehicles
        probe = VehicleProbe.build(model)
        imu = axles = truth = None
        if "imu" in self._wanted:
            imu_noise = None
            if self.noise:
                acc = NoiseSpec(cat.imu.noise_density, cat.imu.bias, cat.imu.bias_random_walk,
                                cat.imu.resolution, _seed(self.seed, "imu", name))
                gyro = NoiseSpec(cat.imu.gyro_noise_density, 0.0, 0.0, 0.0,
                                 _seed(self.seed, "gyro", name))
                imu_noise = _PairNoise(acc, gyro, cat.imu.rate)
            imu = _Channel("imu", ("accel_z", "pitch_rate"),
                           StreamResampler(cat.imu.rate, self.dt, 2, "sensors.vehicles.imu.rate",
                                           start=start_time),
                           imu_noise)  # type: ignore[arg-type]
        if "axle_accelerometers" in self._wanted:
            n_axles = len(model.spec.axles)
            axle_names = tuple(f"axle{j + 1}" for j in range(n_axles))
            axles = _Channel("axle_accelerometers", axle_names,
                             StreamResampler(cat.axle_accelerometers.rate, self.dt, n_axles,
                                             start=start_time),
                             self._noise_for(cat.axle_accelerometers, "axles", n_axles, None, name))
        if "vehicle_state" in self._wanted:
            truth_names = ("x", "speed", *(f"contact_force_{k + 1}" for k in range(model.n_wheels)))
            truth = _Channel("vehicle_state", truth_names,
                             StreamResampler(self.catalogue.ground_truth.vehicle_state.rate, self.dt,
                                             len(truth_names), antialias=False, start=start_time),
                             None)
        self._vehicles[vehicle_id] = _VehicleChannels(name, probe, imu, axles, truth, model.n_wheels)

    def remove_vehicle(self, vehicle_id: int) -> None:
        self._vehicles.pop(vehicle_id, None)

    def process(self, batch: StepBatch, speeds: dict[int, FloatArray] | None = None,
                front_x: dict[int, FloatArray] | None = None) -> tuple[list[Samples], dict[int, list[Samples]]]:
        """Samples produced by ``batch``: bridge groups (plus the deflected shape) and, per
        vehicle id, its IMU, axle accelerometers and ground-truth state, in that order (only
        the groups of ``groups``). ``speeds`` and ``front_x`` give each vehicle's speed [m/s]
        and front-axle position [m] at the batch times (n,); the batch needs the beam
        accelerations only for the accelerometers, the vehicles' states only for their groups."""
        out: list[Samples] = []
        for channel, probe, signal in self._bridge.values():  # probes on free DOFs
            if signal == "acceleration":
                values = probe.acceleration(batch.beam_a)
            elif signal == "strain":
                values = probe.strain(batch.beam_u)
            else:
                values = probe.displacement(batch.beam_u)
            out.append(channel.push(batch.t, values))
        if self._shape is not None:
            nodes = batch.beam_u[:, self._shape_cols]
            nodes[:, self._shape_fixed] = 0.0
            out.append(self._shape.push(batch.t, nodes))
        per_vehicle: dict[int, list[Samples]] = {}
        for vid, vc in self._vehicles.items():
            vb = batch.vehicles.get(vid)
            if vb is None:
                continue
            groups: list[Samples] = []
            if vc.imu is not None:
                imu_vals = np.column_stack([vc.probe.body_acceleration(vb.qdd), vc.probe.pitch_rate(vb.qd)])
                groups.append(vc.imu.push(batch.t, imu_vals))
            if vc.axles is not None:
                groups.append(vc.axles.push(batch.t, vc.probe.axle_accelerations(vb.qdd)))
            if vc.truth is not None:
                x = front_x[vid] if front_x is not None else vb.wheel_x[:, 0]
                v = speeds[vid] if speeds is not None else np.zeros(batch.t.size)
                groups.append(vc.truth.push(batch.t, np.column_stack([x, v, vb.contact_force])))
            per_vehicle[vid] = groups
        return out, per_vehicle


class _PairNoise:
    """Accelerometer and gyro noise of an IMU (two channels with their own specs)."""

    def __init__(self, acc: NoiseSpec, gyro: NoiseSpec, rate: float) -> None:
        self._acc = NoiseModel(acc, rate, 1)
        self._gyro = NoiseModel(gyro, rate, 1)

    def apply(self, values: FloatArray) -> FloatArray:
        return np.column_stack([self._acc.apply(values[:, :1]), self._gyro.apply(values[:, 1:])])
