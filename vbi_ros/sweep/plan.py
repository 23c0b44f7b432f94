"""The output plan of a sweep: which sensor groups are stored, at which rates [Hz], with
which channels, and the sensor catalogue (rates overridden) they come from.

The plan is checked against the catalogue once (:func:`output_plan`) and cached per process
by the sweep's fingerprint (:func:`cached_plan`); its :meth:`OutputPlan.digest` goes into
every run's record (``outputs_sha256``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from vbi_ros.sensors.catalogue import Catalogue, load_catalogue
from vbi_ros.sweep.spec import Sweep, SweepError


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
        """SHA-256 (hex) of the groups, channels, catalogue and noise flag."""
        blob = json.dumps({"groups": [[g.group.value, g.rate, g.channels] for g in self.groups],
                           "catalogue": self.catalogue.model_dump(mode="json"),
                           "noise": self.noise}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()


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
    """:func:`output_plan` of ``sweep``, cached per process by its fingerprint."""
    key = sweep.fingerprint()
    plan = _PLANS.get(key)
    if plan is None:
        plan = _PLANS[key] = output_plan(sweep)
    return plan


__all__ = ["BRIDGE_GROUPS", "VEHICLE_GROUPS", "GroupName", "GroupPlan", "OutputPlan", "cached_plan",
           "output_plan"]
