"""Environment of a campaign: the structure's temperature history and what it does.

Units: temperature in °C, time in hours of campaign time (0 = the campaign's ``start``)
unless stated, factors dimensionless.

**Temperature** (:class:`TemperatureModel`): the structural temperature is

    T(t) = mean − seasonal_amplitude·cos(2π (doy(t) − coldest_day)/365.25)
                + daily_amplitude·cos(2π (hour(t) − warmest_hour)/24) + w(t)

with ``doy`` the (fractional) day of the year of the date and ``w`` a seeded AR(1) "weather"
process sampled hourly, w_{k+1} = φ w_k + √(1 − φ²)·σ_w·e_k, φ = exp(−1 h/τ_w), e_k ~ N(0, 1),
w_0 ~ N(0, σ_w²), interpolated linearly between the hours. Or a CSV of (hours, °C) rows,
interpolated linearly (``csv``).

**Stiffness** (:class:`StiffnessLaw`): Young's modulus follows

    E(T) = E0·[1 + α (T − T0) + α_f·min(T − T_f, 0)]

a linear law with coefficient α [1/°C] about the reference temperature T0, plus an optional
bilinear branch below T_f (α_f < 0: stiffer when colder). That is the behaviour of the Z24
bridge: the natural frequencies fall slowly and roughly linearly with temperature above
freezing and rise sharply below 0 °C, when the asphalt layer and the bearings stiffen
(B. Peeters, G. De Roeck, "One-year monitoring of the Z24-Bridge: environmental effects
versus damage events", Earthquake Engng Struct. Dyn. 30 (2001) 149–171). The defaults
(α = −3e-3/°C, T_f = 0 °C, α_f = −3e-2/°C) give f ∝ √E: −0.15 %/°C above freezing and about
+1.6 %/°C below, so about −4.5 % from 0 to 30 °C and +8 % at −5 °C: the order of Z24's
seasonal swing. They are a documented model, not a fit to the Z24 data.

Within one segment E is constant (the segment's mid-time temperature; the engine's
factorisation is rebuilt per segment). The error this causes is bounded by
|ΔE/E0| ≤ max |dT/dt|·L_seg·|dE/dT|/E0 over the segment (:meth:`StiffnessLaw.drift_bound`),
i.e. a relative frequency error of at most half of that; it is stored with each segment.

**Thermal strain**: a strain gauge on a member free to expand reads the free thermal strain
α_th·(T − T0) (positive = elongation, the sign convention of strain: tension positive) on top
of the mechanical strain; accelerometers do not see temperature.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from vbi_ros.errors import ScenarioError

FloatArray = NDArray[np.float64]

DAYS_PER_YEAR = 365.25


@dataclass(frozen=True)
class TemperatureModel:
    """Structural temperature history (see the module docstring). Times in hours."""

    mean: float = 10.0                      # °C, annual mean
    seasonal_amplitude: float = 12.0        # °C
    coldest_day: float = 20.0               # day of the year of the seasonal minimum
    daily_amplitude: float = 4.0            # °C
    warmest_hour: float = 15.0              # hour of the day of the daily maximum (UTC)
    weather_std: float = 3.0                # °C, stationary std of the AR(1) weather term
    weather_correlation_hours: float = 36.0 # h, AR(1) time constant
    seed: int = 0
    csv_path: str | None = None             # (hours, °C) rows; replaces the model if given

    def history(self, start: datetime, hours: FloatArray) -> FloatArray:
        """T [°C] at ``hours`` [h] after ``start``."""
        h = np.asarray(hours, dtype=np.float64)
        if self.csv_path is not None:
            th, tv = load_temperature_csv(Path(self.csv_path))
            if h.size and (h.min() < th[0] - 1e-9 or h.max() > th[-1] + 1e-9):
                raise ScenarioError(f"temperature.csv = {self.csv_path!r}: covers {th[0]:g}..{th[-1]:g} h, "
                                    f"the campaign needs {h.min():g}..{h.max():g} h")
            return np.interp(h, th, tv)
        doy0 = (start - datetime(start.year, 1, 1, tzinfo=start.tzinfo)).total_seconds() / 86400.0
        hour0 = start.hour + start.minute / 60.0 + start.second / 3600.0
        doy = doy0 + h / 24.0
        seasonal = -self.seasonal_amplitude * np.cos(2 * np.pi * (doy - self.coldest_day) / DAYS_PER_YEAR)
        daily = self.daily_amplitude * np.cos(2 * np.pi * (hour0 + h - self.warmest_hour) / 24.0)
        return self.mean + seasonal + daily + self.weather(h)

    def weather(self, hours: FloatArray) -> FloatArray:
        """The AR(1) weather term at ``hours`` (the hourly sequence from hour 0 is the same
        for any query: it depends on the seed only)."""
        h = np.asarray(hours, dtype=np.float64)
        if self.weather_std == 0 or h.size == 0:
            return np.zeros_like(h)
        n = int(math.ceil(max(float(h.max()), 0.0))) + 2
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(self.seed), 0xA1])))
        e = rng.standard_normal(n)
        phi = math.exp(-1.0 / self.weather_correlation_hours)
        w = np.empty(n)
        w[0] = self.weather_std * e[0]
        k = math.sqrt(1.0 - phi * phi) * self.weather_std
        for i in range(1, n):
            w[i] = phi * w[i - 1] + k * e[i]
        return np.interp(h, np.arange(n, dtype=np.float64), w)

    def max_rate(self) -> float:
        """An upper bound of |dT/dt| [°C/h] of the deterministic part plus 3σ of the weather
        term's hourly increments (the CSV: its largest slope)."""
        if self.csv_path is not None:
            th, tv = load_temperature_csv(Path(self.csv_path))
            return float(np.max(np.abs(np.diff(tv) / np.diff(th)))) if th.size > 1 else 0.0
        phi = math.exp(-1.0 / self.weather_correlation_hours)
        weather = 3.0 * self.weather_std * math.sqrt(2.0 * (1.0 - phi))
        return (2 * np.pi * self.daily_amplitude / 24.0
                + 2 * np.pi * self.seasonal_amplitude / (DAYS_PER_YEAR * 24.0) + weather)


