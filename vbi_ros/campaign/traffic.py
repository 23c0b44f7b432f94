"""Traffic that follows the clock: flow by hour of day and day of week.

Units: flows in veh/h per direction, hours UTC of the campaign's dates.

The mean flow of a direction during a segment that starts at date τ is

    q(τ) = peak_flow[direction] · hourly[hour(τ)] · weekday[dow(τ)]

with ``hourly`` 24 factors (the hour's share of the peak hour, 1 at the peak) and ``weekday``
7 factors (Monday first). The defaults (:data:`DEFAULT_HOURLY`, :data:`DEFAULT_WEEKDAY`) are a
typical two-peak weekday profile of an inter-urban road (morning peak 07–08 h, evening peak
16–18 h, night flow ~5 % of the peak) with lighter weekends (Saturday 0.75, Sunday 0.55), the
shape of the hourly count profiles in traffic-engineering guides (e.g. the FHWA Traffic
Monitoring Guide's hour-of-day factors); round numbers, not a fit. The class mix is
:data:`vbi_ros.traffic.defaults.DEFAULT_MIX` except at night (22–06 h) and on weekends, where
the heavy-vehicle share is scaled by ``heavy_share_off_peak`` (default 0.5) and cars take the
rest. Vehicles, speeds and payloads are drawn by :mod:`vbi_ros.traffic.random_traffic`
(Poisson-like arrivals with a 1 s minimum headway, seeded per segment).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from vbi_ros.traffic.defaults import DEFAULT_MIX, parse_mix

DEFAULT_HOURLY: tuple[float, ...] = (
    0.05, 0.04, 0.04, 0.05, 0.10, 0.30, 0.70, 1.00, 0.90, 0.65, 0.60, 0.62,
    0.65, 0.62, 0.65, 0.75, 0.95, 1.00, 0.80, 0.55, 0.40, 0.30, 0.20, 0.10,
)
DEFAULT_WEEKDAY: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.05, 0.75, 0.55)


@dataclass(frozen=True)
class TrafficProfile:
    """Flow and class mix by date (module docstring)."""

    peak_flow: tuple[tuple[str, float], ...] = (("left_to_right", 600.0), ("right_to_left", 600.0))
    hourly: tuple[float, ...] = DEFAULT_HOURLY
    weekday: tuple[float, ...] = DEFAULT_WEEKDAY
    class_mix: str = DEFAULT_MIX
    heavy_share_off_peak: float = 0.5
    enabled: bool = True

    def flows(self, when: datetime) -> dict[str, float]:
        """Mean flow [veh/h] per direction at ``when``."""
        if not self.enabled:
            return {}
        k = self.hourly[when.hour] * self.weekday[when.weekday()]
        return {d: q * k for d, q in self.peak_flow}

    def mix(self, when: datetime) -> dict[str, float]:
        """Class probabilities at ``when``."""
        mix = parse_mix(self.class_mix)
        off_peak = when.hour >= 22 or when.hour < 6 or when.weekday() >= 5
        if not off_peak or "car" not in mix:
            return mix
        heavy = {c: p * self.heavy_share_off_peak for c, p in mix.items() if c != "car"}
        heavy["car"] = 1.0 - sum(heavy.values())
        return {c: heavy[c] for c in mix}
