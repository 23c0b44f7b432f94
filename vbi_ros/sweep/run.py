"""One run of a sweep: resolve, build, step the engine, apply the sensor models, serialise.

The engine is driven directly (:class:`~vbi_ros.core.stepper.CoupledStepper`, one
``advance`` call for the whole event) and the live sensor pipeline,
:class:`~vbi_ros.sensors.stream.SensorStream` restricted to the stored groups, is fed the whole
record as one batch. Its samples do not depend on the batching, so a crossing's samples are bit
for bit those of :class:`~vbi_ros.live.event.LiveEvent` with the same scenario, seed, noise flag
and catalogue (``tests/test_sensor_pipeline.py``), at a fraction of the cost (docs/sweep.md,
"Engine path"). The engine runs on past the end of the event by the filters' group delay so
every channel has all its samples up to the event's end, and the streams are clipped there,
as a live event told to :meth:`~vbi_ros.live.event.LiveEvent.stop_at` it.

The bridge (beam matrices and modes) and the generated road are cached per worker process:
runs that share everything but the vehicles and solver settings reuse them.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.iso8608 import Iso8608Spec, generate
from vbi_ros.core.liftoff import detect_liftoff
from vbi_ros.core.profile import RoadProfile, SampledProfile
from vbi_ros.core.simulate import (
    SimulationConfig,
    VehicleEntry,
    check_profile_coverage,
    check_time_step,
    time_grid,
)
from vbi_ros.core.stepper import CoupledStepper, StepBatch
from vbi_ros.errors import ScenarioError, VbiError, field_error
from vbi_ros.scenario.budget import check_run
from vbi_ros.scenario.build import build, build_config
from vbi_ros.scenario.load import LoadedScenario
from vbi_ros.sensors.catalogue import BridgeSensorGroup, Catalogue, load_catalogue
from vbi_ros.sensors.probes import BridgeProbe
from vbi_ros.sensors.stream import SensorStream
from vbi_ros.sweep.resolve import ResolvedRun, resolve_run, validate_run
from vbi_ros.sweep.spec import FORMAT_VERSION, Sweep, SweepError

FloatArray = NDArray[np.float64]
META_KEY = b"vbi_ros.sweep"
"""Parquet key-value metadata key holding a run's JSON record."""

STRUCTURE_CACHE_SIZE = 16
ROAD_CACHE_SIZE = 8


class GroupName(str, Enum):
    """Sensor groups a sweep can store."""

    ACCELEROMETERS = "accelerometers"
    STRAIN_GAUGES = "strain_gauges"
    DISPLACEMENTS = "displacements"
    BRIDGE_SHAPE = "bridge_shape"
    IMU = "imu"
    AXLE_ACCELEROMETERS = "axle_accelerometers"
    VEHICLE_STATE = "vehicle_state"


BRIDGE_GROUPS = (GroupName.ACCELEROMETERS, GroupName.STRAIN_GAUGES, GroupName.DISPLACEMENTS)
VEHICLE_GROUPS = (GroupName.IMU, GroupName.AXLE_ACCELEROMETERS, GroupName.VEHICLE_STATE)


class RunStatus(str, Enum):
    OK = "ok"
    FAILED = "failed"


@dataclass(frozen=True)
class GroupPlan:
    """One stored group: its rate [Hz], noise spec source, and the channels kept (None = all)."""

    group: GroupName
    rate: float
    channels: tuple[str, ...] | None


@dataclass(frozen=True)
class OutputPlan:
    """The groups to store, with the catalogue (rates overridden) they come from."""

    groups: tuple[GroupPlan, ...]
    catalogue: Catalogue
    noise: bool

    def digest(self) -> str:
        blob = json.dumps({"groups": [[g.group.value, g.rate, g.channels] for g in self.groups],
                           "catalogue": self.catalogue.model_dump(mode="json"),
                           "noise": self.noise}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True)
class RunOutcome:
    """What a worker sends back: the run's record and, when it succeeded, its Parquet bytes."""

    index: int
    status: RunStatus
    record: dict[str, Any]
    payload: bytes | None = None
    error: str | None = None


@dataclass(frozen=True)
class GroupSamples:
    """Samples of one group: times (m,) [s], values (m, channels), channel names."""

    group: GroupName
    channels: tuple[str, ...]
    t: FloatArray
    values: FloatArray


