"""Seeded random traffic over one bridge, with the ground truth a BWIM algorithm is scored on.

Units: times in s, flows in veh/h, speeds in m/s, lengths in m, loads in N.

Arrivals are counted at the **bridge entry** of each direction (x = 0 m for ``left_to_right``,
x = ``bridge_length`` for ``right_to_left``): the time at which a vehicle's front axle reaches
it. In each direction the headways between consecutive arrivals are shifted-exponential,
``h = min_headway + Exp(mean = 3600/flow − min_headway)``: Poisson-like arrivals with a
minimum headway and the exact mean flow (``min_headway = 0`` gives a Poisson process). The
first arrival is one headway after t = 0 and arrivals run until ``duration``.

Each vehicle draws, in this order: its class (``class_mix``), its speed (normal, truncated to
``[minimum, maximum]``) and a payload factor (normal, truncated; multiplies the masses of
:func:`~vbi_ros.traffic.catalogue.payload_overrides`, so every axle load changes
consistently). It drives at constant speed and is created ``approach`` metres before the
entry: ``start_x = -approach`` (left to right) or ``bridge_length + approach`` (right to left),
at ``start_time = arrival_time - approach/speed`` (which may be negative). The ``motion`` of its
scenario ``entry`` is relative to its own ``start_time`` (its t = 0 is ``start_time``);
:func:`scenario_vehicle` shifts it to a common time origin.

Random numbers: ``numpy.random.Generator(PCG64(...))``, one independent stream per direction
spawned from ``SeedSequence(seed)``, so the same spec gives the same list and the traffic in
one direction does not change when the other direction's flow does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from statistics import NormalDist
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from vbi_ros.errors import ScenarioError
from vbi_ros.scenario.build import vehicle_entry
from vbi_ros.traffic.catalogue import apply_overrides, payload_overrides, validate_vehicle

DirectionName = Literal["left_to_right", "right_to_left"]
DIRECTIONS: tuple[DirectionName, ...] = ("left_to_right", "right_to_left")


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{name} = {value!r}: must be a number") from None
    if not math.isfinite(v):
        raise ScenarioError(f"{name} = {value!r}: must be finite")
    return v


_STANDARD_NORMAL = NormalDist()


def ndtr(x: float) -> float:
    """Standard normal CDF Φ(x) (stdlib: scipy.special costs a node 0.4 s of start-up)."""
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def ndtri(p: float) -> float:
    """Inverse of Φ; ±inf at p = 0 and 1 (as scipy.special.ndtri)."""
    if p <= 0.0:
        return -math.inf
    if p >= 1.0:
        return math.inf
    return _STANDARD_NORMAL.inv_cdf(p)


@dataclass(frozen=True)
class TruncatedNormal:
    """Normal distribution N(``mean``, ``std``²) truncated to [``minimum``, ``maximum``].

    ``std = 0`` gives ``mean`` always (it must lie within the bounds).
    """

    mean: float
    std: float
    minimum: float
    maximum: float

    def check(self, name: str, *, positive: bool) -> None:
        """Raise :class:`ScenarioError` (naming ``name``) if the parameters are invalid."""
        mean = _finite(f"{name}.mean", self.mean)
        std = _finite(f"{name}.std", self.std)
        lo = _finite(f"{name}.minimum", self.minimum)
        hi = _finite(f"{name}.maximum", self.maximum)
        if std < 0:
            raise ScenarioError(f"{name}.std = {self.std!r}: must be >= 0")
        if positive and lo <= 0:
            raise ScenarioError(f"{name}.minimum = {self.minimum!r}: must be > 0")
        if hi < lo:
            raise ScenarioError(f"{name}.maximum = {self.maximum!r}: must be >= minimum "
                                f"({self.minimum!r})")
        if std == 0 and not lo <= mean <= hi:
            raise ScenarioError(f"{name}.mean = {self.mean!r}: with std 0 it must lie within "
                                f"[{self.minimum!r}, {self.maximum!r}]")
        if std > 0 and not ndtr((hi - mean) / std) - ndtr((lo - mean) / std) > 1e-12:
            raise ScenarioError(f"{name}: [{self.minimum!r}, {self.maximum!r}] has no "
                                f"probability under N({self.mean!r}, {self.std!r}^2)")

    def sample(self, rng: np.random.Generator) -> float:
        """One draw (inverse-CDF, one uniform number consumed even when ``std`` is 0)."""
        u = float(rng.random())
        if self.std == 0 or self.minimum == self.maximum:
            return float(min(max(self.mean, self.minimum), self.maximum))
        a = float(ndtr((self.minimum - self.mean) / self.std))
        b = float(ndtr((self.maximum - self.mean) / self.std))
        x = self.mean + self.std * float(ndtri(a + u * (b - a)))
        return float(min(max(x, self.minimum), self.maximum))


def speed_distribution(mean: float, std: float, minimum: float, maximum: float) -> TruncatedNormal:
    """A speed distribution [m/s] (all arguments in m/s)."""
    return TruncatedNormal(mean, std, minimum, maximum)


DEFAULT_PAYLOAD = TruncatedNormal(1.0, 0.1, 0.6, 1.3)
"""Payload factor ~ N(1, 0.1²) truncated to [0.6, 1.3]."""

NO_PAYLOAD_VARIATION = TruncatedNormal(1.0, 0.0, 1.0, 1.0)
"""Payload factor always 1 (the preset as it is)."""


def _frozen_map(value: Mapping[Any, Any]) -> Mapping[Any, Any]:
    return MappingProxyType(dict(value))


@dataclass(frozen=True)
class RandomTrafficSpec:
    """Configuration of :func:`generate` (validated on construction; one-line ScenarioError).

    - ``flow``: mean flow per direction [veh/h], ``{"left_to_right": 600, ...}``; a missing
      direction has no traffic.
    - ``class_mix``: ``{class_name: probability}`` (catalogue keys), summing to 1 within 1e-9.
    - ``speeds``: ``{class_name: TruncatedNormal}`` [m/s], one for every class in the mix.
    - ``payload``: ``{class_name: TruncatedNormal}`` payload factor [–]; a class not listed
      uses ``default_payload``.
    - ``duration`` [s]: arrivals at the bridge entry lie in (0, duration].
    - ``bridge_length`` [m], ``approach`` [m] (distance before the entry at creation, >= 0).
    - ``min_headway`` [s]: minimum time between consecutive front-axle arrivals in one
      direction; must be below the mean headway 3600/flow.
    - ``seed``: the random seed.
    """

    flow: Mapping[str, float]
    class_mix: Mapping[str, float]
    speeds: Mapping[str, TruncatedNormal]
    duration: float
    bridge_length: float
    seed: int = 0
    approach: float = 50.0
    min_headway: float = 1.0
    payload: Mapping[str, TruncatedNormal] = field(default_factory=dict)
    default_payload: TruncatedNormal = NO_PAYLOAD_VARIATION

    def __post_init__(self) -> None:
        for name in ("flow", "class_mix", "speeds", "payload"):
            value = getattr(self, name)
            if not isinstance(value, Mapping):
                raise ScenarioError(f"{name} = {value!r}: must be a mapping")
            object.__setattr__(self, name, _frozen_map(value))
        if not isinstance(self.seed, int | np.integer) or isinstance(self.seed, bool) or self.seed < 0:
            raise ScenarioError(f"seed = {self.seed!r}: must be an integer >= 0")
        if _finite("duration", self.duration) <= 0:
            raise ScenarioError(f"duration = {self.duration!r}: must be > 0 s")
        if _finite("bridge_length", self.bridge_length) <= 0:
            raise ScenarioError(f"bridge_length = {self.bridge_length!r}: must be > 0 m")
        if _finite("approach", self.approach) < 0:
            raise ScenarioError(f"approach = {self.approach!r}: must be >= 0 m")
        if _finite("min_headway", self.min_headway) < 0:
            raise ScenarioError(f"min_headway = {self.min_headway!r}: must be >= 0 s")
        for direction, q in self.flow.items():
            if direction not in DIRECTIONS:
                raise ScenarioError(f"flow.{direction}: unknown direction, must be one of "
                                    f"{list(DIRECTIONS)}")
            qv = _finite(f"flow.{direction}", q)
            if qv < 0:
                raise ScenarioError(f"flow.{direction} = {q!r}: must be >= 0 veh/h")
            if qv > 0 and 3600.0 / qv <= self.min_headway:
                raise ScenarioError(f"flow.{direction} = {q!r}: the mean headway 3600/flow = "
                                    f"{3600.0 / qv:.4g} s must exceed min_headway "
                                    f"({self.min_headway!r} s)")
        if not self.class_mix:
            raise ScenarioError("class_mix = {}: give at least one {class_name: probability}")
        total = 0.0
        for name, p in self.class_mix.items():
            pv = _finite(f"class_mix.{name}", p)
            if pv < 0:
                raise ScenarioError(f"class_mix.{name} = {p!r}: a probability must be >= 0")
            total += pv
        if abs(total - 1.0) > 1e-9:
            raise ScenarioError(f"class_mix: probabilities sum to {total!r}, must sum to 1 "
                                "(within 1e-9)")
        for name in self.class_mix:
            if name not in self.speeds:
                raise ScenarioError(f"speeds.{name}: missing speed distribution for a class "
                                    "of class_mix")
        for name, dist in self.speeds.items():
            if name not in self.class_mix:
                raise ScenarioError(f"speeds.{name}: unknown class (not in class_mix "
                                    f"{list(self.class_mix)})")
            if not isinstance(dist, TruncatedNormal):
                raise ScenarioError(f"speeds.{name} = {dist!r}: must be a TruncatedNormal")
            dist.check(f"speeds.{name}", positive=True)
        for name, dist in self.payload.items():
            if name not in self.class_mix:
                raise ScenarioError(f"payload.{name}: unknown class (not in class_mix "
                                    f"{list(self.class_mix)})")
            if not isinstance(dist, TruncatedNormal):
                raise ScenarioError(f"payload.{name} = {dist!r}: must be a TruncatedNormal")
            dist.check(f"payload.{name}", positive=True)
        if not isinstance(self.default_payload, TruncatedNormal):
            raise ScenarioError(f"default_payload = {self.default_payload!r}: must be a "
                                "TruncatedNormal")
        self.default_payload.check("default_payload", positive=True)

    def __hash__(self) -> int:
        return hash((tuple(self.flow.items()), tuple(self.class_mix.items()),
                     tuple(self.speeds.items()), self.duration, self.bridge_length, self.seed,
                     self.approach, self.min_headway, tuple(self.payload.items()),
                     self.default_payload))


@dataclass(frozen=True)
class TrafficVehicle:
    """One generated vehicle and its ground truth.

    ``entry`` is the full scenario vehicle (``name``, ``model``, parameters and ``motion``
    ``{direction, start_x, speed}``, relative to ``start_time``). Times are absolute [s]:
    ``arrival_time`` when the front axle reaches the bridge entry, ``exit_time`` when the rear
    axle leaves the bridge. ``axle_spacing`` [m] is each axle's distance behind the front
    axle, ``static_axle_loads`` [N] (> 0, front to rear) and ``gross_weight`` [N] are those of
    the built engine model. ``payload_factor`` is the factor applied to the preset's masses.
    """

    vehicle_id: int
    class_name: str
    entry: Mapping[str, Any] = field(hash=False)
    start_time: float
    arrival_time: float
    exit_time: float
    speed: float
    direction: DirectionName
    axle_spacing: tuple[float, ...]
    static_axle_loads: tuple[float, ...]
    gross_weight: float
    payload_factor: float = 1.0

    @property
    def axle_arrival_times(self) -> tuple[float, ...]:
        """Time [s] at which each axle reaches the bridge entry (constant speed)."""
        return tuple(self.arrival_time + s / self.speed for s in self.axle_spacing)


def _headways(rng: np.random.Generator, flow: float, min_headway: float,
              duration: float) -> list[float]:
    """Arrival times in (0, duration] of a shifted-exponential renewal process."""
    if flow <= 0:
        return []
    scale = 3600.0 / flow - min_headway
    times: list[float] = []
    t = 0.0
    while True:
        t += min_headway + float(rng.exponential(scale))
        if t > duration:
            return times
        times.append(t)


def _pick_class(rng: np.random.Generator, names: list[str], cumulative: np.ndarray) -> str:
    u = float(rng.random())
    i = int(np.searchsorted(cumulative, u, side="right"))
    return names[min(i, len(names) - 1)]


def generate(spec: RandomTrafficSpec,
             catalogue: Mapping[str, Mapping[str, Any]]) -> list[TrafficVehicle]:
    """Random traffic for ``spec`` from the presets of ``catalogue`` (e.g.
    :func:`~vbi_ros.traffic.catalogue.load_catalogue`), ordered by ``start_time`` (ties: by
    direction, then arrival order) and numbered 0, 1, ... in that order."""
    for name in spec.class_mix:
        if name not in catalogue:
            raise ScenarioError(f"class_mix.{name}: unknown class, the catalogue has "
                                f"{sorted(catalogue)}")
    names = [n for n, p in spec.class_mix.items()]
    cumulative = np.cumsum([float(spec.class_mix[n]) for n in names])
    cumulative /= cumulative[-1]
    streams = np.random.SeedSequence(int(spec.seed)).spawn(len(DIRECTIONS))
    drawn: list[tuple[float, int, int, DirectionName, str, float, float]] = []
    for d_index, (direction, seq) in enumerate(zip(DIRECTIONS, streams)):
        rng = np.random.Generator(np.random.PCG64(seq))
        flow = float(spec.flow.get(direction, 0.0))
        arrivals = _headways(rng, flow, float(spec.min_headway), float(spec.duration))
        for k, arrival in enumerate(arrivals):
            cls = _pick_class(rng, names, cumulative)
            speed = spec.speeds[cls].sample(rng)
            factor = spec.payload.get(cls, spec.default_payload).sample(rng)
            start = arrival - float(spec.approach) / speed
            drawn.append((start, d_index, k, direction, cls, speed, factor))
    drawn.sort(key=lambda item: item[:3])
    length = float(spec.bridge_length)
    out: list[TrafficVehicle] = []
    for vid, (start, _, _, direction, cls, speed, factor) in enumerate(drawn):
        preset = catalogue[cls]
        if factor != 1.0:
            preset = apply_overrides(preset, payload_overrides(preset, factor))
        start_x = -float(spec.approach) if direction == "left_to_right" else length + spec.approach
        entry: dict[str, Any] = {
            "name": f"{cls}_{vid}",
            **{k: v for k, v in preset.items()},
            "motion": {"direction": direction, "start_x": float(start_x), "speed": speed},
        }
        built = vehicle_entry(validate_vehicle(entry, f"traffic vehicle {vid} ({cls})"), vid,
                              length)
        model, motion = built.model, built.motion
        wheelbase = float(model.axle_spacing[-1])
        if direction == "left_to_right":
            x_entry, x_exit = 0.0, length + wheelbase
        else:
            x_entry, x_exit = length, -wheelbase
        loads = tuple(float(f) for f in model.static_wheel_loads)
        if not all(f > 0 for f in loads):
            raise ScenarioError(f"traffic vehicle {vid} ({cls}): static axle loads {loads} N "
                                "must all be > 0 (a wheel lifts off)")
        out.append(TrafficVehicle(
            vehicle_id=vid,
            class_name=cls,
            entry=MappingProxyType(entry),
            start_time=start,
            arrival_time=start + motion.time_at_position(x_entry),
            exit_time=start + motion.time_at_position(x_exit),
            speed=speed,
            direction=direction,
            axle_spacing=tuple(float(s) for s in model.axle_spacing),
            static_axle_loads=loads,
            gross_weight=model.gross_weight,
            payload_factor=factor,
        ))
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def to_ground_truth(v: TrafficVehicle) -> dict[str, Any]:
    """JSON-ready ground truth of one vehicle (all :class:`TrafficVehicle` fields plus
    ``name``, ``axle_arrival_times`` [s], ``wheelbase`` [m] and ``n_axles``)."""
    return {
        "vehicle_id": v.vehicle_id,
        "name": str(v.entry["name"]),
        "class_name": v.class_name,
        "direction": v.direction,
        "start_time": v.start_time,
        "arrival_time": v.arrival_time,
        "exit_time": v.exit_time,
        "speed": v.speed,
        "n_axles": len(v.axle_spacing),
        "axle_spacing": list(v.axle_spacing),
        "wheelbase": v.axle_spacing[-1],
        "axle_arrival_times": list(v.axle_arrival_times),
        "static_axle_loads": list(v.static_axle_loads),
        "gross_weight": v.gross_weight,
        "payload_factor": v.payload_factor,
        "entry": _plain(v.entry),
    }


def scenario_vehicle(v: TrafficVehicle, time_origin: float = 0.0) -> dict[str, Any]:
    """The scenario vehicle entry of ``v`` with its motion shifted so that t = 0 of the
    scenario is ``time_origin`` [s] of the traffic (``start_x`` moved back by
    speed·(start_time − time_origin) in the travel direction)."""
    entry = _plain(v.entry)
    shift = v.speed * (v.start_time - time_origin)
    sign = 1.0 if v.direction == "left_to_right" else -1.0
    entry["motion"]["start_x"] = float(entry["motion"]["start_x"] - sign * shift)
    return dict(entry)
