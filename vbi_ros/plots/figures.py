"""The figures of ``vbi-ros plot`` under their historical import path (a re-export module).

The code lives in one module per concern; this module only gathers their public names so
that ``from vbi_ros.plots import figures`` and ``figures.<name>`` keep working:

* :mod:`vbi_ros.plots.reduce` -- data reduction (spectra, deflection under a point,
  mid-span, decimation of fields and series, DOF and wheel facts); no matplotlib;
* :mod:`vbi_ros.plots.draw` -- canvas, colours, sizes and shared layouts;
* :mod:`vbi_ros.plots.beam_figures` and :mod:`vbi_ros.plots.vehicle_figures` -- one
  function per figure;
* :mod:`vbi_ros.plots.registry` -- :data:`FIGURES`, :func:`planned_figures` and
  :func:`save_png_atomic`.

Importing it imports matplotlib (Agg canvas only, never pyplot, so the user's backend is
left alone). Units are SI in the result file and as stated on each axis in the figures
(mm, kN, kN·m where that reads better); displacements are positive upward, sagging moment
positive.
"""

from __future__ import annotations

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
from vbi_ros.plots.draw import ROW_IN, WIDTH_IN, vehicle_colors, wheel_colors
from vbi_ros.plots.reduce import (
    MAX_CONTOUR_T,
    MAX_CONTOUR_X,
    MAX_LINE_POINTS,
    deflection_at,
    envelope,
    is_rotational_dof,
    midspan_node,
    midspan_x,
    n_wheels,
    on_beam_interval,
    peak_frequency,
    rotational_dofs,
    spectrum,
    subsample_field,
    translational_dofs,
    vehicle_label,
)
from vbi_ros.plots.registry import FIGURES, FigureSpec, VehicleFigure, planned_figures, save_png_atomic
from vbi_ros.plots.vehicle_figures import (
    contact_forces,
    road_profile,
    vehicle_accelerations,
    vehicle_positions,
    vehicle_responses,
)

__all__ = [
    "DEFAULT_MODES",
    "FIGURES",
    "MAX_CONTOUR_T",
    "MAX_CONTOUR_X",
    "MAX_LINE_POINTS",
    "ROW_IN",
    "WIDTH_IN",
    "FigureSpec",
    "VehicleFigure",
    "beam_deflection_under_wheels",
    "beam_displacement_contour",
    "beam_frequencies",
    "beam_mode_shapes",
    "bending_moment_contour",
    "contact_forces",
    "deflection_at",
    "envelope",
    "is_rotational_dof",
    "midspan_bending_moment",
    "midspan_displacement",
    "midspan_node",
    "midspan_x",
    "n_wheels",
    "on_beam_interval",
    "peak_frequency",
    "planned_figures",
    "road_profile",
    "rotational_dofs",
    "save_png_atomic",
    "shear_contour",
    "spectrum",
    "static_bending_moment_contour",
    "static_displacement_contour",
    "subsample_field",
    "translational_dofs",
    "vehicle_accelerations",
    "vehicle_colors",
    "vehicle_label",
    "vehicle_positions",
    "vehicle_responses",
    "wheel_colors",
]