@dataclass(frozen=True)
class RunData:
    """Everything one run produced (before serialisation)."""

    run: ResolvedRun
    samples: tuple[GroupSamples, ...]
    truth: dict[str, Any]
    duration: float
    extra: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------------- output plan
def _rate_field(catalogue: Catalogue, group: GroupName) -> float:
    if group in BRIDGE_GROUPS:
        return float(getattr(catalogue.bridge, group.value).rate)
    if group is GroupName.BRIDGE_SHAPE:
        return float(catalogue.ground_truth.bridge_shape.rate)
    if group is GroupName.VEHICLE_STATE:
        return float(catalogue.ground_truth.vehicle_state.rate)
    return float(getattr(catalogue.vehicles, group.value).rate)


def _with_rate(catalogue: Catalogue, group: GroupName, rate: float) -> Catalogue:
    data = catalogue.model_dump()
    if group in BRIDGE_GROUPS:
        data["bridge"][group.value]["rate"] = rate
    elif group is GroupName.BRIDGE_SHAPE:
        data["ground_truth"]["bridge_shape"]["rate"] = rate
    elif group is GroupName.VEHICLE_STATE:
        data["ground_truth"]["vehicle_state"]["rate"] = rate
    else:
        data["vehicles"][group.value]["rate"] = rate
    return Catalogue.model_validate(data)


def _group(name: str, where: str) -> GroupName:
    try:
        return GroupName(name)
    except ValueError:
        raise SweepError(f"{where} = {name!r}: unknown sensor group (one of "
                         f"{[g.value for g in GroupName]})") from None


def output_plan(sweep: Sweep) -> OutputPlan:
    """The stored groups and channels of a sweep, checked against the catalogue."""
    out = sweep.model.outputs
    src = sweep.source
    path = None
    if out.catalogue is not None:
        path = Path(out.catalogue)
        if not path.is_absolute():
            path = sweep.sweep_dir / path
    catalogue = load_catalogue(path)
    if out.groups is None:
        names = [g for g in BRIDGE_GROUPS if getattr(catalogue.bridge, g.value).sensors]
    else:
        names = [_group(n, f"{src}: outputs.groups[{i}]") for i, n in enumerate(out.groups)]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise SweepError(f"{src}: outputs.groups: {sorted(d.value for d in dup)} repeated")
    if not names:
        raise SweepError(f"{src}: outputs.groups: no sensor group to store")
    for name, rate in out.sample_rate.items():
        g = _group(name, f"{src}: outputs.sample_rate")
        if g not in names:
            raise SweepError(f"{src}: outputs.sample_rate.{name}: the group is not stored "
                             "(add it to outputs.groups)")
        catalogue = _with_rate(catalogue, g, rate)
    for name in out.channels:
        g = _group(name, f"{src}: outputs.channels")
        if g not in names:
            raise SweepError(f"{src}: outputs.channels.{name}: the group is not stored "
                             "(add it to outputs.groups)")
    plans = []
    for g in names:
        channels = tuple(out.channels[g.value]) if g.value in out.channels else None
        if channels is not None and g in BRIDGE_GROUPS:
            have = [s.id for s in getattr(catalogue.bridge, g.value).sensors]
            bad = [c for c in channels if c not in have]
            if bad:
                raise SweepError(f"{src}: outputs.channels.{g.value}: unknown sensor {bad[0]!r} "
                                 f"(the catalogue has {have})")
        plans.append(GroupPlan(g, _rate_field(catalogue, g), channels))
    return OutputPlan(tuple(plans), catalogue, out.noise)


_PLANS: dict[str, OutputPlan] = {}


def cached_plan(sweep: Sweep) -> OutputPlan:
    key = sweep.fingerprint()
    plan = _PLANS.get(key)
    if plan is None:
        plan = _PLANS[key] = output_plan(sweep)
    return plan


# ---------------------------------------------------------------------------- config
_STRUCTURES: OrderedDict[str, tuple[BeamModel, RoadProfile]] = OrderedDict()


@functools.lru_cache(maxsize=ROAD_CACHE_SIZE)
def iso_road(spec: Iso8608Spec) -> SampledProfile:
    """The generated ISO 8608 road of ``spec`` (cached per process)."""
    x, h = generate(spec)
    return SampledProfile(x, h, source=f"ISO 8608 Gd(n0) = {spec.gd_n0:g} m^3, seed {spec.seed}")


