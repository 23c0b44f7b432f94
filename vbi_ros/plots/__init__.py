"""Figures of a ``vbi-ros simulate`` result file (``vbi-ros plot``).

* :mod:`vbi_ros.plots.reduce` -- data reduction: spectra, deflection between nodes,
  mid-span, decimation for drawing, DOF and wheel facts (numpy and scipy; no matplotlib);
* :mod:`vbi_ros.plots.draw` -- drawing helpers: Agg canvas, sizes, colours, shared layouts;
* :mod:`vbi_ros.plots.beam_figures`, :mod:`vbi_ros.plots.vehicle_figures` -- one function
  per figure returning a matplotlib Figure. Each takes a
  :class:`~vbi_ros.core.simulate.SimulationResult` read (and validated) by
  :func:`vbi_ros.io.result_npz.load_result` (``docs/npz_format.md``);
* :mod:`vbi_ros.plots.registry` -- the registry ``FIGURES``, ``planned_figures`` and
  ``save_png_atomic``;
* :mod:`vbi_ros.plots.figures` -- all of the public names above under their historical path.

Plotting only reads the result file; it never runs the simulation. Units are SI (figures
show mm, kN and kN·m where that reads better, always stated on the axis).
"""

FIGURE_NAMES: tuple[str, ...] = (
    "beam_frequencies",  # P1
    "beam_mode_shapes",  # P2
    "vehicle_positions",  # P3
    "road_profile",  # P4
    "beam_displacement_contour",  # P5
    "beam_deflection_under_wheels",  # P6
    "static_displacement_contour",  # P11
    "contact_forces",  # P13
    "bending_moment_contour",  # P16
    "static_bending_moment_contour",  # P17
    "shear_contour",  # P18
    "midspan_displacement",  # P20 (displacement twin)
    "midspan_bending_moment",  # P20
    "vehicle_responses",  # P23, one file per vehicle: vehicle_responses_veh<i>.png
    "vehicle_accelerations",  # P26 + P27, one file per vehicle
)
"""Stable figure names, in writing order (kept here so ``--help`` needs no matplotlib)."""

__all__ = ["FIGURE_NAMES"]
