"""Road profiles in scenario files: the schema of ``profile`` and its engine objects.

Analytic shapes (``smooth``, ``step``, ``ramp``, ``sine``) stay analytic unless a
``moving_average`` or ``save`` is asked for, in which case they are sampled on the grid
x = −length/2 .. length/2 step dx (VBI-2D's grid, default 1000 m at 0.01 m); a
VBI-2D-compatible run samples step, ramp and sine shapes on that grid too, as VBI-2D does
(:func:`vbi_ros.core.profile.vbi2d_profile`). ``file`` loads a sampled profile, ``iso8608``
generates one (:mod:`vbi_ros.core.iso8608`). Every profile can then be smoothed by the
tyre-patch ``moving_average`` (the given ``window_length`` is honoured, unlike VBI-2D) and
written to ``save`` (.npz with ``x_m``, ``h_m``, ``Gd_m3``, ``spatial_frequency_max_per_m``) —
generate, then filter, then save, as VBI-2D's B19.
"""

from __future__ import annotations

import logging
import math
import zipfile
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator

from vbi_ros.core.iso8608 import ClassVariation, Iso8608Spec, class_gd, generate, moving_average
from vbi_ros.core.profile import (
    RampProfile,
    RoadProfile,
    SampledProfile,
    SineProfile,
    SmoothProfile,
    StepProfile,
    load_profile_file,
)
from vbi_ros.errors import ProfileError, ScenarioError, VbiError, field_error
from vbi_ros.io.atomic import write_atomic
from vbi_ros.scenario.fields import Finite, Positive, Strict
from vbi_ros.scenario.limits import MAX_PROFILE_CSV_BYTES, MAX_PROFILE_SAMPLES

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

ISO_N_MAX = 4.0
"""Upper spatial frequency [cycles/m] of VBI-2D's ISO 8608 band (time-step criterion 4)."""

SPATIAL_FREQUENCY_KEY = "spatial_frequency_max_per_m"
"""Optional key of a saved profile: highest spatial frequency [cycles/m] worth resolving."""


class MovingAverageModel(Strict):
    """Tyre-patch box filter of ``window_length`` [m] (VBI-2D B20)."""

    window_length: Positive = 0.24


class SampledOptions(Strict):
    """Options every profile type accepts."""

    moving_average: MovingAverageModel | None = None
    save: str | None = None
    overwrite: bool = False

    @model_validator(mode="after")
    def _overwrite_needs_save(self) -> SampledOptions:
        if self.overwrite and self.save is None:
            raise ValueError("'overwrite' needs 'save' (the file to write)")
        return self


class GridOptions(SampledOptions):
    """Sampling grid x = −length/2 .. length/2 [m], step dx [m]."""

    length: Positive = 1000.0
    dx: Positive = 0.01

    @model_validator(mode="after")
    def _grid(self) -> GridOptions:
        steps = self.length / self.dx
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or steps > MAX_PROFILE_SAMPLES - 1:
            raise ValueError(f"length ({self.length:g} m) must be a multiple of dx ({self.dx:g} m) "
                             f"with at most {MAX_PROFILE_SAMPLES - 1:.0e} steps")
        return self


class SmoothRoad(GridOptions):
    type: Literal["smooth"]


class StepRoad(GridOptions):
    """h = height for x >= x."""

    type: Literal["step"]
    x: Finite
    height: Finite


class RampRoad(GridOptions):
    """0 before x_start, linear up to ``height`` at x_end, constant after."""

    type: Literal["ramp"]
    x_start: Finite
    x_end: Finite
    height: Finite

    @model_validator(mode="after")
    def _ordered(self) -> RampRoad:
        if not self.x_end > self.x_start:
            raise ValueError(f"x_end ({self.x_end}) must be greater than x_start ({self.x_start})")
        return self


class SineRoad(GridOptions):
    """h = amplitude·sin(2πx/wavelength + phase)."""

    type: Literal["sine"]
    wavelength: Positive
    amplitude: Finite
    phase: Finite = 0.0


class FileRoad(SampledOptions):
    """A sampled profile: ``.npz`` with arrays ``x_m``, ``h_m`` or ``.csv`` with x,h columns.
    A relative ``path`` is relative to the scenario file."""

    type: Literal["file"]
    path: str


RoadClassName = Literal["A", "B", "C", "D", "E", "F", "G", "H"]


