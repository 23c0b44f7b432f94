"""What an offline run will need, checked before anything large is allocated.

:func:`estimate_run` counts the time steps of a run (as
:func:`vbi_ros.core.simulate.time_grid` will lay them out, without building the grid) and
estimates the memory of its histories: every step keeps the beam's displacement, velocity,
acceleration, bending moment, shear and static responses over all degrees of freedom, and
each vehicle's states, wheel positions and contact forces; measured peaks are about 13 floats
per beam DOF and step and about 12 per vehicle DOF or wheel and step, and the estimate uses
:data:`FLOATS_PER_CHANNEL` = 16. :func:`check_run` refuses a run beyond
:data:`~vbi_ros.scenario.limits.MAX_STEPS`, :data:`~vbi_ros.scenario.limits.MAX_RUN_BYTES` or
:data:`~vbi_ros.scenario.limits.MEMORY_FRACTION` of the machine's available memory, with one
line naming the fields to change.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from vbi_ros.core.simulate import SimulationConfig, event_duration
from vbi_ros.errors import ScenarioError
from vbi_ros.scenario.limits import MAX_RUN_BYTES, MAX_STEPS, MEMORY_FRACTION

FLOATS_PER_CHANNEL = 16
"""Float64 values kept per time step for each beam DOF, vehicle DOF and wheel (see above)."""

FIXED_BYTES = 64 << 20
"""Memory of a run independent of its length (the beam's matrices, the interpreter...)."""

ITERATIVE_FACTOR = 2
"""The iterative procedures keep the previous iteration's histories as well."""


@dataclass(frozen=True)
class RunEstimate:
    """``n_steps`` time steps (float: may be astronomically large) and the estimated peak
    memory ``bytes`` of an offline run of ``duration`` [s] at step ``dt`` [s] with
    ``channels`` recorded values per step."""

    n_steps: float
    bytes: float
    duration: float
    dt: float
    channels: int


def step_count(config: SimulationConfig) -> tuple[float, float, float]:
    """``(n_steps, duration [s], dt [s])`` of the run, as ``time_grid`` lays them out (no grid
    is built; ``n_steps`` may be inf)."""
    duration = event_duration(config)
    dt = config.options.dt
    if not (math.isfinite(duration) and duration > 0):
        return 1.0, duration, dt  # time_grid refuses it with its own message
    if config.options.vbi2d_compatible:
        sps = config.steps_per_second if config.steps_per_second is not None else 1.0 / dt
        steps = sps * duration
        n = max(1.0, float(math.ceil(steps)) if math.isfinite(steps) else math.inf)
        return n, duration, (duration / n if math.isfinite(n) else 0.0)
    ratio = duration / dt
    n = max(1.0, float(math.ceil(ratio - 1e-9)) if math.isfinite(ratio) else math.inf)
    return n, duration, dt


def estimate_run(config: SimulationConfig, iterative: bool = False) -> RunEstimate:
    """The :class:`RunEstimate` of ``config`` (``iterative``: a full- or step-iteration run)."""
    n, duration, dt = step_count(config)
    channels = config.beam.n_dof + sum(v.model.n_dof + 2 * v.model.n_wheels + 2
                                       for v in config.vehicles)
    per_step = 8.0 * FLOATS_PER_CHANNEL * channels * (ITERATIVE_FACTOR if iterative else 1)
    return RunEstimate(n, FIXED_BYTES + per_step * (n + 1), duration, dt, channels)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or None."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


BEAM_MATRICES = 12
"""Dense (n_dof x n_dof) float64 matrices alive while a beam is assembled and its modes
solved (full and reduced stiffness, mass and damping, the mode shapes, the eigensolver's
work space)."""


def check_beam(elements: int, supports: int, available: int | None = None) -> float:
    """Raise :class:`ScenarioError` if assembling a beam of ``elements`` elements (and up to
    ``supports`` extra nodes at supports) would need more than :data:`MEMORY_FRACTION` of the
    available memory; return the estimate [bytes]."""
    n_dof = 2 * (elements + 1 + supports)
    need = FIXED_BYTES + 8.0 * BEAM_MATRICES * n_dof * n_dof
    free = available_memory() if available is None else available
    if free is not None and need > MEMORY_FRACTION * free:
        raise ScenarioError(f"bridge.elements = {elements}: assembling the beam would need about "
                            f"{_gib(need)} of memory (dense matrices of {n_dof} DOFs); this "
                            f"machine has {_gib(free)} available, and a run may use "
                            f"{MEMORY_FRACTION:.0%} of it: use fewer elements")
    return need


def _gib(n: float) -> str:
    if not math.isfinite(n):
        return "an unbounded amount"
    gib = n / (1 << 30)
    return f"{gib:.3g} GiB" if gib < 1e6 else f"{n / (1 << 50):.3g} PiB"


def _culprit(config: SimulationConfig, duration: float) -> str:
    """The scenario fields that set the run length, for the message."""
    dt = f"solver.dt = {config.options.dt:g} s"
    if config.duration is not None:
        return f"solver.duration = {config.duration:g} s at {dt}"
    crossing = duration - config.free_vibration
    if config.free_vibration > crossing:
        return f"solver.free_vibration = {config.free_vibration:g} s at {dt}"
    return f"{dt} over the {crossing:.3g} s until the last vehicle has left the bridge"


def check_run(config: SimulationConfig, iterative: bool = False,
              available: int | None = None, memory: bool = True) -> RunEstimate:
    """Raise :class:`ScenarioError` if the offline run of ``config`` needs more than
    :data:`MAX_STEPS` steps, more than :data:`MAX_RUN_BYTES` or more than
    :data:`MEMORY_FRACTION` of ``available`` memory (default: :func:`available_memory`);
    return the estimate otherwise. ``memory=False`` checks the step count only (a live run
    keeps no histories)."""
    est = estimate_run(config, iterative)
    steps = f"{est.n_steps:.3g}" if math.isfinite(est.n_steps) else "unboundedly many"
    if est.n_steps > MAX_STEPS:
        raise ScenarioError(
            f"{_culprit(config, est.duration)}: the run would take {steps} time steps ({est.duration:.6g} s "
            f"of simulated time); at most {MAX_STEPS:.3g} are allowed (scenarios/README.md, "
            "Limits): use a larger dt or a shorter event")
    if not memory:
        return est
    what = (f"the run would need about {_gib(est.bytes)} of memory ({steps} steps x "
            f"{est.channels} recorded DOFs and wheels)")
    fix = "use a larger solver.dt, a shorter solver.duration or fewer bridge.elements"
    if est.bytes > MAX_RUN_BYTES:
        raise ScenarioError(f"{_culprit(config, est.duration)}: {what}; at most {_gib(MAX_RUN_BYTES)} are "
                            f"allowed (scenarios/README.md, Limits): {fix}")
    free = available_memory() if available is None else available
    if free is not None and est.bytes > MEMORY_FRACTION * free:
        raise ScenarioError(f"{_culprit(config, est.duration)}: {what}; this machine has {_gib(free)} "
                            f"available, and a run may use {MEMORY_FRACTION:.0%} of it: {fix}")
    return est