def _structure_key(loaded: LoadedScenario, iso: Iso8608Spec | None) -> str:
    dump = loaded.scenario.model_dump(mode="json")
    rest = {k: v for k, v in dump.items() if k not in ("vehicles", "solver", "name", "description")}
    blob = json.dumps({"rest": rest, "base": str(loaded.base_dir), "iso": repr(iso)},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def check_run_budget(config: SimulationConfig, where: str) -> None:
    """The offline step and memory limits of one run (scenarios/README.md, Limits), checked
    before anything is allocated; :class:`ScenarioError` naming the run."""
    try:
        check_run(config)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def build_run_config(loaded: LoadedScenario, iso: Iso8608Spec | None) -> SimulationConfig:
    """The engine configuration of a validated run.

    Runs that share a bridge and road (same structure key) reuse the beam model and the road
    profile built for the first of them; everything else is built per run by the scenario's
    own :func:`~vbi_ros.scenario.build.build`."""
    key = _structure_key(loaded, iso)
    hit = _STRUCTURES.get(key)
    if hit is not None:
        _STRUCTURES.move_to_end(key)
        return build(loaded, beam=hit[0], profile=hit[1])[0]
    config = build_config(loaded)
    if iso is not None:
        config = replace(config, profile=iso_road(iso))
    _STRUCTURES[key] = (config.beam, config.profile)
    while len(_STRUCTURES) > STRUCTURE_CACHE_SIZE:
        _STRUCTURES.popitem(last=False)
    return config


# ---------------------------------------------------------------------------- sensor models
def _select(samples: GroupSamples, wanted: tuple[str, ...] | None, where: str) -> GroupSamples:
    if wanted is None:
        return samples
    keep: list[int] = []
    for w in wanted:
        hits = [i for i, c in enumerate(samples.channels) if c == w or c.split(".", 1)[-1] == w]
        if not hits:
            raise SweepError(f"{where}: outputs.channels.{samples.group.value}: no channel {w!r} "
                             f"(this run has {list(samples.channels)})")
        keep.extend(i for i in hits if i not in keep)
    return GroupSamples(samples.group, tuple(samples.channels[i] for i in keep),
                        samples.t, samples.values[:, keep])


def sensor_stream(config: SimulationConfig, plan: OutputPlan, seed: int, dt: float
                  ) -> SensorStream:
    """The live sensor pipeline for the planned groups only (catalogue rates overridden by
    the plan), with the cached probes of the bridge groups; vehicles are added by
    :func:`sensor_samples`. ``dt`` [s] is the solver step, ``seed`` the run's sensor seed."""
    beam = config.beam
    cat = plan.catalogue
    wanted = {gp.group for gp in plan.groups}
    probes = {g.value: _bridge_probe(beam, g, getattr(cat.bridge, g.value))
              for g in BRIDGE_GROUPS if g in wanted and getattr(cat.bridge, g.value).sensors}
    return SensorStream(beam, cat, dt, seed, plan.noise, groups=[g.value for g in wanted],
                        probes=probes)


def sensor_samples(config: SimulationConfig, plan: OutputPlan, seed: int, batch: StepBatch,
                   t_end: float, dt: float, vehicle_ids: list[int], where: str,
                   stream: SensorStream | None = None) -> tuple[GroupSamples, ...]:
    """Samples of every planned group from the engine states ``batch`` (the whole record from
    the t = 0 snapshot, one batch), up to ``t_end`` [s], in plan order; vehicle groups hold
    the channels of every vehicle (``vehicles[i].<channel>``). ``stream`` is
    :func:`sensor_stream`'s (built here when None) and must not have been fed yet."""
    if stream is None:
        stream = sensor_stream(config, plan, seed, dt)
    for entry, vid in zip(config.vehicles, vehicle_ids):
        stream.add_vehicle(vid, entry.name, entry.model, 0.0)
    wanted = {gp.group for gp in plan.groups}
    speeds = fronts = None
    if GroupName.VEHICLE_STATE in wanted:
        speeds = {vid: e.motion.speed(batch.t) for e, vid in zip(config.vehicles, vehicle_ids)}
        fronts = {vid: e.motion.position(batch.t) for e, vid in zip(config.vehicles, vehicle_ids)}
    bridge, per_vehicle = stream.process(batch, speeds, fronts)
    produced: dict[GroupName, list[GroupSamples]] = {}
    for smp in bridge:
        produced.setdefault(GroupName(smp.group), []).append(
            GroupSamples(GroupName(smp.group), smp.channels, smp.t, smp.values))
    for i, vid in enumerate(vehicle_ids):
        prefix = f"vehicles[{i}]."
        for smp in per_vehicle.get(vid, []):
            produced.setdefault(GroupName(smp.group), []).append(
                GroupSamples(GroupName(smp.group), tuple(prefix + c for c in smp.channels),
                             smp.t, smp.values))
    out: list[GroupSamples] = []
    end = t_end + 1e-9
    for gp in plan.groups:
        for s in produced.get(gp.group, []):
            if s.t.size and s.t[-1] > end:
                keep = s.t <= end
                s = GroupSamples(s.group, s.channels, s.t[keep], s.values[keep])
            out.append(_select(s, gp.channels, where))
    return tuple(_merge(out))


_PROBES: OrderedDict[tuple[int, str, str], tuple[BeamModel, BridgeProbe]] = OrderedDict()


def _bridge_probe(beam: BeamModel, group: GroupName, spec: BridgeSensorGroup) -> BridgeProbe:
    """The probe of a bridge group on ``beam``, cached while the beam is (cached beams are
    reused by many runs)."""
    key = (id(beam), group.value, spec.model_dump_json())
    hit = _PROBES.get(key)
    if hit is not None and hit[0] is beam:
        return hit[1]
    xs = np.array([s.position(beam.length) for s in spec.sensors])
    for sensor, x in zip(spec.sensors, xs):
        if not 0.0 <= x <= beam.length:
            raise field_error(ScenarioError, f"sensors.bridge.{group.value}.{sensor.id}.x", float(x),
                              f"must lie on the bridge, 0 <= x <= {beam.length:g} m")
    probe = BridgeProbe.build(beam, xs, np.full(xs.size, spec.gauge_length),
                              np.full(xs.size, spec.neutral_axis_distance)).on_free_dofs(beam)
    _PROBES[key] = (beam, probe)
    while len(_PROBES) > 4 * STRUCTURE_CACHE_SIZE:
        _PROBES.popitem(last=False)
    return probe


def _merge(samples: list[GroupSamples]) -> list[GroupSamples]:
    """One entry per group (vehicle groups: channels of every vehicle, same sample times)."""
    merged: dict[GroupName, GroupSamples] = {}
    for s in samples:
        if s.group in merged:
            m = merged[s.group]
            merged[s.group] = GroupSamples(s.group, m.channels + s.channels, m.t,
                                           np.hstack([m.values, s.values]))
        else:
            merged[s.group] = s
    return list(merged.values())


# ---------------------------------------------------------------------------- one run
def _concat(batches: list[StepBatch], accelerations: bool = True,
            vehicles: bool = True) -> StepBatch:
    """One batch from consecutive ones, joining only the arrays the sensor models read
    (beam velocities, wheel positions/profiles are left empty)."""
    from vbi_ros.core.stepper import VehicleBatch

    empty = np.zeros((0, 0))
    out_vehicles = {}
    if vehicles:
        for vid in batches[0].vehicles:
            parts = [b.vehicles[vid] for b in batches]
            q, qd, qdd, force = (np.concatenate([getattr(p, f) for p in parts])
                                 for f in ("q", "qd", "qdd", "contact_force"))
            out_vehicles[vid] = VehicleBatch(q, qd, qdd, empty, empty, np.zeros((0, 0), bool), force)
    return StepBatch(np.concatenate([b.t for b in batches]),
                     np.concatenate([b.beam_u for b in batches]), empty,
                     np.concatenate([b.beam_a for b in batches]) if accelerations else empty,
                     out_vehicles)


def _arrival(entry: VehicleEntry, length: float) -> float:
    m = entry.motion
    d = int(m.direction)
    x = 0.0 if d > 0 else length
    try:
        return float(m.time_at_position(x)) if (x - m.start_x) * d >= 0 else float(m.t_start)
    except ValueError:
        return float(m.t_start)


def ground_truth(config: SimulationConfig, run: ResolvedRun, duration: float) -> dict[str, Any]:
    """Scalar ground truth of a run (flat keys, the ``truth.`` columns of ``runs.parquet``)."""
    beam = config.beam
    truth: dict[str, Any] = {
        "truth.duration_s": duration,
        "truth.bridge.youngs_modulus": float(beam.spec.youngs_modulus),
        "truth.bridge.f1_hz": float(beam.frequencies_hz[0]),
        "truth.n_vehicles": len(config.vehicles),
    }
    for i, v in enumerate(config.vehicles):
        p = f"truth.vehicles[{i}]."
        truth[p + "name"] = v.name
        truth[p + "model"] = v.preset
        truth[p + "direction"] = int(v.motion.direction)
        truth[p + "speed"] = float(v.motion.speeds[0])
        truth[p + "gross_weight"] = float(v.model.gross_weight)
        truth[p + "static_axle_loads"] = [float(x) for x in v.model.static_wheel_loads]
        truth[p + "axle_spacing"] = [float(x) for x in v.model.axle_spacing]
        truth[p + "arrival_time"] = _arrival(v, beam.length)
    return truth


def liftoff_truth(batches: list[StepBatch], ids: list[int], t_end: float) -> dict[str, Any]:
    """Wheel lift-off of each vehicle up to ``t_end`` [s] (:mod:`vbi_ros.core.liftoff`), as
    ``truth.`` columns: per wheel (front first) the first time [s] (NaN: never) and the total
    duration [s] in which the contact force was negative or the wheel airborne."""
    t = np.concatenate([b.t for b in batches])
    keep = t <= t_end + 1e-9
    out: dict[str, Any] = {}
    for i, vid in enumerate(ids):
        parts = [b.vehicles[vid] for b in batches]
        force = np.concatenate([p.contact_force for p in parts])[keep]
        air = [p.wheel_airborne for p in parts if p.wheel_airborne is not None]
        flags: NDArray[np.bool_] | None = np.concatenate(air)[keep] if len(air) == len(parts) else None
        rep = detect_liftoff(t[keep], force, flags)
        p = f"truth.vehicles[{i}]."
        out[p + "liftoff_first_time_s"] = [float("nan") if w.first_time is None else w.first_time
                                           for w in rep.wheels]
        out[p + "liftoff_duration_s"] = [w.total_duration for w in rep.wheels]
    return out


def simulate_run(sweep: Sweep, index: int, plan: OutputPlan | None = None) -> RunData:
    """Resolve, build and run run ``index``; the samples of the planned groups."""
    plan = plan or cached_plan(sweep)
    run = resolve_run(sweep, index)
    loaded, iso = validate_run(run, sweep)
    config = build_run_config(loaded, iso)
    check_run_budget(config, f"{sweep.source} run {index}")
    t, dt = time_grid(config)
    check_time_step(config, dt)
    options = config.options if dt == config.options.dt else replace(config.options, dt=dt)
    n_steps = t.size - 1
    stream = sensor_stream(config, plan, run.sensor_seed, dt)
    n_pad = math.ceil(stream.max_delay / dt) + 2
    t_end = float(t[-1])
    check_profile_coverage(config, t_end + n_pad * dt)
    stepper = CoupledStepper(config.beam, config.profile, options)
    ids = [stepper.add_vehicle(v.model, v.motion, v.name) for v in config.vehicles]
    wanted = {g.group for g in plan.groups}
    raw = [stepper.snapshot(), stepper.advance(n_steps + n_pad)]
    batch = _concat(raw, accelerations=GroupName.ACCELEROMETERS in wanted,
                    vehicles=bool(wanted & set(VEHICLE_GROUPS)))
    samples = sensor_samples(config, plan, run.sensor_seed, batch, t_end, dt, ids,
                             f"{sweep.source} run {index}", stream)
    truth = ground_truth(config, run, t_end) | liftoff_truth(raw, ids, t_end)
    return RunData(run, samples, truth, t_end, {"scenario_json": loaded.text})


# ---------------------------------------------------------------------------- serialisation
def samples_table(index: int, samples: tuple[GroupSamples, ...]) -> pa.Table:
    """Long-format table: run, group, channel, t, value (one row per sample and channel)."""
    groups: list[str] = []
    channels: list[str] = []
    g_idx: list[FloatArray] = []
    c_idx: list[FloatArray] = []
    ts: list[FloatArray] = []
    vs: list[FloatArray] = []
    for s in samples:
        m, n = s.values.shape
        gi = len(groups)
        groups.append(s.group.value)
        c0 = len(channels)
        channels.extend(s.channels)
        g_idx.append(np.full(m * n, gi, dtype=np.int32))
        c_idx.append(np.repeat(np.arange(c0, c0 + n, dtype=np.int32), m))
        ts.append(np.tile(s.t, n))
        vs.append(np.ascontiguousarray(s.values.T).ravel())
    n_rows = sum(a.size for a in ts)

    def strings(idx: list[FloatArray], names: list[str]) -> pa.Array:
        ind = pa.array(np.concatenate(idx) if idx else np.zeros(0, np.int32), pa.int32())
        return pc.cast(pa.DictionaryArray.from_arrays(ind, pa.array(names, pa.string())),
                       pa.string())

    return pa.table({
        "run": pa.array(np.full(n_rows, index, dtype=np.int32)),
        "group": strings(g_idx, groups),
        "channel": strings(c_idx, channels),
        "t": pa.array(np.concatenate(ts) if ts else np.zeros(0)),
        "value": pa.array(np.concatenate(vs) if vs else np.zeros(0)),
    })


def run_record(data: RunData, sweep: Sweep, plan: OutputPlan, wall: float,
               n_samples: int) -> dict[str, Any]:
    """The JSON record of a run (stored in its file and in ``runs.parquet``)."""
    return {
        "format_version": FORMAT_VERSION,
        "run": data.run.index,
        "status": RunStatus.OK.value,
        "params": data.run.params,
        "sensor_seed": data.run.sensor_seed,
        "scenario_sha256": data.run.scenario_hash(),
        "outputs_sha256": plan.digest(),
        "truth": data.truth,
        "wall_time_s": wall,
        "n_samples": n_samples,
        "groups": {s.group.value: {"channels": list(s.channels), "n": int(s.t.size)}
                   for s in data.samples},
        "scenario": data.extra.get("scenario_json", ""),
    }


def to_parquet(table: pa.Table, record: dict[str, Any]) -> bytes:
    meta = {META_KEY: json.dumps(record, sort_keys=True).encode()}
    table = table.replace_schema_metadata(meta)
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd", write_statistics=["run", "group", "channel", "t"])
    return buf.getvalue()


_PINNED = False


def pin_blas() -> None:
    """Limit BLAS/OpenMP pools of this process to one thread (once; workers run one run each)."""
    global _PINNED
    if not _PINNED:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1)
        _PINNED = True