def load_temperature_csv(path: Path) -> tuple[FloatArray, FloatArray]:
    """(hours, °C) of a two-column CSV (an optional header row), hours increasing."""
    try:
        rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    except OSError as exc:
        raise ScenarioError(f"temperature.csv = {str(path)!r}: cannot read ({exc.strerror})") from None
    hours: list[float] = []
    temps: list[float] = []
    for i, row in enumerate(rows):
        if not row or row[0].strip().startswith("#"):
            continue
        try:
            hours.append(float(row[0]))
            temps.append(float(row[1]))
        except (ValueError, IndexError):
            if i == 0 and not hours:
                continue  # header
            raise ScenarioError(f"temperature.csv = {str(path)!r}: row {i + 1} must be 'hours,celsius'") from None
    th, tv = np.array(hours), np.array(temps)
    if th.size < 2 or np.any(np.diff(th) <= 0) or not np.all(np.isfinite(tv)):
        raise ScenarioError(f"temperature.csv = {str(path)!r}: needs >= 2 rows with strictly increasing "
                            "hours and finite temperatures")
    return th, tv


@dataclass(frozen=True)
class StiffnessLaw:
    """E(T)/E0 (see the module docstring)."""

    reference_temperature: float = 10.0     # T0 [°C]: E = E0 there
    coefficient: float = -3.0e-3            # α [1/°C]
    freezing_temperature: float | None = 0.0  # T_f [°C]; None: no bilinear branch
    freezing_coefficient: float = -3.0e-2   # α_f [1/°C] below T_f
    thermal_expansion: float = 1.0e-5       # α_th [1/°C] of the deck (concrete), thermal strain

    def factor(self, temperature: float | FloatArray) -> FloatArray:
        """E(T)/E0."""
        t = np.asarray(temperature, dtype=np.float64)
        f = 1.0 + self.coefficient * (t - self.reference_temperature)
        if self.freezing_temperature is not None:
            f = f + self.freezing_coefficient * np.minimum(t - self.freezing_temperature, 0.0)
        return f

    def slope(self, temperature: float | FloatArray) -> FloatArray:
        """d(E/E0)/dT [1/°C]."""
        t = np.asarray(temperature, dtype=np.float64)
        s = np.full_like(t, self.coefficient)
        if self.freezing_temperature is not None:
            s = s + np.where(t < self.freezing_temperature, self.freezing_coefficient, 0.0)
        return s

    def drift_bound(self, max_rate: float, segment_hours: float, temperature: float) -> float:
        """Bound of |ΔE/E0| within a segment: max |dT/dt| [°C/h] · length [h] · the larger
        |d(E/E0)/dT| of the two branches if the segment may straddle T_f."""
        slope = abs(self.coefficient)
        if self.freezing_temperature is not None and temperature < self.freezing_temperature + max_rate * segment_hours:
            slope = abs(self.coefficient + self.freezing_coefficient)
        return max_rate * segment_hours * slope

    def thermal_strain(self, temperature: float) -> float:
        """Free thermal strain α_th·(T − T0) [-] (elongation positive)."""
        return self.thermal_expansion * (temperature - self.reference_temperature)


def hours_to_datetime(start: datetime, hours: float) -> datetime:
    """The date ``hours`` after ``start``."""
    return start + timedelta(hours=hours)
