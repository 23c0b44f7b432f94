"""The engine configuration of one sweep run, with the per-process caches of the parts runs
share.

Runs that differ only in their vehicles and solver settings share a bridge (beam matrices and
modes) and a road: :func:`build_run_config` builds those once per worker process (up to
:data:`STRUCTURE_CACHE_SIZE` bridges, :data:`ROAD_CACHE_SIZE` generated ISO 8608 roads) and
the rest per run with the scenario's own builder. :func:`check_run_budget` applies the offline
step and memory limits before anything is allocated.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections import OrderedDict
from dataclasses import replace

from vbi_ros.core.beam import BeamModel
from vbi_ros.core.iso8608 import Iso8608Spec, generate
from vbi_ros.core.profile import RoadProfile, SampledProfile
from vbi_ros.core.simulate import SimulationConfig
from vbi_ros.errors import ScenarioError, prefixed
from vbi_ros.scenario.budget import check_run
from vbi_ros.scenario.build import build, build_config
from vbi_ros.scenario.load import LoadedScenario

STRUCTURE_CACHE_SIZE = 16
"""Bridges (beam model and road) kept per worker process."""
ROAD_CACHE_SIZE = 8
"""Generated ISO 8608 roads kept per worker process."""

_STRUCTURES: OrderedDict[str, tuple[BeamModel, RoadProfile]] = OrderedDict()


@functools.lru_cache(maxsize=ROAD_CACHE_SIZE)
def iso_road(spec: Iso8608Spec) -> SampledProfile:
    """The generated ISO 8608 road of ``spec`` (cached per process)."""
    x, h = generate(spec)
    return SampledProfile(x, h, source=f"ISO 8608 Gd(n0) = {spec.gd_n0:g} m^3, seed {spec.seed}")


def _structure_key(loaded: LoadedScenario, iso: Iso8608Spec | None) -> str:
    dump = loaded.scenario.model_dump(mode="json")
    rest = {k: v for k, v in dump.items() if k not in ("vehicles", "solver", "name", "description")}
    blob = json.dumps({"rest": rest, "base": str(loaded.base_dir), "iso": repr(iso)},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def check_run_budget(config: SimulationConfig, where: str) -> None:
    """The offline step and memory limits of one run (scenarios/README.md, Limits), checked
    before anything is allocated; :class:`ScenarioError` naming the run."""
    try:
        check_run(config)
    except ScenarioError as exc:
        raise prefixed(exc, where) from None


def build_run_config(loaded: LoadedScenario, iso: Iso8608Spec | None) -> SimulationConfig:
    """The engine configuration of a validated run.

    Runs that share a bridge and road (same structure key) reuse the beam model and the road
    profile built for the first of them; everything else is built per run by the scenario's
    own :func:`~vbi_ros.scenario.build.build`."""
    key = _structure_key(loaded, iso)
    hit = _STRUCTURES.get(key)
    if hit is not None:
        _STRUCTURES.move_to_end(key)
        return build(loaded, beam=hit[0], profile=hit[1])[0]
    config = build_config(loaded)
    if iso is not None:
        config = replace(config, profile=iso_road(iso))
    _STRUCTURES[key] = (config.beam, config.profile)
    while len(_STRUCTURES) > STRUCTURE_CACHE_SIZE:
        _STRUCTURES.popitem(last=False)
    return config


__all__ = ["ROAD_CACHE_SIZE", "STRUCTURE_CACHE_SIZE", "build_run_config", "check_run_budget", "iso_road"]
