"""The registry of ``vbi-ros plot``: which figures exist, in what order, and how they are written.

:data:`FIGURES` lists every figure kind with its stable name (file ``<name>.png``;
per-vehicle figures ``<name>_veh<i>.png``, i 0-based), its VBI-2D flag and its maker; the
names are those of :data:`vbi_ros.plots.FIGURE_NAMES`, checked at import.
:func:`planned_figures` binds the makers to one result lazily, and :func:`save_png_atomic`
writes a Figure as a PNG that appears complete or not at all. A PNG written at an integer
dpi is exactly ``size_in * dpi`` pixels (sizes are whole inches, :mod:`vbi_ros.plots.draw`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
from matplotlib.figure import Figure

from vbi_ros.core.simulate import SimulationResult
from vbi_ros.errors import ArgumentError, field_error
from vbi_ros.plots import FIGURE_NAMES
from vbi_ros.plots.beam_figures import (
    DEFAULT_MODES,
    beam_deflection_under_wheels,
    beam_displacement_contour,
    beam_frequencies,
    beam_mode_shapes,
    bending_moment_contour,
    midspan_bending_moment,
    midspan_displacement,
    shear_contour,
    static_bending_moment_contour,
    static_displacement_contour,
)
from vbi_ros.plots.vehicle_figures import (
    contact_forces,
    road_profile,
    vehicle_accelerations,
    vehicle_positions,
    vehicle_responses,
)

VehicleFigure = Callable[[SimulationResult, int], Figure]
"""The signature of a per-vehicle figure: (result, 0-based vehicle index) -> Figure."""


@dataclass(frozen=True)
class FigureSpec:
    """One figure kind: its stable name, VBI-2D flag, description and maker."""

    name: str
    vbi2d: str
    description: str
    make: Callable[..., Figure]
    per_vehicle: bool = False


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec("beam_frequencies", "P1", "beam natural frequencies", beam_frequencies),
    FigureSpec("beam_mode_shapes", "P2", "first n beam mode shapes", beam_mode_shapes),
    FigureSpec("vehicle_positions", "P3", "wheel positions over time, bridge shaded",
               vehicle_positions),
    FigureSpec("road_profile", "P4", "road profile under each wheel and its rate",
               road_profile),
    FigureSpec("beam_displacement_contour", "P5", "beam displacement x-t, wheel paths",
               beam_displacement_contour),
    FigureSpec("beam_deflection_under_wheels", "P6", "beam deflection under each wheel",
               beam_deflection_under_wheels),
    FigureSpec("static_displacement_contour", "P11", "quasi-static displacement x-t",
               static_displacement_contour),
    FigureSpec("contact_forces", "P13", "wheel contact forces, static loads dashed",
               contact_forces),
    FigureSpec("bending_moment_contour", "P16", "bending moment x-t",
               bending_moment_contour),
    FigureSpec("static_bending_moment_contour", "P17", "quasi-static bending moment x-t",
               static_bending_moment_contour),
    FigureSpec("shear_contour", "P18", "shear force x-t", shear_contour),
    FigureSpec("midspan_displacement", "P20", "mid-span displacement, dynamic vs static",
               midspan_displacement),
    FigureSpec("midspan_bending_moment", "P20", "mid-span bending moment, dynamic vs "
               "static", midspan_bending_moment),
    FigureSpec("vehicle_responses", "P23", "vehicle DOF u, v, a (one file per vehicle)",
               vehicle_responses, per_vehicle=True),
    FigureSpec("vehicle_accelerations", "P26/P27", "vehicle accelerations and PSD (one "
               "file per vehicle)", vehicle_accelerations, per_vehicle=True),
)
"""Every figure, in the order they are written."""

if tuple(spec.name for spec in FIGURES) != FIGURE_NAMES:  # pragma: no cover
    raise RuntimeError("vbi_ros.plots.FIGURE_NAMES is out of step with registry.FIGURES")


def planned_figures(
    res: SimulationResult,
    names: Sequence[str] | None = None,
    n_modes: int = DEFAULT_MODES,
) -> Iterator[tuple[str, Callable[[], Figure]]]:
    """Yield ``(file stem, make)`` for each selected figure (all if ``names`` is None).

    Figures are made lazily, one at a time, so a long run never holds them all.
    """
    selected = set(FIGURE_NAMES if names is None else names)
    unknown = selected.difference(FIGURE_NAMES)
    if unknown:
        raise field_error(ArgumentError, "figure names", sorted(unknown),
                          f"unknown; choose from {', '.join(FIGURE_NAMES)}")
    for spec in FIGURES:
        if spec.name not in selected:
            continue
        if spec.per_vehicle:
            for i in range(len(res.vehicles)):
                yield f"{spec.name}_veh{i}", _bind_vehicle(spec.make, res, i)
        elif spec.name == "beam_mode_shapes":
            yield spec.name, _bind_modes(spec.make, res, n_modes)
        else:
            yield spec.name, _bind(spec.make, res)


def _bind(make: Callable[..., Figure], res: SimulationResult) -> Callable[[], Figure]:
    return lambda: make(res)


def _bind_vehicle(
    make: Callable[..., Figure], res: SimulationResult, i: int
) -> Callable[[], Figure]:
    return lambda: make(res, i)


def _bind_modes(
    make: Callable[..., Figure], res: SimulationResult, n: int
) -> Callable[[], Figure]:
    return lambda: make(res, n)


def save_png_atomic(fig: Figure, path: Path, dpi: int) -> None:
    """Write ``fig`` to ``path`` as PNG via a temporary file in the same directory.

    The file appears complete or not at all (``os.replace``); the temporary file is
    removed on any error, including KeyboardInterrupt.
    """
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            with matplotlib.rc_context({"agg.path.chunksize": 20000}):
                fig.savefig(fh, format="png", dpi=dpi)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
