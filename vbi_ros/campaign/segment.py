"""One campaign segment: the bridge at the segment's temperature and damage state, the traffic
of its hour, the ambient vibration, and the records a monitoring system would keep.

Timeline: segment ``i`` starts at ``start + i·every_hours`` (its first record). The engine
starts ``warmup`` seconds earlier at rest (traffic already on its way, the ambient response
spun up: ``warmup`` ≥ 5 decay times 1/(ζ₁ω₁) of the first mode is the default's intent);
records cover [0, length) s of the segment at ``sample_rate``.

Per segment (constant within it, see :mod:`.environment`): the temperature T at mid-segment,
E(T)/E0, the damage state at mid-segment (:mod:`.damage`); EI of every element = scenario EI ×
E(T)/E0 × damage factor, degraded supports replaced by their springs. The beam is rebuilt
(matrices, modes and the engine's factorisation) per segment. Ground truth of the damage:
``damage_levels`` (d(t) of each entry), ``element_ei_factors`` and ``damage_state`` (one record
per entry: type, level and its meaning, e.g. a support's ``vertical_stiffness`` [N/m] in the
segment's model, None while rigid; a crack's depth ratio and EI factor at the crack).

Records (SI; displacement and acceleration positive up):

* ``acc`` (n_acc, n) [m/s²]: dynamic vertical acceleration at the accelerometer nodes (no
  gravity offset), traffic response (coupled engine, :class:`~vbi_ros.core.stepper.CoupledStepper`)
  plus ambient response (:mod:`.ambient`, superposed), plus white noise of density
  ``accel_noise_density`` (std density·√(fs/2)).
* ``strain`` (n_sg, n) [-]: bottom-fibre strain c·M/EI (tension positive, c
  ``neutral_axis_to_bottom``) plus the free thermal strain α_th(T − T0), plus white noise.
* ``temperature`` [°C]: the measured structural temperature (T + N(0, measurement_noise²)).

Sensors sit at the nearest node of the mesh (positions stored). The engine's outputs at
1/dt are decimated to ``sample_rate`` by ``scipy.signal.decimate`` (FIR, zero phase: an
offline anti-alias filter).

Random streams: ``SeedSequence([campaign seed, segment index])`` spawns the traffic, ambient,
noise and temperature-sensor streams, so a segment is the same whichever worker computes it,
in whatever order, and an interrupted campaign resumed gives identical segments.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import timedelta
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal
from numpy.typing import NDArray

from vbi_ros.campaign.ambient import ambient_modal, modal_damping
from vbi_ros.campaign.damage import (
    DamageGrowth,
    DamageKind,
    damage_factors,
    damaged_supports,
    support_index,
)
from vbi_ros.campaign.spec import FORMAT_VERSION, Campaign, CampaignError
from vbi_ros.core.beam import BeamModel, BeamSpec, build_beam
from vbi_ros.core.simulate import SimulationConfig
from vbi_ros.core.stepper import CoupledStepper
from vbi_ros.core.threads import single_blas_thread
from vbi_ros.errors import OutputError, ScenarioError, prefixed
from vbi_ros.io.atomic import write_atomic

FloatArray = NDArray[np.float64]

BATCH_STEPS = 2000
LEAVE_DISTANCE = 10.0  # m past the bridge at which a vehicle leaves the event
TRUE_MODES = 6


@dataclass(frozen=True)
class SegmentData:
    """Records and ground truth of one segment (module docstring)."""

    index: int
    fs: float
    acc: FloatArray
    strain: FloatArray
    temperature: float
    acc_x: FloatArray
    strain_x: FloatArray
    truth: dict[str, Any]


@lru_cache(maxsize=4)
def base_config(path: str, mtime: float) -> SimulationConfig:
    """The bridge scenario's configuration (no vehicles), cached per process."""
    from vbi_ros.scenario import build_config, load_scenario

    return replace(build_config(load_scenario(path)), vehicles=())


def campaign_config(camp: Campaign) -> SimulationConfig:
    p = camp.bridge_path
    return base_config(str(p), p.stat().st_mtime)


def apply_damage(spec: BeamSpec, entries: tuple[DamageGrowth, ...], day: float,
                 node_x: FloatArray) -> tuple[BeamSpec, FloatArray]:
    """(``spec`` with the damage of ``entries`` at ``day``, the damage's EI factors per element):
    element EI factors × the damage factors, supports degraded (:mod:`.damage`)."""
    dmg = damage_factors(entries, day, node_x)
    own = np.asarray(spec.element_ei_factors or np.ones(node_x.size - 1))
    supports = damaged_supports(entries, day, spec.supports, spec.length)
    changes: dict[str, Any] = {"element_ei_factors": tuple(float(f) for f in own * dmg)}
    if supports != spec.supports:
        changes["supports"] = supports
    return replace(spec, **changes), dmg


