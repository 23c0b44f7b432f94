"""Run resolution: the parameters and the scenario of run ``index`` of a sweep.

Everything here is a pure function of (sweep file, base scenario, index): the grid point is
``index // n_runs`` (mixed radix, the first grid key varying slowest, like
``itertools.product``), the Monte Carlo sample draws each random key from its own generator
seeded with ``SeedSequence([seed, index, crc32(key)])``, so adding a key never changes the
values drawn for the others, and nothing depends on which worker runs the index or when.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import re
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import ValidationError

from vbi_ros.core.iso8608 import Iso8608Spec, class_gd
from vbi_ros.errors import ProfileError, ScenarioError
from vbi_ros.scenario.load import LoadedScenario, validation_error
from vbi_ros.scenario.model import Scenario
from vbi_ros.sweep.spec import (
    PAYLOAD_SUFFIX,
    PRESET_SUFFIX,
    ChoiceDist,
    Distribution,
    IntegerDist,
    Iso8608Road,
    NormalDist,
    ParamValue,
    SpecialKey,
    Sweep,
    SweepError,
    UniformDist,
)

_TOKEN = re.compile(r"([A-Za-z_]\w*)|\[(\d+)\]")
_VEHICLE = re.compile(r"vehicles\[(\d+)\]\.(.+)")
MAX_TRUNCATION_DRAWS = 10_000


@dataclass(frozen=True)
class ResolvedRun:
    """One run: its parameters, the resolved scenario data and the noise seed.

    ``scenario`` is the scenario mapping (as in a YAML file) after every key was applied; with
    an ISO 8608 road its ``profile`` is the road's mapping (``type: iso8608``), which the
    engine configuration replaces by the generated profile.
    """

    index: int
    params: dict[str, ParamValue]
    scenario: dict[str, Any]
    road: dict[str, Any] | None
    sensor_seed: int
    youngs_modulus: float | None

    def scenario_hash(self) -> str:
        """SHA-256 of the resolved scenario, road and noise seed (what the results depend on)."""
        blob = json.dumps({"scenario": self.scenario, "road": self.road,
                           "sensor_seed": self.sensor_seed}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()


# ---------------------------------------------------------------------------- counting
def grid_size(sweep: Sweep) -> int:
    """Number of grid points (1 without a grid)."""
    return math.prod(len(v) for v in sweep.model.grid.values())


def samples_per_point(sweep: Sweep) -> int:
    """Monte Carlo samples per grid point (1 without ``random``)."""
    return sweep.model.n_runs or 1


def run_count(sweep: Sweep) -> int:
    """Total number of runs: grid points × Monte Carlo samples."""
    return grid_size(sweep) * samples_per_point(sweep)


def grid_point(sweep: Sweep, point: int) -> dict[str, ParamValue]:
    """Values of the grid keys at grid point ``point`` (first key slowest)."""
    out: dict[str, ParamValue] = {}
    rest = point
    items = list(sweep.model.grid.items())
    sizes = [len(v) for _, v in items]
    for (key, values), k in zip(items, range(len(items))):
        stride = math.prod(sizes[k + 1:])
        out[key] = values[rest // stride]
        rest %= stride
    return out


def _rng(seed: int, index: int, key: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, index, zlib.crc32(key.encode())]))


def draw(dist: Distribution, rng: np.random.Generator, where: str) -> ParamValue:
    """One value of ``dist``."""
    if isinstance(dist, UniformDist):
        return float(rng.uniform(dist.low, dist.high))
    if isinstance(dist, NormalDist):
        lo = -math.inf if dist.low is None else dist.low
        hi = math.inf if dist.high is None else dist.high
        for _ in range(MAX_TRUNCATION_DRAWS):
            x = float(rng.normal(dist.mean, dist.std))
            if lo <= x <= hi:
                return x
        raise SweepError(f"{where}: no draw fell in [low, high] in {MAX_TRUNCATION_DRAWS} tries")
    if isinstance(dist, ChoiceDist):
        p = None
        if dist.weights is not None:
            w = np.asarray(dist.weights, dtype=np.float64)
            p = w / w.sum()
        return dist.values[int(rng.choice(len(dist.values), p=p))]
    if isinstance(dist, IntegerDist):
        return int(rng.integers(dist.low, dist.high, endpoint=True))
    raise SweepError(f"{where}: unknown distribution")  # pragma: no cover


def run_parameters(sweep: Sweep, index: int) -> dict[str, ParamValue]:
    """The varied keys' values of run ``index`` (grid keys, then random keys)."""
    n = run_count(sweep)
    if not 0 <= index < n:
        raise SweepError(f"run index {index} out of range (the sweep has {n} runs)")
    m = samples_per_point(sweep)
    params = grid_point(sweep, index // m)
    for key, dist in sweep.model.random.items():
        params[key] = draw(dist, _rng(sweep.model.seed, index, key), f"random.{key}")
    return params


def default_sensor_seed(sweep: Sweep, index: int) -> int:
    """Noise seed of a run when ``sensors.seed`` is not given: derived from (seed, index)."""
    state = np.random.SeedSequence([sweep.model.seed, index,
                                    zlib.crc32(SpecialKey.SENSOR_SEED.value.encode())])
    return int(state.generate_state(1)[0])


# ---------------------------------------------------------------------------- applying keys
def parse_key(key: str) -> list[str | int]:
    """``"vehicles[0].motion.speed"`` → ``["vehicles", 0, "motion", "speed"]``."""
    return [name if name else int(index) for name, index in _TOKEN.findall(key)]


def _join(parts: list[str | int]) -> str:
    text = ""
    for p in parts:
        text += f"[{p}]" if isinstance(p, int) else ("." if text else "") + p
    return text


def set_path(data: dict[str, Any], key: str, value: Any, where: str) -> None:
    """Set ``key`` (a dotted path) in scenario mapping ``data``; missing mappings are created,
    missing list entries are errors."""
    parts = parse_key(key)
    target: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = _join(parts[: i + 1])
        if isinstance(part, int):
            if not isinstance(target, list):
                raise SweepError(f"{where}: '{_join(parts[:i])}' is not a list in the scenario")
            if not 0 <= part < len(target):
                raise SweepError(f"{where}: index {part} out of range ('{_join(parts[:i])}' has "
                                 f"{len(target)} entries in the base scenario)")
        elif not isinstance(target, dict):
            raise SweepError(f"{where}: '{_join(parts[:i])}' is not a mapping in the scenario")
        if last:
            target[part] = copy.deepcopy(value)
            return
        nxt = target[part] if (isinstance(part, int) or part in target) else None
        if nxt is None:
            if isinstance(parts[i + 1], int):
                raise SweepError(f"{where}: '{here}' is not a list in the base scenario "
                                 "(add it there)")
            nxt = {}
            target[part] = nxt
        target = nxt


def get_path(data: dict[str, Any], key: str) -> Any:
    """Value at ``key`` in ``data`` (``None`` if absent)."""
    target: Any = data
    for part in parse_key(key):
        if isinstance(part, int):
            if not isinstance(target, list) or not 0 <= part < len(target):
                return None
        elif not isinstance(target, dict) or part not in target:
            return None
        target = target[part]
    return target


@functools.lru_cache(maxsize=4)
def _vehicle_catalogue(folder: str | None) -> dict[str, dict[str, Any]]:
    from vbi_ros.traffic.catalogue import load_catalogue

    return load_catalogue(folder)


def _vehicle(data: dict[str, Any], i: int, where: str) -> dict[str, Any]:
    vehicles = data.get("vehicles")
    if not isinstance(vehicles, list) or not 0 <= i < len(vehicles):
        size = len(vehicles) if isinstance(vehicles, list) else 0
        raise SweepError(f"{where}: index {i} out of range (the base scenario has {size} vehicles)")
    v = vehicles[i]
    if not isinstance(v, dict):
        raise SweepError(f"{where}: vehicles[{i}] is not a mapping in the base scenario")
    return v


def _apply_preset(data: dict[str, Any], i: int, preset: ParamValue, where: str) -> None:
    catalogue = _vehicle_catalogue(None)
    if not isinstance(preset, str) or preset not in catalogue:
        raise SweepError(f"{where} = {preset!r}: unknown vehicle class (one of {sorted(catalogue)})")
    old = _vehicle(data, i, where)
    new: dict[str, Any] = {k: old[k] for k in ("name", "motion") if k in old}
    new.update(copy.deepcopy(catalogue[preset]))
    data["vehicles"][i] = new


def _apply_payload(data: dict[str, Any], i: int, factor: ParamValue, where: str) -> None:
    from vbi_ros.traffic.catalogue import payload_overrides

    if isinstance(factor, bool) or not isinstance(factor, int | float):
        raise SweepError(f"{where} = {factor!r}: a payload factor must be a number > 0")
    vehicle = _vehicle(data, i, where)
    fields = {k: v for k, v in vehicle.items() if k not in ("name", "motion")}
    try:
        changes = payload_overrides(fields, float(factor))
    except (ScenarioError, KeyError, TypeError, ValueError) as exc:
        raise SweepError(f"{where} = {factor!r}: {exc}") from None
    for key, value in changes.items():
        set_path(vehicle, key, value, where)


def _section(sweep: Sweep, key: str) -> str:
    for section in ("grid", "random", "set"):
        if key in getattr(sweep.model, section):
            return section
    return "set"


def resolve_run(sweep: Sweep, index: int) -> ResolvedRun:
    """Parameters and scenario data of run ``index``.

    Order: ``set`` and the varied keys are gathered; vehicle presets (``vehicles[i].preset``)
    are applied first, then payload factors (``vehicles[i].payload``), then every plain
    scenario key in file order, then the derived ``temperature``.
    """
    model = sweep.model
    params = run_parameters(sweep, index)
    assignments: dict[str, Any] = {**model.set, **params}
    data = copy.deepcopy(sweep.base_data)
    road = model.profile.model_dump() if model.profile is not None else None
    sensor_seed = default_sensor_seed(sweep, index)
    temperature: float | None = None

    def where(key: str) -> str:
        return f"{sweep.source}: {_section(sweep, key)}.{key}"

    for key, value in assignments.items():
        if key.endswith(PRESET_SUFFIX):
            m = _VEHICLE.fullmatch(key)
            assert m is not None
            _apply_preset(data, int(m.group(1)), value, where(key))
    for key, value in assignments.items():
        if key.endswith(PAYLOAD_SUFFIX):
            m = _VEHICLE.fullmatch(key)
            assert m is not None
            _apply_payload(data, int(m.group(1)), value, where(key))
    for key, value in assignments.items():
        if key.endswith(PRESET_SUFFIX) or key.endswith(PAYLOAD_SUFFIX):
            continue
        if key == SpecialKey.SENSOR_SEED.value:
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**32:
                raise SweepError(f"{where(key)} = {value!r}: must be an integer in [0, 2**32)")
            sensor_seed = int(value)
        elif key == SpecialKey.TEMPERATURE.value:
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise SweepError(f"{where(key)} = {value!r}: a temperature must be a number [°C]")
            temperature = float(value)
        elif road is not None and key.startswith("profile."):
            road[key.removeprefix("profile.")] = value
        else:
            set_path(data, key, value, where(key))
    youngs: float | None = None
    if temperature is not None:
        assert model.temperature is not None
        e0 = get_path(data, "bridge.youngs_modulus")
        if isinstance(e0, str):
            try:
                e0 = float(e0)
            except ValueError:
                pass
        if isinstance(e0, bool) or not isinstance(e0, int | float):
            raise SweepError(f"{where('temperature')}: needs a numeric bridge.youngs_modulus "
                             f"in the scenario (got {e0!r})")
        tm = model.temperature
        youngs = float(e0) * (1.0 - tm.coefficient * (temperature - tm.reference))
        set_path(data, "bridge.youngs_modulus", youngs, where("temperature"))
    if road is not None:
        data["profile"] = road
    return ResolvedRun(index, params, data, road, sensor_seed, youngs)


# ---------------------------------------------------------------------------- validation
def validate_run(run: ResolvedRun, sweep: Sweep) -> tuple[LoadedScenario, Iso8608Spec | None]:
    """Validate the resolved scenario with the scenario's own models (so keys added to the
    scenario schema just work) and the ISO road; :class:`ScenarioError` with one line."""
    source = f"{sweep.source} run {run.index}"
    data = dict(run.scenario)
    iso: Iso8608Spec | None = None
    if run.road is not None:
        iso = road_spec(run.road, source)
        data["profile"] = {"type": "smooth"}  # the generated road replaces it in the engine
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise validation_error(exc, source) from None
    text = json.dumps(run.scenario, sort_keys=True, default=str)
    return LoadedScenario(scenario, text, sweep.base_dir, source), iso


def road_spec(road: dict[str, Any], source: str) -> Iso8608Spec:
    """The generator spec of a resolved ISO 8608 road mapping."""
    try:
        model = Iso8608Road.model_validate(road)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"])
        raise SweepError(f"{source}: profile.{field} = {err.get('input')!r}: "
                         f"{err['msg']}") from None
    gd = model.gd_n0 if model.gd_n0 is not None else class_gd(model.road_class)
    try:
        return Iso8608Spec(gd_n0=gd, length=model.length, dx=model.dx, n_min=model.n_min,
                           n_max=model.n_max, waviness=model.waviness, seed=model.seed,
                           skip_draws=model.skip_draws)
    except ProfileError as exc:
        raise SweepError(f"{source}: profile.{exc}") from None

