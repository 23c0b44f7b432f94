"""Sweep files: the pydantic schema and the loader (reference: docs/sweep.md).

A sweep file names a base scenario and the scenario keys to vary, as a full-factorial
``grid`` and/or Monte Carlo ``random`` draws (``n_runs`` per grid point, ``seed``), plus the
sensor ``outputs`` to keep. Every problem is a :class:`SweepError` with one line naming the
field, like scenario files.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from vbi_ros.errors import ScenarioError, prefixed, shown
from vbi_ros.scenario.load import safe_yaml
from vbi_ros.scenario.reader import read_text

ParamValue = float | int | str | bool
"""A parameter value: a number, a word (e.g. a preset name) or a flag."""

_FLOAT_WORD = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+")


def _number_word(value: object) -> object:
    """YAML 1.1 reads ``3.5e10`` (no sign in the exponent) as text; make it the number."""
    if isinstance(value, str) and _FLOAT_WORD.fullmatch(value.strip()):
        return float(value)
    return value


Value = Annotated[ParamValue, BeforeValidator(_number_word)]

FORMAT_VERSION = 1
"""Version of the dataset layout written by this module (stored in every run file)."""


class SweepError(ScenarioError):
    """A sweep file is invalid, or an existing dataset does not match it."""


class DistributionKind(str, Enum):
    """Monte Carlo distributions."""

    UNIFORM = "uniform"
    NORMAL = "normal"
    CHOICE = "choice"
    INTEGER = "integer"


class SpecialKey(str, Enum):
    """Keys that are not plain scenario paths (see docs/sweep.md)."""

    TEMPERATURE = "temperature"
    SENSOR_SEED = "sensors.seed"


PRESET_SUFFIX = ".preset"
PAYLOAD_SUFFIX = ".payload"

_KEY = re.compile(r"[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*")
_VEHICLE_SPECIAL = re.compile(r"vehicles\[(\d+)\]\.(preset|payload)")

RESERVED_COLUMNS = frozenset({"run", "status", "error", "wall_time_s", "file", "n_samples",
                              "sensor_seed"})
"""Columns of ``runs.parquet`` that a parameter key cannot be called."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Number = Annotated[float, Field(allow_inf_nan=False)]


class UniformDist(_Strict):
    """Uniform on [low, high)."""

    distribution: Literal[DistributionKind.UNIFORM]
    low: Number
    high: Number

    @model_validator(mode="after")
    def _ordered(self) -> UniformDist:
        if not self.high > self.low:
            raise ValueError(f"high ({self.high}) must be greater than low ({self.low})")
        return self


class NormalDist(_Strict):
    """Normal(mean, std), optionally truncated to [low, high] by redrawing."""

    distribution: Literal[DistributionKind.NORMAL]
    mean: Number
    std: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    low: Number | None = None
    high: Number | None = None

    @model_validator(mode="after")
    def _window(self) -> NormalDist:
        lo = -math.inf if self.low is None else self.low
        hi = math.inf if self.high is None else self.high
        if not hi > lo:
            raise ValueError(f"high ({self.high}) must be greater than low ({self.low})")
        if not lo <= self.mean + 4 * self.std and hi >= self.mean - 4 * self.std:
            raise ValueError("the truncation window [low, high] lies more than 4 std from the mean")
        return self


class ChoiceDist(_Strict):
    """One of ``values`` (with optional ``weights``, normalised)."""

    distribution: Literal[DistributionKind.CHOICE]
    values: Annotated[list[Value], Field(min_length=1)]
    weights: list[Annotated[float, Field(ge=0, allow_inf_nan=False)]] | None = None

    @model_validator(mode="after")
    def _weights(self) -> ChoiceDist:
        if self.weights is not None:
            if len(self.weights) != len(self.values):
                raise ValueError(f"'weights' needs {len(self.values)} entries (one per value), "
                                 f"got {len(self.weights)}")
            if not sum(self.weights) > 0:
                raise ValueError("'weights' must not all be 0")
        return self


class IntegerDist(_Strict):
    """An integer uniform on [low, high] (both included), e.g. a road seed."""

    distribution: Literal[DistributionKind.INTEGER]
    low: int
    high: int

    @model_validator(mode="after")
    def _ordered(self) -> IntegerDist:
        if not self.high >= self.low:
            raise ValueError(f"high ({self.high}) must be >= low ({self.low})")
        return self