class IsoRoad(GridOptions):
    """ISO 8608 random profile: ``road_class`` A–H or ``gd`` = Gd(n0) [m³] (n0 = 0.1 cycles/m).

    ``seed``: Matlab-style rng seed (None: a fresh random profile every run); ``skip_draws``
    uniform draws are discarded before the phases (E01: 18).
    """

    type: Literal["iso8608"]
    road_class: RoadClassName | None = None
    gd: Positive | None = None
    class_variation: Literal["mean", "random", "geometric_mean"] = "mean"
    seed: Annotated[int, Field(ge=0, lt=2**32)] | None = None
    skip_draws: Annotated[int, Field(ge=0)] = 0

    @model_validator(mode="after")
    def _one_level(self) -> IsoRoad:
        if (self.road_class is None) == (self.gd is None):
            raise ValueError("give either 'road_class' (A..H) or 'gd' (Gd(n0) in m^3)")
        if self.gd is not None and self.class_variation != "mean":
            raise ValueError("'class_variation' applies to 'road_class' only, not to 'gd'")
        return self


ProfileModel = Annotated[
    SmoothRoad | StepRoad | RampRoad | SineRoad | FileRoad | IsoRoad, Field(discriminator="type")
]

PROFILE_TAGS = frozenset({"smooth", "step", "ramp", "sine", "file", "iso8608"})


def resolve_path(path: str, base_dir: Path) -> Path:
    """``path`` of the scenario (``profile.path``, ``profile.save``), relative to ``base_dir``."""
    p = Path(path).expanduser()
    return p if p.is_absolute() else base_dir / p


_resolve = resolve_path


def _analytic(profile: SmoothRoad | StepRoad | RampRoad | SineRoad) -> RoadProfile:
    """The exact shape, carrying the grid (``length``, ``dx``) on which VBI-2D would sample it
    (used in VBI-2D-compatible runs, :func:`vbi_ros.core.profile.vbi2d_profile`)."""
    grid = {"grid_length": profile.length, "grid_dx": profile.dx}
    if isinstance(profile, StepRoad):
        return StepProfile(profile.x, profile.height, **grid)
    if isinstance(profile, RampRoad):
        return RampProfile(profile.x_start, profile.x_end, profile.height, **grid)
    if isinstance(profile, SineRoad):
        return SineProfile(profile.wavelength, profile.amplitude, profile.phase, **grid)
    return SmoothProfile()


def _grid(length: float, dx: float) -> FloatArray:
    n = int(round(length / dx))
    return -0.5 * length + dx * np.arange(n + 1, dtype=np.float64)


def iso_samples(profile: IsoRoad) -> tuple[FloatArray, FloatArray, float, int]:
    """``(x, h, Gd, seed)`` of an ``iso8608`` profile (before any moving average).

    Without a ``seed`` a fresh one is drawn (and logged) so the run can be repeated.
    With ``class_variation: random`` the class level is the first uniform draw after
    ``skip_draws`` and the phases follow it in the same stream.
    """
    seed = profile.seed
    if seed is None:
        seed = int(np.random.SeedSequence().generate_state(1)[0])
        log.info("profile: ISO 8608 profile generated with seed %d", seed)
    skip = profile.skip_draws
    if profile.gd is not None:
        gd = float(profile.gd)
    else:
        assert profile.road_class is not None
        variation = ClassVariation(profile.class_variation)
        rng: np.random.RandomState | None = None
        if variation is ClassVariation.RANDOM:
            rng = np.random.RandomState(seed)
            if skip:
                rng.random_sample(skip)
            skip += 1
        gd = class_gd(profile.road_class, variation, rng)
    try:
        spec = Iso8608Spec(gd_n0=gd, length=profile.length, dx=profile.dx, seed=seed, skip_draws=skip)
        x, h = generate(spec)
    except ProfileError as exc:
        raise ProfileError(f"profile: {exc}") from None
    return x, h, gd, seed


def _samples(profile: ProfileModel, base_dir: Path) -> tuple[FloatArray, FloatArray, float, float, str]:
    """Sampled ``(x, h, Gd, n_max, source)`` of a profile that needs sampling."""
    if isinstance(profile, IsoRoad):
        x, h, gd, seed = iso_samples(profile)
        label = f"class {profile.road_class}" if profile.road_class else f"Gd {profile.gd:g} m^3"
        return x, h, gd, ISO_N_MAX, f"ISO 8608 {label} (seed {seed})"
    if isinstance(profile, FileRoad):
        path = _resolve(profile.path, base_dir)
        loaded = _load_file(path)
        gd, n_max = _file_extras(path)
        return loaded.x, loaded.h, gd, max(n_max, loaded.spatial_frequency_max), loaded.source
    analytic = _analytic(profile)
    x = _grid(profile.length, profile.dx)
    return x, analytic.height(x), math.nan, analytic.max_spatial_frequency, f"sampled {profile.type} profile"


