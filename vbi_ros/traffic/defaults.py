"""Ready-made random-traffic settings and the injection form of a generated vehicle.

Shared by the traffic node and offline users (benchmarks, sweeps) so both make the same
traffic from the same parameters. Speeds in m/s, flows in veh/h.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from vbi_ros.errors import ScenarioError
from vbi_ros.traffic.random_traffic import (
    DEFAULT_PAYLOAD,
    RandomTrafficSpec,
    TrafficVehicle,
    scenario_vehicle,
    speed_distribution,
)

DEFAULT_MIX = "car:0.7,rigid_truck_2axle:0.12,rigid_truck_3axle:0.08,articulated_truck_5axle:0.1"
"""Class mix of the default random traffic (catalogue names: probability)."""

CAR_SPEED = (25.0, 3.0, 15.0, 36.0)
TRUCK_SPEED = (22.0, 2.0, 15.0, 27.0)
"""(mean, std, min, max) of the truncated-normal speeds [m/s]; cars vs every other class."""


def parse_mix(text: str) -> dict[str, float]:
    """``"a:0.5,b:0.5"`` -> {"a": 0.5, "b": 0.5}; ScenarioError naming the bad item."""
    mix: dict[str, float] = {}
    for item in filter(None, (p.strip() for p in text.split(","))):
        name, sep, value = item.partition(":")
        try:
            mix[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise ScenarioError(f"parameter class_mix: item {item!r} must be 'class:probability'")
    return mix


def default_spec(bridge_length: float, flows: Mapping[str, float], duration: float, seed: int = 0,
                 mix: str = DEFAULT_MIX, approach: float = 50.0, min_headway: float = 1.0) -> RandomTrafficSpec:
    """Random traffic with the default speed laws and payload variation for trucks."""
    mix_map = parse_mix(mix)
    speeds = {c: speed_distribution(*(CAR_SPEED if c == "car" else TRUCK_SPEED)) for c in mix_map}
    return RandomTrafficSpec(flow=dict(flows), class_mix=mix_map, speeds=speeds, duration=duration,
                             bridge_length=bridge_length, seed=seed, approach=approach,
                             min_headway=min_headway,
                             payload={c: DEFAULT_PAYLOAD for c in mix_map if c != "car"})


def injection(tv: TrafficVehicle) -> tuple[float, dict[str, Any]]:
    """(start_time [s], scenario vehicle entry) to inject ``tv``; a vehicle that would have
    started before t = 0 starts at t = 0 further along its approach."""
    if tv.start_time >= 0:
        return tv.start_time, dict(tv.entry)
    return 0.0, scenario_vehicle(tv, 0.0)


MAX_SCHEDULED_VEHICLES = 100_000
"""Most random vehicles one run may schedule (drawn and validated before t = 0, ~1 ms each)."""


@dataclass(frozen=True)
class RandomTrafficParameters:
    """The traffic node's random-mode parameters (its ROS parameter names) and defaults."""

    flow_left_to_right: float = 600.0  # veh/h
    flow_right_to_left: float = 600.0  # veh/h
    traffic_duration: float = 600.0  # s of arrivals
    seed: int = 0
    class_mix: str = DEFAULT_MIX
    approach: float = 50.0  # m before the bridge at which vehicles appear
    min_headway: float = 1.0  # s between arrivals in one direction
    lookahead: float = 30.0  # s of sim time a vehicle is sent before it starts

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> RandomTrafficParameters:
        """The parameters among ``values`` (other keys ignored), defaults for the rest."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})  # type: ignore[arg-type]

    def expected_vehicles(self) -> float:
        """Vehicles the schedule will hold on average (both directions)."""
        return (float(self.flow_left_to_right) + float(self.flow_right_to_left)) * float(self.traffic_duration) / 3600.0

    def spec(self, bridge_length: float) -> RandomTrafficSpec:
        """The traffic specification; raises :class:`ScenarioError` when the schedule would
        exceed :data:`MAX_SCHEDULED_VEHICLES` (it is drawn whole before the run starts)."""
        expected = self.expected_vehicles()
        if not expected <= MAX_SCHEDULED_VEHICLES:
            raise ScenarioError(
                f"traffic_duration = {float(self.traffic_duration):g} s at {float(self.flow_left_to_right):g} + "
                f"{float(self.flow_right_to_left):g} veh/h: about {expected:.3g} vehicles, at most "
                f"{MAX_SCHEDULED_VEHICLES} per run (split the run or lower the flow)")
        return default_spec(bridge_length, {"left_to_right": float(self.flow_left_to_right),
                                            "right_to_left": float(self.flow_right_to_left)},
                            float(self.traffic_duration), int(self.seed), self.class_mix,
                            float(self.approach), float(self.min_headway))


def sent_before_start(params: RandomTrafficParameters, bridge_length: float) -> int:
    """How many vehicles the traffic node sends at t = 0 (those starting within its lookahead):
    what bridge_solver must wait for before it starts, so that no vehicle starts late."""
    from vbi_ros.traffic.catalogue import load_catalogue
    from vbi_ros.traffic.random_traffic import generate

    return sum(1 for tv in generate(params.spec(bridge_length), load_catalogue())
               if injection(tv)[0] <= params.lookahead)