Distribution = Annotated[UniformDist | NormalDist | ChoiceDist | IntegerDist,
                         Field(discriminator="distribution")]


class TemperatureModel(_Strict):
    """Derived key ``temperature`` [°C]: E(T) = E0·(1 − coefficient·(T − reference)), E0 being
    the run's ``bridge.youngs_modulus`` (after any other key)."""

    reference: Number = 20.0
    coefficient: Annotated[float, Field(allow_inf_nan=False)]


class Iso8608Road(_Strict):
    """An ISO 8608 random road generated for every run (``vbi_ros.core.iso8608``), replacing
    the base scenario's profile; its fields are the keys ``profile.<field>``."""

    type: Literal["iso8608"] = "iso8608"
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = "A"
    gd_n0: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None  # default: class mean
    seed: Annotated[int, Field(ge=0, lt=2**32)] = 1
    length: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 1000.0
    dx: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.01
    n_min: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 0.01
    n_max: Annotated[float, Field(gt=0, allow_inf_nan=False)] = 4.0
    waviness: Number = 2.0
    skip_draws: Annotated[int, Field(ge=0)] = 0


class OutputsSpec(_Strict):
    """Which sensor groups/channels to store and how."""

    groups: list[str] | None = None  # default: the catalogue's bridge groups with sensors
    channels: dict[str, list[str]] = {}
    noise: bool = True
    sample_rate: dict[str, Annotated[float, Field(gt=0, le=100000, allow_inf_nan=False)]] = {}
    catalogue: str | None = None  # default: msgs_config/sensors.yaml


