"""Headline figures of a run: peak responses, their static counterparts and the dynamic
amplification factors (DAF = peak dynamic / peak static response, same sign convention).

Displacement peaks are the most downward (most negative) values; bending-moment peaks the
largest sagging (positive) values. The reference section is the node nearest mid-length,
unless that node never moves (a rigid support at mid-length, the clamped end of a
one-element cantilever): then it is the nearest node that does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.core.extremes import Extremes, compute_extremes
from vbi_ros.core.liftoff import LiftoffReport, format_liftoff
from vbi_ros.core.simulate import SimulationResult

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Peak:
    """An extreme ``value`` at position ``x`` [m] and time ``t`` [s]."""

    value: float
    x: float
    t: float


@dataclass(frozen=True)
class ResponseSummary:
    """Peak dynamic and static values of one response and their ratio."""

    dynamic: Peak
    static: Peak

    @property
    def amplification(self) -> float:
        """Dynamic amplification factor (nan when the static response is zero)."""
        return self.dynamic.value / self.static.value if self.static.value != 0 else float("nan")


@dataclass(frozen=True)
class VehicleSummary:
    name: str
    model: str
    frequencies_hz: FloatArray
    gross_weight: float
    max_contact_force: float
    min_contact_force: float


@dataclass(frozen=True)
class EventSummary:
    """Summary of a run at the reference section (``x_ref``) and over the whole beam."""

    x_ref: float
    displacement_ref: ResponseSummary
    bending_moment_ref: ResponseSummary
    displacement_max: ResponseSummary
    bending_moment_max: ResponseSummary
    beam_frequencies_hz: FloatArray
    vehicles: tuple[VehicleSummary, ...]
    duration: float
    n_steps: int
    extremes: Extremes | None = None
    liftoff: tuple[LiftoffReport, ...] = ()
    """Wheel lift-off of each vehicle, in the order of ``vehicles``."""


def _peak(values: FloatArray, t: FloatArray, x: FloatArray, lowest: bool) -> Peak:
    flat = np.argmin(values) if lowest else np.argmax(values)
    k, j = np.unravel_index(flat, values.shape)
    return Peak(float(values[k, j]), float(x[j]), float(t[k]))


def reference_node(x: FloatArray, length: float, disp: FloatArray, disp_static: FloatArray) -> int:
    """Index of the reference section: the node nearest mid-length, or, if that node's
    displacement is zero throughout (dynamic and static), the nearest node that moves."""
    dist = np.abs(x - length / 2)
    j = int(np.argmin(dist))
    if disp[:, j].any() or disp_static[:, j].any():
        return j
    moving = disp.any(axis=0) | disp_static.any(axis=0)
    if not moving.any():
        return j
    return int(np.argmin(np.where(moving, dist, np.inf)))


def summarize(result: SimulationResult) -> EventSummary:
    """Compute the :class:`EventSummary` of ``result``."""
    t, x = result.t, result.beam_x
    j = reference_node(x, result.beam_length, result.beam_disp, result.beam_disp_static)
    xj = x[j:j + 1]

    def both(dyn: FloatArray, sta: FloatArray, lowest: bool, col: int | None) -> ResponseSummary:
        if col is not None:
            return ResponseSummary(_peak(dyn[:, col:col + 1], t, xj, lowest),
                                   _peak(sta[:, col:col + 1], t, xj, lowest))
        return ResponseSummary(_peak(dyn, t, x, lowest), _peak(sta, t, x, lowest))

    vehicles = tuple(
        VehicleSummary(v.name, v.preset, v.frequencies_hz, float(v.static_wheel_loads.sum()),
                       float(v.contact_force.max()), float(v.contact_force.min()))
        for v in result.vehicles)
    return EventSummary(
        x_ref=float(x[j]),
        displacement_ref=both(result.beam_disp, result.beam_disp_static, True, j),
        bending_moment_ref=both(result.beam_bm, result.beam_bm_static, False, j),
        displacement_max=both(result.beam_disp, result.beam_disp_static, True, None),
        bending_moment_max=both(result.beam_bm, result.beam_bm_static, False, None),
        beam_frequencies_hz=result.beam_frequencies_hz,
        vehicles=vehicles,
        duration=float(t[-1]),
        n_steps=int(t.size - 1),
        extremes=compute_extremes(result),
        liftoff=result.liftoff(),
    )


def format_summary(s: EventSummary, title: str = "") -> str:
    """The summary as a one-screen text table."""
    def row(label: str, r: ResponseSummary, scale: float, unit: str) -> str:
        return (f"  {label:<34} {r.dynamic.value * scale:>10.4f} {unit:<4} (x {r.dynamic.x:6.2f} m, "
                f"t {r.dynamic.t:6.3f} s)   static {r.static.value * scale:>10.4f}   "
                f"DAF {r.amplification:6.3f}")

    lines = [title] if title else []
    lines.append(f"  {s.n_steps} steps over {s.duration:.3f} s; bridge frequencies "
                 + ", ".join(f"{f:.3f}" for f in s.beam_frequencies_hz[:4]) + " Hz")
    lines.append(row(f"displacement at x = {s.x_ref:.2f} m", s.displacement_ref, 1e3, "mm"))
    lines.append(row(f"bending moment at x = {s.x_ref:.2f} m", s.bending_moment_ref, 1e-3, "kN·m"))
    lines.append(row("displacement, whole beam", s.displacement_max, 1e3, "mm"))
    lines.append(row("bending moment, whole beam", s.bending_moment_max, 1e-3, "kN·m"))
    if s.extremes is not None:
        e = s.extremes
        mid = (f"; at mid-span (x = {e.midspan_x:.2f} m) displacement {e.daf_disp_midspan:.3f}, "
               f"bending moment {e.daf_bm_midspan:.3f}") if np.isfinite(e.midspan_x) else ""
        lines.append(f"  DAF (VBI-2D .Min/.Max): displacement {e.daf_disp:.3f}, bending moment "
                     f"{e.daf_bm:.3f}{mid}; shear {e.shear.min.value / 1e3:.1f}.."
                     f"{e.shear.max.value / 1e3:.1f} kN")
    for v in s.vehicles:
        freqs = ", ".join(f"{f:.3f}" for f in v.frequencies_hz)
        lines.append(f"  vehicle {v.name} ({v.model}): weight {v.gross_weight / 1e3:.1f} kN, "
                     f"contact force {v.min_contact_force / 1e3:.1f}..{v.max_contact_force / 1e3:.1f} kN, "
                     f"frequencies {freqs} Hz")
    if s.liftoff:
        lifted = [line for v, rep in zip(s.vehicles, s.liftoff) for line in format_liftoff(v.name, rep)]
        lines.extend(lifted or ["  lift-off: none (every contact force >= 0 throughout)"])
    return "\n".join(lines)