def segment_beam(camp: Campaign, temperature: float, day: float) -> tuple[BeamModel, float, FloatArray]:
    """(beam, E(T)/E0, damage factors per element) of the bridge at ``temperature`` and ``day``."""
    base = campaign_config(camp).beam
    e_factor = float(camp.stiffness.factor(temperature))
    if not e_factor > 0.05:
        raise OutputError(f"temperature {temperature:.3g} °C gives E(T)/E0 = {e_factor:.3g}: "
                          "check stiffness.coefficient / freezing_coefficient")
    own = np.asarray(base.spec.element_ei_factors or np.ones(base.n_elements))
    scaled = replace(base.spec, element_ei_factors=tuple(float(f) for f in own * e_factor))
    spec, dmg = apply_damage(scaled, camp.damage, day, base.node_x)
    return build_beam(spec), e_factor, dmg


def check_damage(camp: Campaign) -> None:
    """Refuse, with a :class:`CampaignError` naming the field, damage that does not fit the
    bridge (a crack off the beam, a support degradation where there is no support, or of a
    rigid support without ``stiffness``): every entry applied at its final level."""
    base = campaign_config(camp).beam
    for i, d in enumerate(camp.damage):
        if d.x is not None and not 0.0 <= d.x <= base.length:
            allowed = f"must lie on the bridge, 0 <= x <= {base.length:g} m"
            error = CampaignError(f"{camp.source}: damage[{i}].x = {d.x:g}: {allowed}")
            error.field, error.value, error.allowed = f"damage[{i}].x", d.x, allowed
            raise error
    try:
        apply_damage(base.spec, camp.damage, math.inf, base.node_x)
    except ScenarioError as exc:
        raise prefixed(exc, camp.source, CampaignError) from None


def damage_truth(beam: BeamModel, entries: tuple[DamageGrowth, ...], day: float) -> list[dict[str, Any]]:
    """The ``damage_state`` ground truth: :meth:`DamageGrowth.state` of each entry at ``day``,
    a support entry with its support's vertical stiffness [N/m] in ``beam`` (None: rigid)."""
    out = []
    for e in entries:
        rec = e.state(day)
        if e.kind is DamageKind.SUPPORT_DEGRADATION and e.x is not None:
            j = support_index(beam.spec.supports, e.x, beam.length)
            k = beam.spec.supports[j].vertical_stiffness if j is not None else math.inf
            rec["vertical_stiffness"] = None if math.isinf(k) else float(k)
        out.append(rec)
    return out


def nominal_beam(camp: Campaign) -> BeamModel:
    """The design model the SHM pipeline knows: the bridge at the reference temperature,
    undamaged."""
    return segment_beam(camp, camp.stiffness.reference_temperature, -math.inf)[0]


def _nearest_nodes(beam: BeamModel, xs: list[float]) -> NDArray[np.intp]:
    return np.array([int(np.argmin(np.abs(beam.node_x - x))) for x in xs], dtype=np.intp)


def segment_seeds(camp: Campaign, index: int) -> list[np.random.SeedSequence]:
    """Traffic, ambient, noise and temperature-sensor streams of segment ``index``."""
    return np.random.SeedSequence([int(camp.model.seed), int(index)]).spawn(4)


def _traffic(camp: Campaign, beam: BeamModel, when: Any, duration: float, seed: int) -> list[Any]:
    from vbi_ros.traffic.defaults import CAR_SPEED, TRUCK_SPEED
    from vbi_ros.traffic.random_traffic import DEFAULT_PAYLOAD, RandomTrafficSpec, generate, speed_distribution

    flows = {d: q for d, q in camp.traffic.flows(when).items() if q > 0}
    if not flows:
        return []
    mix = camp.traffic.mix(when)
    spec = RandomTrafficSpec(
        flow=flows, class_mix=mix,
        speeds={c: speed_distribution(*(CAR_SPEED if c == "car" else TRUCK_SPEED)) for c in mix},
        duration=duration, bridge_length=beam.length, seed=seed,
        payload={c: DEFAULT_PAYLOAD for c in mix if c != "car"})
    return generate(spec, _catalogue())


