"""The beam's figures of ``vbi-ros plot``: frequencies, mode shapes, x-t fields, mid-span.

One function per figure (VBI-2D flag in its docstring), each taking a
:class:`~vbi_ros.core.simulate.SimulationResult` and returning a matplotlib Figure on an
Agg canvas (:func:`vbi_ros.plots.draw.new_figure`); nothing is solved here, every value
comes from the result file.

Displayed units: position m, time s, frequency Hz, displacement mm (positive upward),
bending moment kN·m (sagging positive), shear kN (= EI·w'''), mode shapes normalised to
unit peak. The dynamic and quasi-static twins of a field share one colour scale, so they
compare by eye.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from vbi_ros.core.simulate import FloatArray, SimulationResult
from vbi_ros.plots.draw import (
    KN,
    MM,
    field_figure,
    legend_right,
    new_figure,
    no_data,
    series,
    vehicle_colors,
    vehicle_rows,
    wheel_colors,
)
from vbi_ros.plots.reduce import deflection_at, midspan_node, n_wheels, on_beam_interval, vehicle_label

DEFAULT_MODES = 4
"""Mode shapes drawn by default."""


def beam_frequencies(res: SimulationResult) -> Figure:
    """P1: beam natural frequencies against mode number."""
    fig = new_figure(5)
    ax = fig.subplots()
    f = res.beam_frequencies_hz
    if f.size == 0:
        no_data(ax, "no beam modes in this result")
        ax.set_title("Beam natural frequencies")
        return fig
    k = np.arange(1, f.size + 1)
    ax.vlines(k, 0, f, color="C0", lw=1.0)
    ax.plot(k, f, "o", color="C0", label=f"beam modes ({f.size})")
    if f.size <= 15:
        for ki, fi in zip(k, f):
            ax.annotate(f"{fi:.3g}", (float(ki), float(fi)), textcoords="offset points",
                        xytext=(0, 6), ha="center", fontsize="small")
    if f[0] > 0 and f[-1] / f[0] > 30:
        ax.set_yscale("log")
    else:
        ax.set_ylim(0, float(f.max()) * 1.15)
    ax.set_xlabel("mode number [-]")
    ax.set_ylabel("natural frequency f [Hz]")
    ax.set_title(f"Beam natural frequencies (f1 = {f[0]:.3g} Hz)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return fig


def beam_mode_shapes(res: SimulationResult, n_modes: int = DEFAULT_MODES) -> Figure:
    """P2: the first ``n_modes`` beam mode shapes, each scaled to unit peak."""
    n = min(n_modes, res.beam_mode_shapes.shape[0])
    fig = new_figure(max(3, math.ceil(1 + 1.5 * n)))
    if n <= 0:
        ax = fig.subplots()
        no_data(ax, "no beam modes in this result")
        ax.set_title("Beam mode shapes")
        return fig
    grid = fig.subplots(n, 1, sharex=True, squeeze=False)
    x = res.beam_x
    for i in range(n):
        ax = grid[i][0]
        phi = res.beam_mode_shapes[i]
        peak = phi[int(np.argmax(np.abs(phi)))]
        shape = phi / peak if peak != 0 else phi
        ax.plot(x, shape, color="C0", marker="." if x.size <= 60 else None,
                label=f"mode {i + 1}")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.plot(res.beam_supports_x, np.zeros_like(res.beam_supports_x), "^", color="k",
                ms=8, clip_on=False, zorder=3, label="supports")
        ax.set_ylim(-1.25, 1.25)
        ax.set_ylabel("φ / max|φ| [-]")
        ax.set_title(f"Mode {i + 1}: f = {res.beam_frequencies_hz[i]:.4g} Hz",
                     fontsize="medium")
        ax.grid(True, alpha=0.3)
        legend_right(ax)
    grid[-1][0].set_xlabel("position along the beam x [m]")
    grid[-1][0].set_xlim(float(x[0]), float(x[-1]))
    fig.suptitle(f"Beam mode shapes (first {n}, normalised to unit peak)")
    return fig


def beam_displacement_contour(res: SimulationResult) -> Figure:
    """P5: beam displacement over x and t, wheel paths superimposed."""
    return field_figure(res, res.beam_disp, MM, "displacement w [mm] (up +)",
                        "Beam displacement (dynamic) with wheel paths")


def static_displacement_contour(res: SimulationResult) -> Figure:
    """P11: quasi-static beam displacement over x and t, same colour scale as P5."""
    lim = float(max(np.abs(res.beam_disp).max(), np.abs(res.beam_disp_static).max()))
    return field_figure(res, res.beam_disp_static, MM, "displacement w [mm] (up +)",
                        "Beam displacement (quasi-static) with wheel paths", lim)


def beam_deflection_under_wheels(res: SimulationResult) -> Figure:
    """P6: beam displacement at each wheel while it is on the beam, per vehicle."""
    fig, axes = vehicle_rows(res)
    for i, (veh, (ax,)) in enumerate(zip(res.vehicles, axes)):
        colors = wheel_colors(n_wheels(veh))
        w = deflection_at(res, veh.wheel_x)
        w = np.where(veh.wheel_on_beam, w, np.nan)
        for j in range(n_wheels(veh)):
            series(ax, res.t, w[:, j] * MM, color=colors[j], lw=1.0, label=f"axle {j + 1}")
        ax.set_ylabel("w under wheel [mm]")
        ax.set_title(f"{vehicle_label(i, veh)}: beam deflection under the wheels", fontsize="medium")
        legend_right(ax)
    fig.suptitle("Beam deflection under each vehicle's wheels (up +)")
    return fig


def _bm_limit(res: SimulationResult) -> float:
    return float(max(np.abs(res.beam_bm).max(), np.abs(res.beam_bm_static).max()))


def bending_moment_contour(res: SimulationResult) -> Figure:
    """P16: bending moment over x and t (shared colour scale with P17)."""
    return field_figure(res, res.beam_bm, KN, "bending moment M [kN·m] (sagging +)",
                        "Beam bending moment (dynamic) with wheel paths", _bm_limit(res))


def static_bending_moment_contour(res: SimulationResult) -> Figure:
    """P17: quasi-static bending moment over x and t (shared colour scale with P16)."""
    return field_figure(res, res.beam_bm_static, KN,
                        "bending moment M [kN·m] (sagging +)",
                        "Beam bending moment (quasi-static) with wheel paths",
                        _bm_limit(res))


def shear_contour(res: SimulationResult) -> Figure:
    """P18: shear force over x and t."""
    return field_figure(res, res.beam_shear, KN, "shear force V [kN] (= EI·w''')",
                        "Beam shear force (dynamic) with wheel paths")


def _midspan_figure(
    res: SimulationResult,
    dynamic: FloatArray,
    static: FloatArray,
    scale: float,
    ylabel: str,
    what: str,
) -> Figure:
    node = midspan_node(res)
    xn = float(res.beam_x[node])
    fig = new_figure(5)
    ax = fig.subplots()
    for i, (veh, color) in enumerate(zip(res.vehicles, vehicle_colors(len(res.vehicles)))):
        span = on_beam_interval(veh, res.t)
        if span is not None:
            ax.axvspan(span[0], span[1], color=color, alpha=0.08, zorder=0,
                       label=f"{vehicle_label(i, veh)} on bridge")
    series(ax, res.t, dynamic[:, node] * scale, color="C3", lw=1.2, label="dynamic")
    series(ax, res.t, static[:, node] * scale, color="k", lw=1.0, ls="--",
           label="quasi-static")
    peak_s = float(np.abs(static[:, node]).max())
    if peak_s > 0:
        ratio = float(np.abs(dynamic[:, node]).max()) / peak_s
        ax.plot([], [], " ", label=f"max|dyn| / max|static| = {ratio:.3f}")
    ax.set_xlim(float(res.t[0]), float(res.t[-1]))
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"Mid-span {what} at node {node} (x = {xn:.4g} m)")
    ax.grid(True, alpha=0.3)
    legend_right(ax)
    return fig


def midspan_displacement(res: SimulationResult) -> Figure:
    """P20 twin: mid-span displacement, dynamic against quasi-static."""
    return _midspan_figure(res, res.beam_disp, res.beam_disp_static, MM,
                           "displacement w [mm] (up +)", "displacement")


def midspan_bending_moment(res: SimulationResult) -> Figure:
    """P20: mid-span bending moment, dynamic against quasi-static."""
    return _midspan_figure(res, res.beam_bm, res.beam_bm_static, KN,
                           "bending moment M [kN·m] (sagging +)", "bending moment")
