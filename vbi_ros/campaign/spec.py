"""Campaign YAML: schema, validation (one-line errors naming field, value and what is allowed)
and the resolved :class:`Campaign`. Fields: docs/campaigns.md.

Times: ``start`` an ISO 8601 date (UTC if no zone), ``days`` of campaign, segments every
``segment.every_hours`` hours of ``segment.length`` seconds. Paths are relative to the YAML file.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    ValidationError,
    model_serializer,
    model_validator,
)

from vbi_ros.campaign.ambient import AmbientSpec
from vbi_ros.campaign.damage import DamageGrowth, DamageKind, GrowthLaw
from vbi_ros.campaign.environment import StiffnessLaw, TemperatureModel
from vbi_ros.campaign.traffic import DEFAULT_HOURLY, DEFAULT_WEEKDAY, TrafficProfile
from vbi_ros.errors import ScenarioError, shown
from vbi_ros.scenario.reader import bounded_yaml, read_text
from vbi_ros.traffic.defaults import DEFAULT_MIX

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]

FORMAT_VERSION = 1


class CampaignError(ScenarioError):
    """A campaign file or folder is invalid."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SegmentModel(_Strict):
    every_hours: Positive = 1.0
    length: Positive = 600.0                 # s recorded per segment
    warmup: NonNegative = 20.0               # s simulated before the record (traffic, ringing)
    sample_rate: Positive = 50.0             # Hz of the records
    dt: Positive | None = None               # s, engine step (default: the scenario's)


class TemperatureFields(_Strict):
    mean: Finite = 10.0
    seasonal_amplitude: NonNegative = 12.0
    coldest_day: Finite = 20.0
    daily_amplitude: NonNegative = 4.0
    warmest_hour: Finite = 15.0
    weather_std: NonNegative = 3.0
    weather_correlation_hours: Positive = 36.0
    csv: str | None = None
    measurement_noise: NonNegative = 0.2     # °C std of the recorded temperature


class StiffnessFields(_Strict):
    reference_temperature: Finite = 10.0
    coefficient: Finite = -3.0e-3
    freezing_temperature: Finite | None = 0.0
    freezing_coefficient: Finite = -3.0e-2
    thermal_expansion: Finite = 1.0e-5


class AmbientFields(_Strict):
    intensity: NonNegative = 300.0
    band: tuple[Positive, Positive] = (0.5, 30.0)
    order: Annotated[int, Field(ge=1, le=8)] = 4

    @model_validator(mode="after")
    def _band(self) -> AmbientFields:
        if not self.band[0] < self.band[1]:
            raise ValueError(f"band: f_low ({self.band[0]:g} Hz) must be below f_high ({self.band[1]:g} Hz)")
        return self


DamageType = Literal["stiffness_loss", "global_stiffness_loss", "support_degradation", "crack"]