def _cut(text: str, limit: int = 300) -> str:
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _check_profile_file(path: Path) -> None:
    """Refuse a profile file larger than the limits before it is read: a ``.npz`` whose
    arrays would hold more than MAX_PROFILE_SAMPLES values once decompressed, or a ``.csv``
    larger than MAX_PROFILE_CSV_BYTES, or a ``.npz`` that is not a zip archive."""
    if not path.is_file():
        return
    suffix = path.suffix.lower()
    if suffix == ".csv" and path.stat().st_size > MAX_PROFILE_CSV_BYTES:
        raise field_error(ProfileError, "profile.path", str(path),
                          f"a .csv profile may be at most {MAX_PROFILE_CSV_BYTES >> 20} MiB")
    if suffix == ".npz" and not zipfile.is_zipfile(path):
        raise field_error(ProfileError, "profile.path", str(path),
                          "not a .npz archive (not a zip file)")
    if suffix == ".npz":
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                if info.file_size > 8 * MAX_PROFILE_SAMPLES + 4096:
                    raise field_error(ProfileError, "profile.path", str(path),
                                      f"array {info.filename!r} holds {info.file_size} bytes once "
                                      f"decompressed; a profile may have at most "
                                      f"{MAX_PROFILE_SAMPLES:.3g} samples")


def _load_file(path: Path) -> SampledProfile:
    try:
        _check_profile_file(path)
        return load_profile_file(path)
    except ProfileError as exc:
        text = str(exc)
        raise ProfileError(_cut(text if text.startswith("profile.path") else f"profile.path: {text}")) from None
    except Exception as exc:  # a corrupt archive: BadZipFile, zlib.error, EOFError, ...
        raise field_error(ProfileError, "profile.path", str(path),
                          f"cannot read the profile ({type(exc).__name__}: {_cut(str(exc), 120)})") from None


def _file_extras(path: Path) -> tuple[float, float]:
    """``(Gd_m3, n_max)`` stored beside a saved ``.npz`` profile (nan, 0 if absent)."""
    if path.suffix.lower() != ".npz":
        return math.nan, 0.0
    try:
        with np.load(path) as data:
            gd = float(data["Gd_m3"]) if "Gd_m3" in data and data["Gd_m3"].shape == () else math.nan
            n_max = (float(data[SPATIAL_FREQUENCY_KEY])
                     if SPATIAL_FREQUENCY_KEY in data and data[SPATIAL_FREQUENCY_KEY].shape == () else 0.0)
    except Exception as exc:  # a corrupt or odd extra array (object dtype, strings...)
        raise field_error(ProfileError, "profile.path", str(path),
                          f"cannot read the profile ({type(exc).__name__}: {_cut(str(exc), 120)})") from None
    return gd, n_max if math.isfinite(n_max) and n_max > 0 else 0.0


def _uniform_dx(x: FloatArray) -> float:
    steps = np.diff(x)
    dx = float(steps.mean())
    if not np.allclose(steps, dx, rtol=1e-6, atol=0.0):
        raise field_error(ProfileError, "profile.moving_average", "{...}",
                          "needs a uniformly sampled profile (the file's x spacing varies)")
    return dx


def save_profile(path: Path, x: FloatArray, h: FloatArray, gd: float, n_max: float,
                 overwrite: bool) -> None:
    """Write a profile .npz (``x_m``, ``h_m``, ``Gd_m3``, n_max) atomically."""
    if path.exists() and not overwrite:
        raise field_error(ScenarioError, "profile.save", str(path),
                          "the file exists; set 'overwrite: true' to replace it")

    def write(tmp: Path) -> None:
        arrays: dict[str, np.ndarray] = {"x_m": x, "h_m": h, "Gd_m3": np.array(gd),
                                         SPATIAL_FREQUENCY_KEY: np.array(n_max)}
        with tmp.open("wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]

    write_atomic(path, write, suffix=".npz")
    log.info("wrote the road profile to %s", path)


def road_profile(profile: ProfileModel, base_dir: Path) -> RoadProfile:
    """The engine's road profile; relative paths (``path``, ``save``) are relative to ``base_dir``."""
    needs_samples = isinstance(profile, (FileRoad, IsoRoad)) or profile.moving_average is not None \
        or profile.save is not None
    if not needs_samples:
        return _analytic(profile)  # type: ignore[arg-type]
    x, h, gd, n_max, source = _samples(profile, base_dir)
    if profile.moving_average is not None:
        try:
            h = moving_average(h, _uniform_dx(x), profile.moving_average.window_length)
        except ProfileError as exc:
            if str(exc).startswith("profile."):
                raise
            raise ProfileError(f"profile.moving_average.{exc}") from None
        source += f", moving average {profile.moving_average.window_length:g} m"
    if profile.save is not None:
        try:
            save_profile(_resolve(profile.save, base_dir), x, h, gd, n_max, profile.overwrite)
        except VbiError as exc:
            if str(exc).startswith("profile."):
                raise
            raise type(exc)(f"profile.save: {exc}") from None
    return SampledProfile(x, h, source=source, spatial_frequency_max=n_max)
