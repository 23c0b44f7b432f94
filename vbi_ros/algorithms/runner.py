"""Run a :class:`~vbi_ros.algorithms.base.MonitoringAlgorithm` three ways, with one harness.

* over a **batch result** (``.npz`` or an in-memory result): the catalogue's sensor models
  (:class:`~vbi_ros.sensors.stream.SensorStream`: FIR anti-alias resampling, noise) and the axle
  detectors are applied offline to the stored states, exactly as the live solver applies them;
* over a **live event run offline** (:class:`~vbi_ros.live.event.LiveEvent`, no ROS), e.g. random
  traffic;
* over a **bag** (:func:`run_on_bag`, ``vbi-ros run-algorithm ALGO BAG -o RESULTS.json``);
* and live as a ROS 2 node (:mod:`vbi_ros.nodes.algorithm_runner`).

The :class:`Harness` isolates the algorithm: an exception in any call, or a malformed result
(not a list of JSON-ready dicts with a string ``"kind"``), is recorded as a :class:`Failure`
naming the call, the sample time and the vehicle(s) on the bridge then, and the run carries on.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import sys
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
from numpy.typing import NDArray

from vbi_ros.algorithms.base import (
    AlgorithmContext,
    MonitoringAlgorithm,
    Requirement,
    VehicleGroup,
    build_context,
    parse_vehicle_group,
    vehicle_group,
)
from vbi_ros.algorithms.decode import MessageDecoder, SampleBatcher, VehicleItem
from vbi_ros.core.beam import BeamModel, BeamSpec, build_beam
from vbi_ros.core.simulate import SimulationResult
from vbi_ros.core.stepper import StepBatch, VehicleBatch
from vbi_ros.core.vehicle import VehicleModel
from vbi_ros.errors import VbiError
from vbi_ros.sensors.axle_detectors import AxleDetection, AxleDetector, AxleEvent, crossing_times, detector_array
from vbi_ros.sensors.catalogue import Catalogue, load_catalogue
from vbi_ros.sensors.odometry import CHANNELS as ODOMETRY_CHANNELS
from vbi_ros.sensors.odometry import OdometryStream
from vbi_ros.sensors.stream import Samples, SensorStream

if TYPE_CHECKING:
    from vbi_ros.live.liftoff import LiftoffEvent

FloatArray = NDArray[np.float64]

RESULTS_FORMAT = "vbi_ros.algorithm_results/1"
BUILTIN = {
    "bwim": "vbi_ros.algorithms.bwim:MosesBwim",
    "driveby": "vbi_ros.algorithms.driveby:DriveByFrequency",
}
MAX_FAILURES_KEPT = 200
_METHODS = ("configure", "on_samples", "on_axle_event", "finish", "results")


# ------------------------------------------------------------------------------ algorithms
def load_algorithm(spec: str, params: Mapping[str, Any] | None = None) -> MonitoringAlgorithm:
    """Instantiate ``spec``: a built-in name (``bwim``, ``driveby``), ``module:Class`` or
    ``path/to/file.py:Class``, with keyword ``params``. One-line :class:`VbiError` otherwise."""
    target = BUILTIN.get(spec, spec)
    module_name, sep, cls_name = target.rpartition(":")
    if not sep or not module_name or not cls_name:
        raise VbiError(f"algorithm = {spec!r}: expected a built-in name ({', '.join(sorted(BUILTIN))}) "
                       "or 'module:Class'")
    try:
        if module_name.endswith(".py"):
            path = Path(module_name)
            mod_spec = importlib.util.spec_from_file_location(path.stem, path)
            if mod_spec is None or mod_spec.loader is None:
                raise ImportError(f"cannot load {path}")
            module = importlib.util.module_from_spec(mod_spec)
            sys.modules[path.stem] = module
            mod_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - user code: any import failure is reported
        raise VbiError(f"algorithm = {spec!r}: cannot import {module_name} "
                       f"({type(exc).__name__}: {exc})") from None
    cls = getattr(module, cls_name, None)
    if cls is None:
        raise VbiError(f"algorithm = {spec!r}: {module_name} has no {cls_name!r}")
    missing = [m for m in _METHODS if not callable(getattr(cls, m, None))]
    if missing:
        raise VbiError(f"algorithm = {spec!r}: not a MonitoringAlgorithm (missing {', '.join(missing)})")
    try:
        algo = cls(**dict(params or {}))
    except Exception as exc:  # noqa: BLE001
        raise VbiError(f"algorithm = {spec!r}: cannot be built with parameters {dict(params or {})} "
                       f"({type(exc).__name__}: {exc})") from None
    return algo  # type: ignore[no-any-return]


def requirements_of(algo: object) -> tuple[str, ...]:
    return tuple(str(r.value if hasattr(r, "value") else r) for r in getattr(algo, "requires", ()))


def streamed_of(algo: object) -> frozenset[str] | None:
    """What the algorithm is streamed: its ``uses`` (optional) plus its ``requires``; None
    (everything) when it declares neither."""
    uses = tuple(str(r.value if hasattr(r, "value") else r) for r in getattr(algo, "uses", ()))
    wanted = frozenset(uses + requirements_of(algo))
    return wanted or None


def requirement_of_group(group: str) -> str:
    """The :class:`Requirement` value a sample group belongs to."""
    parsed = parse_vehicle_group(group)
    if parsed is None:
        return group  # strain_gauges, accelerometers, displacements
    return {VehicleGroup.IMU: Requirement.VEHICLE_IMU, VehicleGroup.AXLES: Requirement.VEHICLE_AXLES,
            VehicleGroup.ODOMETRY: Requirement.VEHICLE_ODOMETRY}[parsed[1]].value


# ------------------------------------------------------------------------------ harness
@dataclass(frozen=True)
class Failure:
    """An algorithm call that raised, or a result that was rejected."""

    stage: str  # configure | on_samples | on_axle_event | finish | results
    message: str
    t: float | None = None  # sim time of the data being processed [s]
    vehicles: tuple[str, ...] = ()  # vehicle(s) concerned / on the bridge then
    group: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"stage": self.stage, "message": self.message, "t": self.t,
                "vehicles": list(self.vehicles), "group": self.group}


def _describe(exc: BaseException) -> str:
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _check_result(item: object) -> str | None:
    """Why ``item`` is not a valid result (None if it is)."""
    if not isinstance(item, dict):
        return f"result is a {type(item).__name__}, not a dict"
    if not isinstance(item.get("kind"), str):
        return "result has no string 'kind'"
    try:
        json.dumps(item, allow_nan=False)
    except (TypeError, ValueError) as exc:
        return f"result is not JSON-ready ({exc})"
    return None


class Harness:
    """Feeds one algorithm and keeps its results and failures (see the module docstring)."""

    def __init__(self, algorithm: MonitoringAlgorithm, context: AlgorithmContext,
                 name: str = "") -> None:
        self.algorithm = algorithm
        self.context = context
        self.name = name or type(algorithm).__name__
        self.failures: list[Failure] = []
        self.failure_count = 0
        self._results: list[dict[str, Any]] = []
        self._rejected_ids: set[int] = set()
        self._seen: dict[str, tuple[float, float]] = {}  # vehicle -> first/last axle event
        self._t = 0.0
        self.samples_delivered = 0
        self.events_delivered = 0
        self.streamed = streamed_of(algorithm)
        self.configured = self._call("configure", lambda: algorithm.configure(context))

    # -- bookkeeping
    def _fail(self, failure: Failure) -> None:
        self.failure_count += 1
        if len(self.failures) < MAX_FAILURES_KEPT:
            self.failures.append(failure)

    def vehicles_at(self, t: float) -> tuple[str, ...]:
        """Vehicles seen by the axle detectors around ``t`` (on or near the bridge)."""
        return tuple(n for n, (a, b) in self._seen.items() if a - 1.0 <= t <= b + 3.0)

    def _call(self, stage: str, fn: Callable[[], object], t: float | None = None,
              vehicles: tuple[str, ...] = (), group: str = "") -> bool:
        try:
            fn()
            return True
        except Exception as exc:  # noqa: BLE001 - the harness carries on
            self._fail(Failure(stage, _describe(exc), t, vehicles, group))
            return False

    # -- data
    def samples(self, group: str, channels: tuple[str, ...], t: FloatArray, values: FloatArray) -> None:
        if not self.configured or t.size == 0:
            return
        if self.streamed is not None and requirement_of_group(group) not in self.streamed:
            return  # not among what the algorithm requires/uses
        self._t = float(t[-1])
        parsed = parse_vehicle_group(group)
        who = (parsed[0],) if parsed else self.vehicles_at(float(t[0]))
        tt = np.array(t, dtype=np.float64)
        vv = np.array(values, dtype=np.float64).reshape(tt.size, len(channels))
        tt.flags.writeable = False
        vv.flags.writeable = False
        self.samples_delivered += tt.size
        self._call("on_samples", lambda: self.algorithm.on_samples(group, tuple(channels), tt, vv),
                   float(t[0]), who, group)

    def axle_detection(self, detection: AxleDetection) -> None:
        """An anonymous detection: passed to the algorithm."""
        if not self.configured or (self.streamed is not None and Requirement.AXLE_DETECTORS.value not in self.streamed):
            return
        self.events_delivered += 1
        self._t = max(self._t, detection.t)
        self._call("on_axle_event", lambda: self.algorithm.on_axle_event(detection), detection.t,
                   self.vehicles_at(detection.t), "axle_detectors")

    def axle_truth(self, event: AxleEvent) -> None:
        """Ground truth of a detector event: not passed to the algorithm; only used to name
        the vehicles on the bridge in failure reports."""
        if event.vehicle:
            a, b = self._seen.get(event.vehicle, (event.t, event.t))
            self._seen[event.vehicle] = (min(a, event.t), max(b, event.t))

    def vehicle(self, record: Mapping[str, Any]) -> None:
        """Ground-truth records are not passed to the algorithm."""

    # -- results
    def collect(self) -> list[dict[str, Any]]:
        """Poll ``results()``; return the results that are new since the last poll."""
        if not self.configured:
            return []
        try:
            got = self.algorithm.results()
        except Exception as exc:  # noqa: BLE001
            self._fail(Failure("results", _describe(exc), self._t, self.vehicles_at(self._t)))
            return []
        if not isinstance(got, list):
            self._fail(Failure("results", f"results() returned a {type(got).__name__}, not a list", self._t))
            return []
        new: list[dict[str, Any]] = []
        for k, item in enumerate(got[len(self._results) + len(self._rejected_ids):], start=len(self._results)
                                 + len(self._rejected_ids)):
            why = _check_result(item)
            if why is not None:
                self._rejected_ids.add(k)
                veh = (str(item.get("vehicle")),) if isinstance(item, dict) and "vehicle" in item else ()
                t = item.get("t") if isinstance(item, dict) and isinstance(item.get("t"), (int, float)) else None
                self._fail(Failure("results", f"result #{k} rejected: {why}", t, veh))
                continue
            copy = json.loads(json.dumps(item))
            self._results.append(copy)
            new.append(copy)
        return new

    def finish(self) -> RunReport:
        if self.configured:
            self._call("finish", self.algorithm.finish, self._t)
        self.collect()
        return RunReport(self.name, self.context, list(self._results), list(self.failures),
                         self.failure_count, self.samples_delivered, self.events_delivered)

    @property
    def results(self) -> list[dict[str, Any]]:
        return list(self._results)


@dataclass(frozen=True)
class BagDamage:
    """What :func:`stream_bag` had to skip: damaged (unreadable) chunks, the messages their
    index says they held, and the reader's warnings (one per damaged chunk, naming the file,
    the chunk offset and the reason; or messages on unknown channels). Any of these means the
    algorithm (or the truth) got part of the bag only."""

    damaged_chunks: int = 0
    skipped_messages: int = 0
    warnings: tuple[str, ...] = ()

    @property
    def incomplete(self) -> bool:
        return self.damaged_chunks > 0 or bool(self.warnings)

    def summary(self) -> str:
        """One line naming the damage (the first warning, and how many more)."""
        if not self.warnings:
            return f"{self.damaged_chunks} damaged chunk(s) skipped ({self.skipped_messages} messages)"
        more = len(self.warnings) - 1
        return self.warnings[0] + (f" (and {more} more damaged part(s) of the bag)" if more else "")

    def as_dict(self) -> dict[str, Any]:
        return {"damaged_chunks": self.damaged_chunks, "skipped_messages": self.skipped_messages,
                "warnings": list(self.warnings)}


@dataclass(frozen=True)
class RunReport:
    """What a run produced (written as RESULTS.json by :meth:`write`)."""

    algorithm: str
    context: AlgorithmContext
    results: list[dict[str, Any]]
    failures: list[Failure]
    failure_count: int
    samples_delivered: int
    events_delivered: int
    source: dict[str, Any] = field(default_factory=dict)
    damage: BagDamage = field(default_factory=BagDamage)  # what a bag source skipped

    def as_dict(self) -> dict[str, Any]:
        return {"format": RESULTS_FORMAT, "algorithm": self.algorithm, "source": self.source,
                "context": self.context.as_dict(), "results": self.results,
                "failures": [f.as_dict() for f in self.failures], "failure_count": self.failure_count,
                "samples_delivered": self.samples_delivered, "events_delivered": self.events_delivered}

    def write(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.as_dict(), indent=1, sort_keys=True), encoding="utf-8")


# ------------------------------------------------------------------------------ sinks
class StreamSink(Protocol):
    """Anything that consumes the sensor stream (the harness, a bag writer, ...)."""

    def samples(self, group: str, channels: tuple[str, ...], t: FloatArray, values: FloatArray) -> None: ...

    def axle_detection(self, detection: AxleDetection) -> None: ...

    def axle_truth(self, event: AxleEvent) -> None: ...

    def vehicle(self, record: Mapping[str, Any]) -> None: ...


class LiftoffSink(Protocol):
    """A :class:`StreamSink` that also takes the wheel lift-off events of a live event stepped
    offline (the live node's ``/ground_truth/wheel_liftoff``): optional, sinks without a
    ``liftoff`` method are not given them."""

    def liftoff(self, event: LiftoffEvent) -> None: ...


def _deliver_liftoff(sinks: Sequence[StreamSink], events: Iterable[LiftoffEvent]) -> None:
    takers = [s for s in sinks if callable(getattr(s, "liftoff", None))]
    for ev in events:
        for s in takers:
            cast(LiftoffSink, s).liftoff(ev)


class TruthCollector:
    """A :class:`StreamSink` keeping the ground truth: vehicle records and the truth of every
    axle-detector event (the offline ``/ground_truth/axle_detections``)."""

    def __init__(self) -> None:
        self.vehicles: list[dict[str, Any]] = []
        self.axle_events: list[AxleEvent] = []
        self.damage = BagDamage()  # what a bag source skipped (set by truth_from_bag)

    def samples(self, group: str, channels: tuple[str, ...], t: FloatArray, values: FloatArray) -> None: ...

    def axle_detection(self, detection: AxleDetection) -> None: ...

    def axle_truth(self, event: AxleEvent) -> None:
        self.axle_events.append(event)

    def vehicle(self, record: Mapping[str, Any]) -> None:
        self.vehicles.append(dict(record))

    def axle_truth_records(self) -> list[dict[str, object]]:
        return [e.as_dict() for e in self.axle_events]


# ------------------------------------------------------------------------------ batch results
@dataclass(frozen=True)
class Replay:
    """What is needed to apply the sensor models to a stored result."""

    result: SimulationResult
    beam: BeamModel
    models: tuple[VehicleModel, ...]
    scenario_yaml: str = ""


def replay_from_npz(path: str | Path) -> Replay:
    """Load a result file and rebuild its beam and vehicle models from the stored scenario."""
    from vbi_ros.io.result_npz import read_result
    from vbi_ros.scenario.build import beam_spec, vehicle_entry
    from vbi_ros.scenario.load import parse_scenario

    rf = read_result(path)
    if not rf.scenario_yaml:
        raise VbiError(f"{path}: the result has no scenario_yaml; cannot rebuild the sensor models")
    loaded = parse_scenario(rf.scenario_yaml, Path(path).resolve().parent, str(path))
    sc = loaded.scenario
    beam = build_beam(beam_spec(sc.bridge))
    models = tuple(vehicle_entry(v, i, sc.bridge.length).model for i, v in enumerate(sc.vehicles))
    if len(models) != len(rf.result.vehicles):
        raise VbiError(f"{path}: {len(rf.result.vehicles)} vehicles in the result, "
                       f"{len(models)} in its scenario")
    return Replay(rf.result, beam, models, rf.scenario_yaml)


def _rotational_acceleration(result: SimulationResult) -> FloatArray:
    """Nodal rotation accelerations (not stored in the file): second time derivative of
    ``beam_rot`` by finite differences (only used by accelerometers between nodes)."""
    if result.t.size < 3:
        return np.zeros_like(result.beam_rot)
    vel = np.gradient(result.beam_rot, result.t, axis=0)
    return np.gradient(vel, result.t, axis=0)


def detectors_of(catalogue: Catalogue, length: float) -> tuple[AxleDetector, ...]:
    return tuple(AxleDetector(s.id, float(s.position(length)), s.lane_sign)
                 for s in catalogue.bridge.axle_detectors.sensors)


def ground_truth_of_result(result: SimulationResult) -> list[dict[str, Any]]:
    """Ground-truth records (``/ground_truth/vehicle_list`` fields) of a batch result."""
    out = []
    for i, v in enumerate(result.vehicles):
        entry_x = 0.0 if v.direction > 0 else result.beam_length
        hits = crossing_times(result.t, v.wheel_x[:, :1], entry_x)
        arrival = hits[0][1] if hits else float(result.t[0])
        k = int(np.clip(np.searchsorted(result.t, arrival), 0, result.t.size - 1))
        out.append({"vehicle_id": i, "name": v.name, "model": v.preset, "direction": v.direction,
                    "speed": float(v.speed[k]), "axle_spacing": [float(a) for a in v.axle_spacing],
                    "static_axle_loads": [float(p) for p in v.static_wheel_loads],
                    "gross_weight": float(np.sum(v.static_wheel_loads)), "arrival_time": float(arrival)})
    return out


def stream_result(replay: Replay, catalogue: Catalogue, sinks: Sequence[StreamSink], *, seed: int = 0,
                  noise: bool = True, chunk: int = 10) -> None:
    """Apply the sensor models and axle detectors to a stored result and feed ``sinks``.

    The states are fed in batches of ``chunk`` steps (after the t = 0 snapshot), like the live
    solver's publications; the samples do not depend on ``chunk``.
    """
    res, beam = replay.result, replay.beam
    stream = SensorStream(beam, catalogue, res.dt, seed, noise)
    detectors = detector_array(catalogue.bridge.axle_detectors, beam.length, noise, seed)
    odometry = OdometryStream.of(catalogue, noise, seed)
    for rec in ground_truth_of_result(res):
        for s in sinks:
            s.vehicle(rec)
    for i, (v, model) in enumerate(zip(res.vehicles, replay.models)):
        stream.add_vehicle(i, v.name, model)
    u_full = np.empty((res.t.size, beam.n_dof))
    u_full[:, 0::2], u_full[:, 1::2] = res.beam_disp, res.beam_rot
    a_full = np.empty_like(u_full)
    a_full[:, 0::2], a_full[:, 1::2] = res.beam_acc, _rotational_acceleration(res)
    free = beam.free_dofs
    bounds = [0, 1, *range(1 + chunk, res.t.size, chunk), res.t.size]
    bounds = sorted(set(b for b in bounds if b <= res.t.size))
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        sl = slice(lo, hi)
        vb = {i: VehicleBatch(v.u[sl], v.v[sl], v.a[sl], v.wheel_x[sl], v.wheel_profile[sl],
                              v.wheel_on_beam[sl], v.contact_force[sl]) for i, v in enumerate(res.vehicles)}
        batch = StepBatch(res.t[sl], u_full[sl][:, free], np.zeros((hi - lo, free.size)), a_full[sl][:, free], vb)
        bridge, per_vehicle = stream.process(batch, {i: v.speed[sl] for i, v in enumerate(res.vehicles)},
                                             {i: v.x[sl] for i, v in enumerate(res.vehicles)})
        events = detectors.process(res.t[sl], {i: (v.name, v.wheel_x[sl]) for i, v in enumerate(res.vehicles)})
        _deliver(sinks, bridge, {res.vehicles[i].name: g for i, g in per_vehicle.items()}, events, odometry)


def _deliver(sinks: Sequence[StreamSink], bridge: Iterable[Any], per_vehicle: Mapping[str, Iterable[Any]],
             events: Iterable[AxleEvent], odometry: OdometryStream | None = None) -> None:
    for smp in bridge:
        if smp.group == "bridge_shape" or smp.t.size == 0:
            continue
        for s in sinks:
            s.samples(smp.group, smp.channels, smp.t, smp.values)
    for name, groups in per_vehicle.items():
        for smp in groups:
            if smp.group == "vehicle_state" and odometry is not None and smp.t.size:
                t_o, v_o = odometry.push(name, smp.t, smp.values[:, 0], smp.values[:, 1])
                if t_o.size:
                    g = vehicle_group(name, VehicleGroup.ODOMETRY)
                    for s in sinks:
                        s.samples(g, ODOMETRY_CHANNELS, t_o, v_o)
                continue
            if smp.group == "vehicle_state" or smp.t.size == 0:
                continue
            g = vehicle_group(name, VehicleGroup(smp.group))
            for s in sinks:
                s.samples(g, smp.channels, smp.t, smp.values)
    for e in events:
        detection = e.detection()
        for s in sinks:
            if detection is not None:
                s.axle_detection(detection)
            s.axle_truth(e)


def context_for(catalogue: Catalogue, beam: BeamModel | BeamSpec, source: str) -> AlgorithmContext:
    model = beam if isinstance(beam, BeamModel) else build_beam(beam)
    return build_context(catalogue, model.length, model.spec, tuple(float(f) for f in model.frequencies_hz[:5]),
                         source)


def run_on_result(algorithm: MonitoringAlgorithm, replay: Replay | str | Path,
                  catalogue: Catalogue | None = None, *, seed: int = 0, noise: bool = True,
                  model_beam: BeamSpec | None = None, extra_sinks: Sequence[StreamSink] = (),
                  name: str = "") -> RunReport:
    """Run ``algorithm`` over a batch result (see :func:`stream_result`). ``model_beam`` is the
    bridge model given to the algorithm (default: the simulated beam)."""
    rp = replay if isinstance(replay, Replay) else replay_from_npz(replay)
    cat = catalogue or load_catalogue()
    harness = Harness(algorithm, context_for(cat, model_beam or rp.beam, "result"), name)
    stream_result(rp, cat, [harness, *extra_sinks], seed=seed, noise=noise)
    report = harness.finish()
    return RunReport(**{**report.__dict__, "source": {"kind": "result", "seed": seed, "noise": noise}})


# ------------------------------------------------------------------------------ live event, offline
def stream_event(event: Any, sinks: Sequence[StreamSink], duration: float, steps_per_batch: int = 10,
                 progress: Callable[[float], None] | None = None) -> None:
    """Run a :class:`~vbi_ros.live.event.LiveEvent` (started here) for ``duration`` s of sim
    time and feed its samples, axle events and vehicle records to ``sinks``, and its wheel
    lift-off events (with the end-of-run summaries) to those that take them
    (:class:`LiftoffSink`)."""
    names: dict[int, str] = {}
    odometry = OdometryStream.of(event.sensors.catalogue, event.sensors.noise, event.sensors.seed)

    def feed(lb: Any) -> None:
        for rec in lb.joined:
            names[rec.vehicle_id] = rec.name
            for s in sinks:
                s.vehicle(rec.as_dict())
        _deliver(sinks, lb.bridge, {names[vid]: g for vid, g in lb.vehicles.items() if vid in names},
                 lb.axle_events, odometry)
        _deliver_liftoff(sinks, lb.liftoff_events)

    feed(event.start())
    n_total = int(round(duration / event.dt))
    last_report = 0.0
    while event.stepper.step_index < n_total:
        feed(event.advance(min(steps_per_batch, n_total - event.stepper.step_index)))
        if progress is not None and event.t - last_report >= 10.0:
            last_report = event.t
            progress(event.t)
    _deliver_liftoff(sinks, event.end_summaries())  # the vehicles still in the event, as live


def run_on_event(algorithm: MonitoringAlgorithm, event: Any, duration: float, *,
                 model_beam: BeamSpec | None = None, extra_sinks: Sequence[StreamSink] = (),
                 name: str = "", progress: Callable[[float], None] | None = None) -> RunReport:
    """Run ``algorithm`` over a live event stepped offline (no ROS)."""
    harness = Harness(algorithm, context_for(event.sensors.catalogue, model_beam or event.beam, "event"), name)
    stream_event(event, [harness, *extra_sinks], duration, progress=progress)
    report = harness.finish()
    return RunReport(**{**report.__dict__, "source": {"kind": "event", "duration": duration}})


# ------------------------------------------------------------------------------ bags
def bag_scenario_text(reader: Any) -> str:
    for att in reader.attachments():
        if att.media_type in ("application/yaml", "text/yaml") or att.name.endswith((".yaml", ".yml")):
            return bytes(att.data).decode("utf-8", "replace")
    return ""


def _beam_from_yaml(text: str, source: str) -> BeamModel:
    from vbi_ros.scenario.build import beam_spec
    from vbi_ros.scenario.load import parse_scenario

    return build_beam(beam_spec(parse_scenario(text, Path("."), source).scenario.bridge))


def healthy_model(run_scenario: str, run_source: str, scenario: str | Path | None = None) -> BeamModel:
    """The bridge model an algorithm may know: the model of ``scenario`` (``--scenario``) when
    given, else that of the run's own scenario ``run_scenario`` if it has no ``bridge.damage``.
    A damaged run without ``scenario`` is ambiguous (the algorithm would get the damaged
    bridge) and raises :class:`VbiError`."""
    if scenario is not None:
        try:
            text = Path(scenario).read_text(encoding="utf-8")
        except OSError as exc:
            raise VbiError(f"--scenario {scenario}: cannot read ({exc.strerror})") from None
        return _beam_from_yaml(text, str(scenario))
    from vbi_ros.scenario.load import parse_scenario

    bridge = parse_scenario(run_scenario, Path("."), run_source).scenario.bridge
    if bridge.damage:
        raise VbiError(f"{run_source}: the simulated bridge has bridge.damage ({len(bridge.damage)} entries); "
                       "give the healthy model the operator has with --scenario HEALTHY.yaml (an algorithm "
                       "never gets the simulated, damaged model)")
    return _beam_from_yaml(run_scenario, run_source)


def stream_bag(path: str | Path, catalogue: Catalogue, sinks: Sequence[StreamSink],
               requirements: Sequence[str] = (), streamed: frozenset[str] | None = None) -> BagDamage:
    """Decode the catalogue's topics of a bag and feed ``sinks`` in log-time order; with
    ``streamed`` (Requirement values) only those topics are read and decoded (plus the ground
    truth). Returns what had to be skipped (:class:`BagDamage`: damaged chunks of the topics
    read; the reader skips such a chunk and goes on), so that a caller can refuse to call the
    run complete.

    Raises one :class:`VbiError` listing every requirement the bag has no topic for.
    """
    from rclpy.serialization import deserialize_message

    from vbi_ros.bag.epoch import bag_epoch_ns
    from vbi_ros.bag.reader import BagReader
    from vbi_ros.bag.vehicle_layout import catalogue_for_bag
    from vbi_ros.nodes.ros_support import import_message_type

    with BagReader(path) as reader:
        # stamps -> sim time; the vehicle topics the bag's run recorded
        decoder = MessageDecoder(catalogue_for_bag(reader, catalogue), bag_epoch_ns(reader))
        topics = {t.name: t for t in reader.topics}
        missing = decoder.missing(requirements, topics)
        if missing:
            raise VbiError(f"{path}: the bag lacks topics the algorithm needs: {'; '.join(missing)} "
                           f"(it has {', '.join(sorted(topics)) or 'no topics'})")
        routes = {name: r for name in topics if (r := decoder.route(name)) is not None
                  and (streamed is None or _route_requirement(r) in streamed | {""})}
        classes = {name: import_message_type(topics[name].type) for name in routes}
        batcher = SampleBatcher()

        def push(items: Iterable[Any]) -> None:
            for it in items:
                if isinstance(it, Samples):
                    for s in sinks:
                        s.samples(it.group, it.channels, it.t, it.values)
                elif isinstance(it, VehicleItem):
                    for s in sinks:
                        s.vehicle(it.record)
                elif isinstance(it, AxleEvent):
                    for s in sinks:
                        s.axle_truth(it)
                else:
                    for s in sinks:
                        s.axle_detection(it)

        warnings: list[str] = []
        for m in reader.messages(topics=list(routes), warn=warnings.append):
            route = routes[m.topic]
            try:
                items = decoder.decode(route, deserialize_message(m.data, classes[m.topic]))
            except (ValueError, TypeError) as exc:
                raise VbiError(f"{path}: topic {m.topic}: undecodable message ({exc})") from None
            for it in items:
                if isinstance(it, Samples) and it.t.size == 1:
                    push(batcher.add(it))
                else:
                    if not isinstance(it, Samples):
                        push(batcher.flush())
                    push([it])
        push(batcher.flush())
        return BagDamage(int(reader.damaged_chunks), int(reader.skipped_messages), tuple(warnings))


def _route_requirement(route: Any) -> str:
    """The Requirement value a bag topic route serves ("" for ground truth)."""
    from vbi_ros.algorithms.decode import TopicKind

    kind = route.kind
    if kind in (TopicKind.BRIDGE_CHANNELS, TopicKind.BRIDGE_IMU):
        return str(route.group)
    return {TopicKind.AXLE_EVENTS: Requirement.AXLE_DETECTORS.value,
            TopicKind.VEHICLE_IMU: Requirement.VEHICLE_IMU.value,
            TopicKind.VEHICLE_AXLES: Requirement.VEHICLE_AXLES.value,
            TopicKind.VEHICLE_ODOMETRY: Requirement.VEHICLE_ODOMETRY.value}.get(kind, "")


def run_on_bag(algorithm: MonitoringAlgorithm, path: str | Path, catalogue: Catalogue | None = None, *,
               scenario: str | Path | None = None, name: str = "") -> RunReport:
    """Run ``algorithm`` over a bag. The bridge model comes from ``scenario`` or the scenario
    attached to the bag. Damaged chunks are skipped and recorded in the report's
    ``source["incomplete"]`` (:meth:`BagDamage.as_dict`); callers must not treat such a run as
    complete (``vbi-ros run-algorithm`` exits 1)."""
    from vbi_ros.bag.reader import BagReader

    cat = catalogue or load_catalogue()
    text = ""
    if scenario is None:
        with BagReader(path) as reader:
            text = bag_scenario_text(reader)
        if not text:
            raise VbiError(f"{path}: the bag has no scenario attachment; give the scenario (--scenario)")
    beam = healthy_model(text, f"{path} (attached scenario)", scenario)
    harness = Harness(algorithm, context_for(cat, beam, "bag"), name)
    damage = stream_bag(path, cat, [harness], requirements_of(algorithm), streamed_of(algorithm))
    report = harness.finish()
    source: dict[str, Any] = {"kind": "bag", "path": str(path)}
    if damage.incomplete:  # the algorithm got part of the bag only
        source["incomplete"] = damage.as_dict()
    return RunReport(**{**report.__dict__, "source": source, "damage": damage})


def ground_truth_from_bag(path: str | Path, catalogue: Catalogue | None = None) -> list[dict[str, Any]]:
    """The ``/ground_truth/vehicle_list`` records of a bag."""
    return truth_from_bag(path, catalogue).vehicles


def truth_from_bag(path: str | Path, catalogue: Catalogue | None = None) -> TruthCollector:
    """The vehicle records and the axle-detection truth (``/ground_truth/axle_detections``) of a bag."""
    collector = TruthCollector()
    collector.damage = stream_bag(path, catalogue or load_catalogue(), [collector])
    return collector


def finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


__all__ = ["BUILTIN", "BagDamage", "Failure", "Harness", "Replay", "RunReport", "StreamSink", "context_for",
           "ground_truth_from_bag", "ground_truth_of_result", "load_algorithm", "replay_from_npz",
           "run_on_bag", "run_on_event", "run_on_result", "stream_bag", "stream_event", "stream_result",
           "TruthCollector", "healthy_model", "truth_from_bag"]