@lru_cache(maxsize=1)
def _catalogue() -> Any:
    from vbi_ros.traffic.catalogue import load_catalogue

    return load_catalogue()


def _run_traffic(camp: Campaign, beam: BeamModel, vehicles: list[Any], dt: float, n_steps: int,
                 acc_dofs: NDArray[np.intp], gauge_nodes: NDArray[np.intp]) -> tuple[FloatArray, FloatArray, int]:
    """Coupled engine over ``n_steps`` with vehicles joining at their start time and leaving
    ``LEAVE_DISTANCE`` past the bridge (as :class:`~vbi_ros.live.event.LiveEvent`). Returns the
    accelerations (n_steps + 1, n_acc) at ``acc_dofs`` (free-DOF indices), the nodal bending
    moments (n_steps + 1, n_sg) at ``gauge_nodes`` and the number of vehicles that joined."""
    from vbi_ros.scenario.build import vehicle_entry
    from vbi_ros.traffic.catalogue import validate_vehicle
    from vbi_ros.traffic.defaults import injection

    config = campaign_config(camp)
    acc = np.zeros((n_steps + 1, acc_dofs.size))
    bm = np.zeros((n_steps + 1, gauge_nodes.size))
    if not vehicles:
        return acc, bm, 0
    queue = []
    for k, tv in enumerate(vehicles):
        start, entry = injection(tv)
        ve = vehicle_entry(validate_vehicle(entry, f"traffic vehicle {k}"), k, beam.length)
        queue.append((start, k, ve))
    queue.sort(key=lambda q: (q[0], q[1]))
    bm_map = gauge_map(beam, gauge_nodes)
    stepper = CoupledStepper(beam, config.profile, replace(config.options, dt=dt))
    done, qi = 0, 0
    length = beam.length
    while done < n_steps:
        while qi < len(queue) and queue[qi][0] <= stepper.t + 0.5 * dt:
            ve = queue[qi][2]
            stepper.add_vehicle(ve.model, replace(ve.motion, t_start=stepper.t), ve.name)
            qi += 1
        n = min(BATCH_STEPS, n_steps - done)
        if qi < len(queue):
            n = max(1, min(n, math.ceil((queue[qi][0] - stepper.t) / dt - 0.5)))
        batch = stepper.advance(n)
        acc[done + 1:done + 1 + n] = batch.beam_a[:, acc_dofs]
        bm[done + 1:done + 1 + n] = batch.beam_u @ bm_map
        done += n
        for st in stepper.vehicles:
            m = st.motion
            rear = float(m.position(stepper.t)) - int(m.direction) * st.model.wheelbase
            beyond = rear - length if int(m.direction) > 0 else -rear
            if beyond > LEAVE_DISTANCE:
                stepper.remove_vehicle(st.vehicle_id)
    return acc, bm, qi


def gauge_map(beam: BeamModel, gauge_nodes: NDArray[np.intp]) -> FloatArray:
    """G (n_free, n_sg): nodal bending moments at ``gauge_nodes`` = u_free @ G (the BM is
    linear in the displacements)."""
    return np.ascontiguousarray(beam.bending_moment(beam.expand(np.eye(beam.n_free)))[:, gauge_nodes])


def simulate_segment(camp: Campaign, index: int) -> SegmentData:
    """Simulate segment ``index`` (module docstring)."""
    with single_blas_thread():
        return _simulate_segment(camp, index)