class DamageFields(_Strict):
    type: DamageType = "stiffness_loss"
    x: Finite | None = None
    length: NonNegative = 0.0
    fraction: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]
    onset_day: NonNegative
    growth: GrowthLaw = GrowthLaw.STEP
    growth_days: NonNegative = 0.0
    depth: Positive | None = None            # m, crack: section depth h
    stiffness: Positive | None = None        # N/m, support_degradation: spring at the onset

    @model_validator(mode="after")
    def _zone(self) -> DamageFields:
        if self.type != "global_stiffness_loss" and self.x is None:
            what = {"stiffness_loss": "the zone centre", "support_degradation": "the support's position",
                    "crack": "the crack's position"}[self.type]
            raise ValueError(f"'{self.type}' needs 'x' ({what}, m)")
        if self.type == "global_stiffness_loss" and self.x is not None:
            raise ValueError("'global_stiffness_loss' takes no 'x'")
        if self.type in ("support_degradation", "crack") and self.length != 0:
            raise ValueError(f"'{self.type}' takes no 'length'" + (
                " (the crack's zone is 1.5 x depth on each side)" if self.type == "crack" else ""))
        if self.type == "crack" and self.depth is None:
            raise ValueError("'crack' needs 'depth' (the section depth h, m; fraction is the crack depth ratio a/h)")
        if self.type != "crack" and self.depth is not None:
            raise ValueError(f"'depth' is a field of 'crack', not of '{self.type}'")
        if self.type != "support_degradation" and self.stiffness is not None:
            raise ValueError(f"'stiffness' is a field of 'support_degradation', not of '{self.type}'")
        if self.growth is not GrowthLaw.STEP and self.growth_days <= 0:
            raise ValueError(f"growth '{self.growth.value}' needs growth_days > 0")
        return self

    @model_serializer(mode="wrap")
    def _without_unset(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # the fields that came after campaigns existed are dumped only when set, so that a
        # campaign without them keeps its fingerprint (folders written before resume)
        out: dict[str, Any] = handler(self)
        for key in DAMAGE_OPTIONAL:
            if out.get(key) is None:
                out.pop(key, None)
        return out


DAMAGE_OPTIONAL = ("depth", "stiffness")
"""Damage fields left out of the dump (and so of the fingerprint) when unset."""


Direction = Literal["left_to_right", "right_to_left"]


def _default_peak_flow() -> dict[Direction, float]:
    return {"left_to_right": 600.0, "right_to_left": 600.0}


class TrafficFields(_Strict):
    enabled: bool = True
    peak_flow: dict[Direction, NonNegative] = Field(default_factory=_default_peak_flow)
    hourly: Annotated[list[NonNegative], Field(min_length=24, max_length=24)] = list(DEFAULT_HOURLY)
    weekday: Annotated[list[NonNegative], Field(min_length=7, max_length=7)] = list(DEFAULT_WEEKDAY)
    class_mix: str = DEFAULT_MIX
    heavy_share_off_peak: Annotated[float, Field(ge=0, le=1)] = 0.5


class SensorFields(_Strict):
    accelerometers: Annotated[list[Finite], Field(min_length=1)] = [7.0, 20.0, 29.0, 38.0, 51.0]
    strain_gauges: list[Finite] = [29.0]
    accel_noise_density: NonNegative = 1.0e-5   # m/s²/√Hz (white, ~1 µg/√Hz)
    strain_noise: NonNegative = 1.0e-7          # strain RMS per sample
    neutral_axis_to_bottom: Positive = 0.8      # m, gauge distance below the neutral axis


class ShmFields(_Strict):
    modes: Annotated[int, Field(ge=1, le=6)] = 3
    training_days: Positive = 2.0
    alpha: Annotated[float, Field(gt=0, lt=0.5)] = 0.01
    consecutive: Annotated[int, Field(ge=1, le=48)] = 3
    max_order: Annotated[int, Field(ge=4, le=200)] = 40
    block_rows: Annotated[int, Field(ge=4, le=200)] = 30
    search_band: Annotated[float, Field(gt=0, lt=0.5)] = 0.2
    quiet_ratio: NonNegative = 1.2           # 0: every block; else drop vehicle-dominated blocks
    quiet_block: Positive = 10.0             # s
    freezing_knee: Finite | None = 0.0
    compensation: Literal["regression", "pca"] = "regression"
    pca_components: Annotated[int, Field(ge=1, le=5)] = 1

    @model_validator(mode="after")
    def _pca(self) -> ShmFields:
        if self.compensation == "pca" and self.pca_components >= self.modes:
            raise ValueError(f"pca_components ({self.pca_components}) must be less than modes ({self.modes}): "
                             "the novelty index is built from the components left after removing them")
        return self


SHM_IDENTIFICATION_EXCLUDE = frozenset({"compensation", "pca_components"})
"""Fields of ``shm`` the identification does not read (left out of its cache key)."""


SegmentFormat = Literal["npz", "parquet", "bag"]


class OutputFields(_Strict):
    formats: Annotated[list[SegmentFormat], Field(min_length=1)] = ["npz"]
    bag_sensors: str | None = None           # catalogue of the bags' topics (default msgs_config/sensors.yaml)
    bag_period: Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)] | None = None  # s per batch and /clock tick

    @model_validator(mode="after")
    def _unique(self) -> OutputFields:
        if len(set(self.formats)) != len(self.formats):
            raise ValueError("each format at most once")
        return self