def execute_run(sweep: Sweep, index: int) -> RunOutcome:
    """Worker entry point: run ``index`` and return its Parquet bytes, or the error.

    A :class:`~vbi_ros.errors.VbiError` (invalid resolved scenario, time step, profile
    coverage...) makes a ``failed`` run with its one-line message; anything else is a bug and
    is reported with its traceback's last line."""
    pin_blas()
    start = time.perf_counter()
    try:
        plan = cached_plan(sweep)
        data = simulate_run(sweep, index, plan)
        table = samples_table(index, data.samples)
        wall = time.perf_counter() - start
        record = run_record(data, sweep, plan, wall, table.num_rows)
        payload = to_parquet(table, record)
    except VbiError as exc:
        return _failed(sweep, index, str(exc), start)
    except Exception as exc:  # noqa: BLE001 - reported in the index, the sweep goes on
        last = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return _failed(sweep, index, f"internal error: {last}", start)
    return RunOutcome(index, RunStatus.OK, record, payload)


def _failed(sweep: Sweep, index: int, message: str, start: float) -> RunOutcome:
    try:
        params = resolve_run(sweep, index).params
    except VbiError:
        params = {}
    record = {"format_version": FORMAT_VERSION, "run": index, "status": RunStatus.FAILED.value,
              "params": params, "truth": {}, "wall_time_s": time.perf_counter() - start,
              "n_samples": 0, "error": message}
    return RunOutcome(index, RunStatus.FAILED, record, None, message)