class SweepModel(_Strict):
    """A complete sweep file."""

    name: str = "sweep"
    description: str = ""
    base: str
    seed: Annotated[int, Field(ge=0)] = 0
    set: dict[str, Any] = {}  # constant overrides applied to every run
    grid: dict[str, Annotated[list[Value], Field(min_length=1)]] = {}
    random: dict[str, Distribution] = {}
    n_runs: Annotated[int, Field(ge=1)] | None = None
    profile: Iso8608Road | None = None
    temperature: TemperatureModel | None = None
    outputs: OutputsSpec = OutputsSpec()

    @model_validator(mode="after")
    def _consistent(self) -> SweepModel:
        if self.random and self.n_runs is None:
            raise ValueError("'random' needs 'n_runs' (Monte Carlo samples per grid point)")
        return self


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the model, the base scenario (parsed YAML and text) and folders."""

    model: SweepModel
    source: str
    base_path: Path
    base_data: dict[str, Any]
    base_text: str
    base_dir: Path
    sweep_dir: Path

    @property
    def keys(self) -> tuple[str, ...]:
        """The varied keys: grid keys then random keys, in file order."""
        return (*self.model.grid, *self.model.random)

    def fingerprint(self) -> str:
        """Hash of what determines the runs (the sweep model and the base scenario text)."""
        blob = json.dumps({"sweep": self.model.model_dump(mode="json"), "base": self.base_text},
                          sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()


def _check_key(section: str, key: str, model: SweepModel) -> None:
    where = f"{section}.{key}"
    if _KEY.fullmatch(key) is None:
        raise SweepError(f"{where}: not a scenario key (use e.g. 'vehicles[0].motion.speed', "
                         "'bridge.youngs_modulus' or 'profile.seed')")
    if key in RESERVED_COLUMNS:
        raise SweepError(f"{where}: '{key}' is a reserved column name of runs.parquet")
    if key == SpecialKey.TEMPERATURE.value and model.temperature is None:
        raise SweepError(f"{where}: the derived key 'temperature' needs a 'temperature:' section "
                         "({reference: T0, coefficient: alpha})")
    if key.startswith("profile.") and model.profile is not None:
        field = key.removeprefix("profile.")
        if field not in Iso8608Road.model_fields or field == "type":
            raise SweepError(f"{where}: unknown field of the ISO 8608 road (one of "
                             f"{sorted(f for f in Iso8608Road.model_fields if f != 'type')})")
    if key.endswith(PRESET_SUFFIX) or key.endswith(PAYLOAD_SUFFIX):
        if _VEHICLE_SPECIAL.fullmatch(key) is None:
            raise SweepError(f"{where}: '{key.rsplit('.', 1)[1]}' applies to a vehicle: "
                             "use 'vehicles[<i>].preset' / 'vehicles[<i>].payload'")


def _check_keys(model: SweepModel) -> None:
    for section in ("set", "grid", "random"):
        for key in getattr(model, section):
            _check_key(section, key, model)
    both = set(model.grid) & set(model.random)
    if both:
        key = sorted(both)[0]
        raise SweepError(f"random.{key}: the key is also in 'grid' (vary it in one of them)")
    fixed = set(model.set) & (set(model.grid) | set(model.random))
    if fixed:
        key = sorted(fixed)[0]
        raise SweepError(f"set.{key}: the key is also varied in 'grid'/'random'")


def parse_sweep(text: str, sweep_dir: Path, source: str = "sweep") -> Sweep:
    """Validate sweep YAML ``text`` (relative paths are relative to ``sweep_dir``)."""
    data = safe_yaml(text, source, SweepError)
    if not isinstance(data, dict):
        raise SweepError(f"{source}: a sweep file must be a YAML mapping with 'base' and "
                         f"'grid' and/or 'random' (got {type(data).__name__})")
    try:
        model = SweepModel.model_validate(data)
    except ValidationError as exc:
        raise SweepError(_format(exc, source)) from None
    try:
        _check_keys(model)
    except SweepError as exc:
        raise prefixed(exc, source) from None
    base_path = Path(model.base)
    if not base_path.is_absolute():
        base_path = sweep_dir / base_path
    if not base_path.exists():
        raise SweepError(f"{source}: base = {model.base!r}: no such scenario file "
                         f"({base_path})") from None
    try:
        base_text = read_text(base_path, "scenario", SweepError)
        base_data = safe_yaml(base_text, str(base_path), SweepError)
    except SweepError as exc:
        raise prefixed(exc, f"{source}: base = {shown(model.base)}") from None
    if not isinstance(base_data, dict):
        raise SweepError(f"{source}: base = {model.base!r}: a scenario must be a YAML mapping")
    return Sweep(model, source, base_path.resolve(), base_data, base_text,
                 base_path.resolve().parent, sweep_dir)


def _format(exc: ValidationError, source: str) -> str:
    """One line for the first error, in the scenario's style: where, the value, what is allowed."""
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [p for p in err["loc"]
           if not (isinstance(p, str) and (p in _DIST_TAGS or p.startswith("function-")))]
    where = _join(loc) or "(sweep)"
    kind = err["type"]
    msg = str(err["msg"]).removeprefix("Value error, ")
    kinds = [d.value for d in DistributionKind]
    if kind == "value_error":
        return f"{source}: {where}: {msg}" if loc else f"{source}: {msg}"
    if kind == "union_tag_not_found":
        return f"{source}: {where}.distribution: required field is missing (one of {kinds})"
    if kind == "union_tag_invalid":
        got = err.get("ctx", {}).get("tag")
        return f"{source}: {where}.distribution = {got!r}: must be one of {kinds}"
    if kind == "missing":
        return f"{source}: {where}: required field is missing"
    if kind == "extra_forbidden":
        close = difflib.get_close_matches(str(loc[-1]), sorted(_KNOWN_FIELDS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return f"{source}: {where}: unknown field{hint}"
    value = err.get("input")
    shown = repr(value) if not isinstance(value, dict) else "{...}"
    return f"{source}: {where} = {shown}: {msg}"


_DIST_TAGS = frozenset(d.value for d in DistributionKind) | frozenset(
    f"DistributionKind.{d.name}" for d in DistributionKind)


def _join(loc: list[Any]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + str(part)
    return out


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file."""
    p = Path(path)
    text = read_text(p, "sweep", SweepError)
    return parse_sweep(text, p.resolve().parent, str(p))


_KNOWN_FIELDS: frozenset[str] = frozenset(
    name for cls in (SweepModel, OutputsSpec, Iso8608Road, TemperatureModel, UniformDist,
                     NormalDist, ChoiceDist, IntegerDist)
    for name in cls.model_fields)