FINGERPRINT_OUTPUT = {"formats": ["npz"]}
"""What stands for ``output`` in the fingerprint: the output settings do not change the
segments. Until 2026-12-23 ``output`` (then only ``formats``) did enter it, so a folder written
with other formats than the default carries one of :data:`LEGACY_FINGERPRINT_OUTPUTS`."""

LEGACY_FINGERPRINT_OUTPUTS = ({"formats": ["parquet"]}, {"formats": ["npz", "parquet"]},
                              {"formats": ["parquet", "npz"]})
"""The other values ``output`` could have in the fingerprint of a folder written before bags
existed (formats npz and parquet, in the order the campaign listed them)."""


class CampaignModel(_Strict):
    name: Annotated[str, Field(min_length=1, max_length=80, pattern=r"^[A-Za-z0-9_.-]+$")]
    description: str = ""
    bridge: str
    start: datetime
    days: Positive
    seed: Annotated[int, Field(ge=0, lt=2**32)] = 0
    segment: SegmentModel = SegmentModel()
    temperature: TemperatureFields = TemperatureFields()
    stiffness: StiffnessFields = StiffnessFields()
    ambient: AmbientFields = AmbientFields()
    damage: list[DamageFields] = []
    traffic: TrafficFields = TrafficFields()
    sensors: SensorFields = SensorFields()
    shm: ShmFields = ShmFields()
    output: OutputFields = OutputFields()


