"""Drawing helpers shared by the figures of ``vbi-ros plot``: canvas, colours, lines, legends.

Figures are drawn on an explicit Agg canvas (``FigureCanvasAgg``), never through pyplot, so
importing this module does not change the user's matplotlib backend and the figures are
safe to make from a GUI session or a thread. Sizes are whole inches (width
:data:`WIDTH_IN`) so that a PNG written at an integer dpi is exactly ``size_in * dpi``
pixels.

Values come in SI from the result file; :data:`MM` and :data:`KN` scale them to the
displayed mm and kN (kN·m). Displacements are drawn positive upward, sagging moment
positive. Long series and large fields are decimated by :mod:`vbi_ros.plots.reduce`
before they are drawn.

* :func:`new_figure`, :func:`vehicle_colors`, :func:`wheel_colors`: canvas and colours;
* :func:`series`, :func:`no_data`, :func:`legend_right`, :func:`shade_on_beam`: axes helpers;
* :func:`vehicle_rows` (one row of axes per vehicle) and :func:`field_figure` (an x-t colour
  map with the wheel paths): the two layouts several figures share.
"""

from __future__ import annotations

from typing import Any

import matplotlib
import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from vbi_ros.core.simulate import FloatArray, SimulationResult, VehicleResult
from vbi_ros.plots.reduce import envelope, n_wheels, on_beam_interval, subsample_field, vehicle_label

WIDTH_IN = 10
"""Width of every figure [in]."""
ROW_IN = 2
"""Height of one vehicle row in the per-vehicle-row figures [in]."""

MM = 1e3
"""Displayed millimetres per metre (displacement, and mrad per rad)."""
KN = 1e-3
"""Displayed kilonewtons per newton (force, shear; kN·m per N·m)."""


def new_figure(height_in: float, width_in: float = WIDTH_IN) -> Figure:
    """An empty constrained-layout Figure of the given size [in] on its own Agg canvas."""
    fig = Figure(figsize=(width_in, height_in), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def vehicle_colors(n: int) -> list[tuple[float, float, float, float]]:
    """Distinct colours for ``n`` vehicles (tab10 up to 10, tab20 beyond, cycled)."""
    cmap = matplotlib.colormaps["tab10" if n <= 10 else "tab20"]
    size = 10 if n <= 10 else 20
    return [cmap(i % size) for i in range(n)]


def wheel_colors(n: int) -> list[tuple[float, float, float, float]]:
    """Distinct colours for ``n`` wheels of one vehicle (tab10, cycled)."""
    cmap = matplotlib.colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def series(ax: Axes, t: FloatArray, y: FloatArray, **kwargs: Any) -> None:
    """``ax.plot(t, y)`` of a long time series through :func:`envelope`."""
    td, yd = envelope(t, y)
    ax.plot(td, yd, **kwargs)


def no_data(ax: Axes, text: str) -> None:
    """Write ``text`` in the middle of an empty ``ax``, without ticks."""
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])


def legend_right(ax: Axes) -> None:
    """The legend of ``ax`` outside its right edge (none if nothing is labelled)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(
            handles,
            labels,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            fontsize="small",
            borderaxespad=0.0,
        )


def shade_on_beam(ax: Axes, veh: VehicleResult, t: FloatArray) -> None:
    """Shade the time span during which any wheel of ``veh`` is on the beam."""
    span = on_beam_interval(veh, t)
    if span is not None:
        ax.axvspan(span[0], span[1], color="0.9", zorder=0, label="on bridge")


def vehicle_rows(
    res: SimulationResult, ncols: int = 1
) -> tuple[Figure, list[list[Axes]]]:
    """A figure with one row of axes per vehicle, shared time axis."""
    n = max(len(res.vehicles), 1)
    fig = new_figure(1 + ROW_IN * n)
    grid = fig.subplots(n, ncols, sharex=True, squeeze=False)
    axes = [[grid[i][j] for j in range(ncols)] for i in range(n)]
    for row in axes:
        for ax in row:
            ax.grid(True, alpha=0.3)
            ax.set_xlim(float(res.t[0]), float(res.t[-1]))
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    if not res.vehicles:
        for ax in axes[0]:
            no_data(ax, "no vehicles in this result")
    return fig, axes


def wheel_paths(ax: Axes, res: SimulationResult) -> list[Line2D]:
    """Draw every wheel's x(t) while on the beam; one legend handle per vehicle."""
    colors = vehicle_colors(len(res.vehicles))
    halo = [patheffects.Stroke(linewidth=2.2, foreground="white", alpha=0.6), patheffects.Normal()]
    handles: list[Line2D] = []
    for i, (veh, color) in enumerate(zip(res.vehicles, colors)):
        xw = np.where(veh.wheel_on_beam, veh.wheel_x, np.nan)
        for j in range(n_wheels(veh)):
            td, xd = envelope(res.t, xw[:, j])
            ax.plot(xd, td, color=color, lw=1.1, path_effects=halo)
        handles.append(Line2D([], [], color=color, lw=1.5,
                              label=f"{vehicle_label(i, veh)} wheels"))
    return handles


def field_figure(
    res: SimulationResult,
    field: FloatArray,
    scale: float,
    unit: str,
    title: str,
    limit: float | None = None,
) -> Figure:
    """Colour map of a (n_t, n_nodes) field over x (horizontal) and t (vertical)."""
    fig = new_figure(7)
    ax = fig.subplots()
    t, x, z = subsample_field(res.t, res.beam_x, field)
    z = z * scale
    lim = limit * scale if limit is not None else float(np.nanmax(np.abs(z), initial=0.0))
    lim = lim if lim > 0 else 1.0
    mesh = ax.pcolormesh(
        x, t, z, shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim, rasterized=True
    )
    fig.colorbar(mesh, ax=ax, label=unit)
    handles = wheel_paths(ax, res)
    for xs in res.beam_supports_x:
        ax.axvline(float(xs), color="k", lw=0.8, ls=":")
    interior = (res.beam_supports_x > res.beam_x[0]) & (res.beam_supports_x < res.beam_x[-1])
    if np.any(interior):
        handles.append(Line2D([], [], color="k", lw=0.8, ls=":", label="supports"))
    ax.set_xlim(float(res.beam_x[0]), float(res.beam_x[-1]))
    ax.set_ylim(float(res.t[0]), float(res.t[-1]))
    ax.set_xlabel("position along the beam x [m]")
    ax.set_ylabel("time t [s]")
    ax.set_title(title)
    if handles:
        fig.legend(
            handles=handles,
            loc="outside lower center",
            ncols=min(len(handles), 4),
            fontsize="small",
        )
    return fig