def _simulate_segment(camp: Campaign, index: int) -> SegmentData:
    wall = time.perf_counter()
    m = camp.model
    seg = m.segment
    config = campaign_config(camp)
    dt = float(seg.dt or config.options.dt)
    fs = float(seg.sample_rate)
    factor = int(round(1.0 / (dt * fs)))
    if factor < 1 or abs(factor * dt * fs - 1.0) > 1e-9:
        raise OutputError(f"segment.sample_rate = {fs:g} Hz: must divide 1/dt = {1 / dt:g} Hz")
    t0_h = camp.segment_start_hours(index)
    mid_h = t0_h + seg.length / 7200.0
    when = camp.start + timedelta(hours=t0_h)
    temperature = float(camp.temperature.history(camp.start, np.array([mid_h]))[0])
    beam, e_factor, dmg = segment_beam(camp, temperature, mid_h / 24.0)
    s_traffic, s_ambient, s_noise, s_temp = segment_seeds(camp, index)

    n_warm = int(round(seg.warmup / dt))
    n_rec = int(round(seg.length * fs))
    n_steps = n_warm + n_rec * factor + 8 * factor  # a margin for the decimation filter's end
    acc_nodes = _nearest_nodes(beam, list(m.sensors.accelerometers))
    sg_nodes = _nearest_nodes(beam, list(m.sensors.strain_gauges))
    acc_dofs = beam.full_to_free[2 * acc_nodes]
    if np.any(acc_dofs >= beam.n_free):
        bad = float(beam.node_x[acc_nodes[int(np.argmax(acc_dofs >= beam.n_free))]])
        raise OutputError(f"sensors.accelerometers: x = {bad:g} m is a fixed support (reads nothing)")

    vehicles = _traffic(camp, beam, when, n_steps * dt, int(s_traffic.generate_state(1)[0]))
    acc, bm, n_joined = _run_traffic(camp, beam, vehicles, dt, n_steps, acc_dofs, sg_nodes)

    n_modes = 0
    if camp.ambient.enabled:
        amb = ambient_modal(beam, camp.ambient, dt, n_steps + 1,
                            np.random.Generator(np.random.PCG64(s_ambient)))
        acc += amb.qdd @ amb.phi[acc_dofs].T
        bm += amb.q @ (amb.phi.T @ gauge_map(beam, sg_nodes))  # (n_modes, n_sg) modal moments
        n_modes = int(amb.modes.size)

    def record(x: FloatArray) -> FloatArray:
        y = scipy.signal.decimate(x, factor, ftype="fir", axis=0, zero_phase=True) if factor > 1 else x
        return np.ascontiguousarray(y[n_warm // factor:n_warm // factor + n_rec].T)

    ei = beam.element_ei
    ei_node = np.concatenate([[ei[0]], 0.5 * (ei[:-1] + ei[1:]), [ei[-1]]])[sg_nodes]
    c = m.sensors.neutral_axis_to_bottom
    rng = np.random.Generator(np.random.PCG64(s_noise))
    acc_rec = record(acc)
    acc_rec += m.sensors.accel_noise_density * math.sqrt(fs / 2) * rng.standard_normal(acc_rec.shape)
    strain_rec = record(bm) * (c / ei_node)[:, None] + camp.stiffness.thermal_strain(temperature)
    strain_rec += m.sensors.strain_noise * rng.standard_normal(strain_rec.shape)
    t_meas = temperature + m.temperature.measurement_noise * float(
        np.random.Generator(np.random.PCG64(s_temp)).standard_normal())

    freqs = beam.frequencies_hz[:TRUE_MODES]
    truth = {
        "format_version": FORMAT_VERSION,
        "campaign": camp.name,
        "fingerprint": camp.fingerprint(),
        "index": index,
        "start": when.isoformat(),
        "start_hours": t0_h,
        "mid_day": mid_h / 24.0,
        "length_s": seg.length,
        "sample_rate": fs,
        "dt": dt,
        "temperature": temperature,
        "temperature_measured": t_meas,
        "e_factor": e_factor,
        "stiffness_drift_bound": camp.stiffness.drift_bound(camp.temperature.max_rate(),
                                                            seg.length / 3600.0, temperature),
        "damage_levels": [d.level(mid_h / 24.0) for d in camp.damage],
        "damage_min_factor": float(dmg.min()),
        "element_ei_factors": [float(f) for f in e_factor * dmg],
        "damage_state": damage_truth(beam, camp.damage, mid_h / 24.0),
        "true_frequencies_hz": [float(f) for f in freqs],
        "true_damping_ratios": [float(z) for z in modal_damping(beam, 2 * np.pi * freqs)],
        "flows_veh_h": camp.traffic.flows(when),
        "vehicles": n_joined,
        "ambient_modes": n_modes,
        "accelerometer_x": [float(x) for x in beam.node_x[acc_nodes]],
        "strain_gauge_x": [float(x) for x in beam.node_x[sg_nodes]],
        "wall_time_s": time.perf_counter() - wall,
    }
    return SegmentData(index, fs, acc_rec, strain_rec, t_meas, beam.node_x[acc_nodes],
                       beam.node_x[sg_nodes], truth)


# ------------------------------------------------------------------------------ files
def segment_stem(index: int) -> str:
    return f"seg_{index:05d}"


FORMAT_SUFFIX = {"npz": ".npz", "parquet": ".parquet", "bag": ""}
"""File name suffix of each segment format (a bag is the folder ``seg_NNNNN/``)."""


def segment_path(folder: Path, index: int, fmt: str) -> Path:
    """Where segment ``index`` of campaign folder ``folder`` is stored in format ``fmt``."""
    return folder / "segments" / (segment_stem(index) + FORMAT_SUFFIX[fmt])


def segment_index(path: Path) -> int | None:
    """The index of a segment file or bag folder ``seg_NNNNN[.suffix]``, None for other names."""
    stem = path.name.split(".", 1)[0]
    if not stem.startswith("seg_") or path.name.startswith("."):
        return None
    try:
        return int(stem.removeprefix("seg_"))
    except ValueError:
        return None


def to_npz_bytes(data: SegmentData) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, acc=data.acc, strain=data.strain, fs=data.fs,
                        temperature=data.temperature, acc_x=data.acc_x, strain_x=data.strain_x,
                        truth_json=json.dumps(data.truth, sort_keys=True))
    return buf.getvalue()


def to_parquet_bytes(data: SegmentData) -> bytes:
    """A wide table: ``t`` [s from the segment start], one column per channel
    (``acc_x<m>`` [m/s²], ``strain_x<m>`` [-]); the ground truth as JSON in the schema
    metadata (``vbi_ros.truth``) and the measured temperature in ``vbi_ros.temperature``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = data.acc.shape[1]
    cols: dict[str, Any] = {"t": pa.array(np.arange(n) / data.fs)}
    for x, row in zip(data.acc_x, data.acc):
        cols[f"acc_x{x:g}"] = pa.array(row)
    for x, row in zip(data.strain_x, data.strain):
        cols[f"strain_x{x:g}"] = pa.array(row)
    table = pa.table(cols).replace_schema_metadata({
        "vbi_ros.truth": json.dumps(data.truth, sort_keys=True),
        "vbi_ros.temperature": repr(data.temperature),
    })
    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    return buf.getvalue()


def encode(data: SegmentData, formats: list[str]) -> dict[str, bytes]:
    """{suffix: file bytes} of the requested formats."""
    out: dict[str, bytes] = {}
    if "npz" in formats:
        out[".npz"] = to_npz_bytes(data)
    if "parquet" in formats:
        out[".parquet"] = to_parquet_bytes(data)
    return out


def write_segment(folder: Path, index: int, files: dict[str, bytes], bag: dict[str, bytes] | None = None) -> None:
    """Write each file atomically, the bag folder (``bag``: its files) first, the .npz (or the
    only file) last."""
    seg_dir = folder / "segments"
    if bag is not None:
        from vbi_ros.campaign.segment_bag import install_bag

        install_bag(seg_dir / segment_stem(index), bag)
    for suffix in sorted(files, key=lambda s: s == ".npz"):
        write_atomic(seg_dir / (segment_stem(index) + suffix), _bytes_writer(files[suffix]))


def _bytes_writer(payload: bytes) -> Callable[[Path], None]:
    def write(path: Path) -> None:
        path.write_bytes(payload)

    return write


def read_segment(path: Path) -> SegmentData:
    """A segment file (.npz or .parquet) or bag folder."""
    if path.is_dir():
        from vbi_ros.campaign.segment_bag import read_segment_bag

        return read_segment_bag(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        meta = table.schema.metadata or {}
        truth = json.loads(meta[b"vbi_ros.truth"])
        acc = np.array([table.column(c).to_numpy() for c in table.column_names if c.startswith("acc_")])
        strain = np.array([table.column(c).to_numpy() for c in table.column_names if c.startswith("strain_")])
        return SegmentData(int(truth["index"]), float(truth["sample_rate"]), acc,
                           strain.reshape(-1, acc.shape[1]), float(meta[b"vbi_ros.temperature"]),
                           np.array(truth["accelerometer_x"]), np.array(truth["strain_gauge_x"]), truth)
    with np.load(path) as z:
        truth = json.loads(str(z["truth_json"]))
        return SegmentData(int(truth["index"]), float(z["fs"]), z["acc"], z["strain"],
                           float(z["temperature"]), z["acc_x"], z["strain_x"], truth)


def read_truth(path: Path) -> dict[str, Any] | None:
    """The ground truth of a segment file or bag folder, None if unreadable."""
    if path.is_dir():
        from vbi_ros.campaign.segment_bag import read_bag_truth

        return read_bag_truth(path)
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            meta = pq.read_schema(path).metadata or {}
            return dict(json.loads(meta[b"vbi_ros.truth"]))
        with np.load(path) as z:
            return dict(json.loads(str(z["truth_json"])))
    except Exception:  # noqa: BLE001 - a damaged file is recomputed
        return None