def _where(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        elif isinstance(part, str) and part.startswith("function-"):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out or "(campaign)"


def format_error(exc: ValidationError, source: str) -> str:
    """One line for the first error (an unknown field first)."""
    errors = exc.errors()
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    where = _where(tuple(err["loc"]))
    if err["type"] == "missing":
        return f"{source}: {where}: required field is missing"
    if err["type"] == "extra_forbidden":
        return f"{source}: {where}: unknown field"
    msg = " ".join(str(err["msg"]).removeprefix("Value error, ").split())[:300]
    value = err.get("input")
    quoted = "{...}" if isinstance(value, dict) else shown(value)
    return f"{source}: {where} = {quoted}: {msg}"


@dataclass(frozen=True)
class Campaign:
    """A validated campaign with everything resolved (read by every worker)."""

    model: CampaignModel
    base_dir: Path
    source: str
    text: str

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def start(self) -> datetime:
        s = self.model.start
        return s if s.tzinfo is not None else s.replace(tzinfo=UTC)

    @property
    def bridge_path(self) -> Path:
        return (self.base_dir / self.model.bridge).resolve()

    @property
    def bag_catalogue_path(self) -> Path | None:
        """``output.bag_sensors`` resolved (None: the default sensor catalogue)."""
        p = self.model.output.bag_sensors
        return (self.base_dir / p).resolve() if p else None

    @property
    def n_segments(self) -> int:
        return max(1, int(math.floor(self.model.days * 24.0 / self.model.segment.every_hours + 1e-9)))

    def segment_start_hours(self, index: int) -> float:
        """Start of segment ``index`` [h after the campaign's start]."""
        return index * self.model.segment.every_hours

    @cached_property
    def temperature(self) -> TemperatureModel:
        t = self.model.temperature
        csv = str((self.base_dir / t.csv).resolve()) if t.csv else None
        return TemperatureModel(t.mean, t.seasonal_amplitude, t.coldest_day, t.daily_amplitude,
                                t.warmest_hour, t.weather_std, t.weather_correlation_hours,
                                self.model.seed, csv)

    @cached_property
    def stiffness(self) -> StiffnessLaw:
        s = self.model.stiffness
        return StiffnessLaw(s.reference_temperature, s.coefficient, s.freezing_temperature,
                            s.freezing_coefficient, s.thermal_expansion)

    @cached_property
    def ambient(self) -> AmbientSpec:
        a = self.model.ambient
        return AmbientSpec(a.intensity, (float(a.band[0]), float(a.band[1])), a.order)

    @cached_property
    def damage(self) -> tuple[DamageGrowth, ...]:
        kinds = {"stiffness_loss": DamageKind.STIFFNESS_LOSS, "global_stiffness_loss": DamageKind.STIFFNESS_LOSS,
                 "support_degradation": DamageKind.SUPPORT_DEGRADATION, "crack": DamageKind.CRACK}
        return tuple(DamageGrowth(d.fraction, d.onset_day, d.growth, d.growth_days,
                                  d.x if d.type != "global_stiffness_loss" else None, d.length,
                                  kinds[d.type], d.depth or 0.0, d.stiffness)
                     for d in self.model.damage)

    @cached_property
    def traffic(self) -> TrafficProfile:
        t = self.model.traffic
        return TrafficProfile(tuple(sorted(t.peak_flow.items())), tuple(t.hourly), tuple(t.weekday),
                              t.class_mix, t.heavy_share_off_peak, t.enabled)

    @property
    def onset_day(self) -> float | None:
        """The earliest damage onset [days], None for a healthy campaign."""
        return min((d.onset_day for d in self.damage if d.fraction > 0), default=None)

    def fingerprint(self) -> str:
        """Hash of everything that determines the segments (the campaign's simulation fields
        and the bridge scenario's text; not ``shm``, which only the pipeline reads, nor
        ``output``, which only says how the segments are stored)."""
        return self._fingerprint_with(FINGERPRINT_OUTPUT)

    def accepted_fingerprints(self) -> frozenset[str]:
        """:meth:`fingerprint` and the fingerprints the same campaign had in a folder written
        before ``output`` left the fingerprint (resume accepts those segments as they are)."""
        return frozenset({self.fingerprint(), *(self._fingerprint_with(o) for o in LEGACY_FINGERPRINT_OUTPUTS)})

    def _fingerprint_with(self, output: dict[str, list[str]]) -> str:
        data = self.model.model_dump(mode="json", exclude={"shm", "description", "days"})
        data["output"] = output
        bridge = self.bridge_path.read_bytes() if self.bridge_path.is_file() else b""
        blob = json.dumps(data, sort_keys=True).encode() + b"\0" + bridge
        if self.temperature.csv_path:
            blob += b"\0" + Path(self.temperature.csv_path).read_bytes()
        return hashlib.sha256(blob + str(FORMAT_VERSION).encode()).hexdigest()


def parse_campaign(text: str, base_dir: Path, source: str = "campaign") -> Campaign:
    """Validate campaign YAML ``text``; :class:`CampaignError` with one line."""
    data = bounded_yaml(text, source, CampaignError)
    if not isinstance(data, dict):
        raise CampaignError(f"{source}: a campaign must be a YAML mapping with 'name', 'bridge', "
                            f"'start' and 'days' (got {type(data).__name__})")
    try:
        model = CampaignModel.model_validate(data)
    except ValidationError as exc:
        raise CampaignError(format_error(exc, source)) from None
    camp = Campaign(model, base_dir, source, text)
    if not camp.bridge_path.is_file():
        raise CampaignError(f"{source}: bridge = {model.bridge!r}: no such scenario file "
                            f"({camp.bridge_path})")
    bag_cat = camp.bag_catalogue_path
    if bag_cat is not None and not bag_cat.is_file():
        raise CampaignError(f"{source}: output.bag_sensors = {model.output.bag_sensors!r}: no such sensor "
                            f"catalogue ({bag_cat})")
    return camp


def load_campaign(path: str | Path) -> Campaign:
    """Read and validate a campaign file."""
    p = Path(path)
    return parse_campaign(read_text(p, "campaign"), p.resolve().parent, str(p))


def with_overrides(camp: Campaign, **changes: Any) -> Campaign:
    """The campaign with top-level or dotted fields replaced (``segment__length=120``)."""
    data = camp.model.model_dump(mode="python")
    for key, value in changes.items():
        node = data
        parts = key.split("__")
        for p in parts[:-1]:
            node = node[p]
        node[parts[-1]] = value
    try:
        model = CampaignModel.model_validate(data)
    except ValidationError as exc:
        raise CampaignError(format_error(exc, camp.source)) from None
    return Campaign(model, camp.base_dir, camp.source, camp.text)
