"""Sensor samples of one sweep run: the live sensor pipeline fed the whole engine record.

:func:`sensor_samples` runs :class:`~vbi_ros.sensors.stream.SensorStream`, restricted to the
planned groups, on the record as one batch (its samples do not depend on the batching, so
they equal a live event's), clips every stream at the event's end, keeps the planned
channels and gives one :class:`GroupSamples` per group: times (m,) [s] and values
(m, channels) in the units of the group's messages (m/s², strain, m, ...). Vehicle groups
hold the channels of every vehicle, named ``vehicles[i].<channel>``.

The probes of the bridge groups are cached per beam (cached beams serve many runs).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.simulate import SimulationConfig
from vbi_ros.core.stepper import StepBatch, VehicleBatch
from vbi_ros.errors import ScenarioError, field_error
from vbi_ros.sensors.catalogue import BridgeSensorGroup
from vbi_ros.sensors.probes import BridgeProbe
from vbi_ros.sensors.stream import SensorStream
from vbi_ros.simtime import from_ns
from vbi_ros.sweep.config import STRUCTURE_CACHE_SIZE
from vbi_ros.sweep.plan import BRIDGE_GROUPS, GroupName, OutputPlan
from vbi_ros.sweep.spec import SweepError

FloatArray = NDArray[np.float64]

END_SLACK = from_ns(1)
"""Samples up to the event's end plus this [s] (one nanosecond of round-off) are kept."""


@dataclass(frozen=True)
class GroupSamples:
    """Samples of one group: times (m,) [s], values (m, channels), channel names."""

    group: GroupName
    channels: tuple[str, ...]
    t: FloatArray
    values: FloatArray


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
    end = t_end + END_SLACK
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


def concat_batches(batches: list[StepBatch], accelerations: bool = True,
                   vehicles: bool = True) -> StepBatch:
    """One batch from consecutive ones, joining only the arrays the sensor models read
    (beam velocities, wheel positions/profiles are left empty)."""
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


__all__ = ["END_SLACK", "GroupSamples", "concat_batches", "sensor_samples", "sensor_stream"]
