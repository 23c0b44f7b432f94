"""The vehicles' figures of ``vbi-ros plot``: positions, road profile, forces, DOF responses.

One function per figure (VBI-2D flag in its docstring), each taking a
:class:`~vbi_ros.core.simulate.SimulationResult` (the per-vehicle ones also the 0-based
vehicle index) and returning a matplotlib Figure on an Agg canvas
(:func:`vbi_ros.plots.draw.new_figure`); nothing is solved here, every value comes from
the result file. The time a vehicle spends on the bridge is shaded.

Displayed units: time s, position m, profile mm, contact force kN (pressing positive),
translational DOFs mm, mm/s and m/s², rotational DOFs mrad, mrad/s and rad/s², PSD
(m/s²)²/Hz or (rad/s²)²/Hz, frequency Hz. DOF responses are measured from static
equilibrium; a DOF is a rotation if its name says so (:func:`~vbi_ros.plots.reduce.is_rotational_dof`).
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from vbi_ros.core.simulate import SimulationResult, VehicleResult
from vbi_ros.plots.draw import (
    KN,
    MM,
    WIDTH_IN,
    legend_right,
    new_figure,
    no_data,
    series,
    shade_on_beam,
    vehicle_colors,
    vehicle_rows,
    wheel_colors,
)
from vbi_ros.plots.reduce import n_wheels, rotational_dofs, spectrum, translational_dofs, vehicle_label


def vehicle_positions(res: SimulationResult) -> Figure:
    """P3: every wheel's position over time, the bridge extent shaded."""
    fig = new_figure(6)
    ax = fig.subplots()
    ax.axhspan(float(res.beam_x[0]), float(res.beam_x[-1]), color="0.88", zorder=0,
               label=f"bridge (L = {res.beam_length:.4g} m)")
    for xs in res.beam_supports_x:
        ax.axhline(float(xs), color="k", lw=0.6, ls=":")
    for i, (veh, color) in enumerate(zip(res.vehicles, vehicle_colors(len(res.vehicles)))):
        for j in range(n_wheels(veh)):
            series(ax, res.t, veh.wheel_x[:, j], color=color, lw=1.6 if j == 0 else 0.8,
                   label=f"{vehicle_label(i, veh)} ({n_wheels(veh)} wheels)" if j == 0 else None)
    title = "Vehicle wheel positions (front wheel thick)"
    if not res.vehicles:
        ax.text(0.5, 0.5, "no vehicles in this result", ha="center",
                transform=ax.transAxes)
    else:
        # keep the bridge readable: show at most one span length (>= 10 m) beyond it
        lo_b, hi_b = float(res.beam_x[0]), float(res.beam_x[-1])
        pad = max(hi_b - lo_b, 10.0)
        lo_d = min(float(np.nanmin(v.wheel_x)) for v in res.vehicles)
        hi_d = max(float(np.nanmax(v.wheel_x)) for v in res.vehicles)
        lo, hi = max(min(lo_d, lo_b), lo_b - pad), min(max(hi_d, hi_b), hi_b + pad)
        margin = 0.03 * (hi - lo)
        ax.set_ylim(lo - margin, hi + margin)
        if lo_d < lo or hi_d > hi:
            title += f"; view limited to {pad:.4g} m around the bridge"
    ax.set_xlim(float(res.t[0]), float(res.t[-1]))
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("wheel position x [m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    legend_right(ax)
    return fig


def road_profile(res: SimulationResult) -> Figure:
    """P4: road profile height under each wheel and its rate of change, per vehicle."""
    fig, axes = vehicle_rows(res, ncols=2)
    for i, (veh, (ax_r, ax_d)) in enumerate(zip(res.vehicles, axes)):
        colors = wheel_colors(n_wheels(veh))
        rate = np.gradient(veh.wheel_profile, res.t, axis=0)
        for j in range(n_wheels(veh)):
            series(ax_r, res.t, veh.wheel_profile[:, j] * MM, color=colors[j], lw=0.9,
                   label=f"axle {j + 1}")
            series(ax_d, res.t, rate[:, j] * MM, color=colors[j], lw=0.9,
                   label=f"axle {j + 1}")
        ax_r.set_ylabel("profile r [mm]")
        ax_d.set_ylabel("dr/dt [mm/s]")
        ax_r.set_title(f"{vehicle_label(i, veh)}: profile", fontsize="medium", loc="left")
        ax_d.set_title("rate of change dr/dt", fontsize="medium", loc="left")
        legend_right(ax_d)
    fig.suptitle("Road profile under each wheel (without beam deflection)")
    return fig


def contact_forces(res: SimulationResult) -> Figure:
    """P13: tyre-road contact force of every wheel, static loads dashed."""
    fig, axes = vehicle_rows(res)
    for i, (veh, (ax,)) in enumerate(zip(res.vehicles, axes)):
        colors = wheel_colors(n_wheels(veh))
        shade_on_beam(ax, veh, res.t)
        for j in range(n_wheels(veh)):
            series(ax, res.t, veh.contact_force[:, j] * KN, color=colors[j], lw=1.0,
                   label=f"axle {j + 1}")
            ax.axhline(float(veh.static_wheel_loads[j]) * KN, color=colors[j], lw=0.9,
                       ls="--")
        ax.plot([], [], color="0.3", ls="--", label="static loads")
        ax.set_ylabel("contact force [kN]")
        ax.set_title(f"{vehicle_label(i, veh)}: contact forces", fontsize="medium")
        legend_right(ax)
    fig.suptitle("Wheel contact forces (pressing +), static loads dashed")
    return fig


_GROUP_UNITS = {
    False: ("translational", ("u [mm]", "v [mm/s]", "a [m/s²]"), (MM, MM, 1.0)),
    True: ("rotational", ("θ [mrad]", "θ' [mrad/s]", "θ'' [rad/s²]"), (MM, MM, 1.0)),
}


def _dof_groups(veh: VehicleResult) -> list[tuple[bool, list[int]]]:
    groups = [(False, translational_dofs(veh)), (True, rotational_dofs(veh))]
    return [(rot, idx) for rot, idx in groups if idx]


def vehicle_responses(res: SimulationResult, vehicle: int) -> Figure:
    """P23: displacement, velocity and acceleration of every DOF of one vehicle.

    Translational DOFs (m) and rotational DOFs (rad) are drawn in separate columns.
    """
    veh = res.vehicles[vehicle]
    groups = _dof_groups(veh)
    ncols = max(len(groups), 1)
    fig = new_figure(8, WIDTH_IN if ncols == 1 else 2 * WIDTH_IN - 4)
    grid = fig.subplots(3, ncols, sharex=True, squeeze=False)
    if not groups:
        no_data(grid[0][0], "vehicle has no DOFs")
    for col, (rot, idx) in enumerate(groups):
        kind, labels, scales = _GROUP_UNITS[rot]
        colors = matplotlib.colormaps["tab10"]
        for row, (arr, label, scale) in enumerate(
            zip((veh.u, veh.v, veh.a), labels, scales)
        ):
            ax = grid[row][col]
            shade_on_beam(ax, veh, res.t)
            for k, j in enumerate(idx):
                series(ax, res.t, arr[:, j] * scale, color=colors(k % 10), lw=0.9,
                       label=veh.dof_names[j])
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            ax.set_xlim(float(res.t[0]), float(res.t[-1]))
        grid[0][col].set_title(f"{kind} DOFs", fontsize="medium")
        grid[-1][col].set_xlabel("time t [s]")
        legend_right(grid[0][col])
    fig.suptitle(f"{vehicle_label(vehicle, veh)}: DOF responses (from static equilibrium)")
    return fig


def vehicle_accelerations(res: SimulationResult, vehicle: int) -> Figure:
    """P27 + P26: acceleration time histories of one vehicle and their PSDs.

    The PSD is :func:`spectrum` (Hann periodogram of the whole record); the vehicle's
    rigid-road natural frequencies are marked with dotted lines.
    """
    veh = res.vehicles[vehicle]
    groups = _dof_groups(veh)
    nrows = max(len(groups), 1)
    fig = new_figure(1 + 3 * nrows)
    grid = fig.subplots(nrows, 2, squeeze=False)
    if not groups:
        no_data(grid[0][0], "vehicle has no DOFs")
    nyquist = 0.5 / res.dt
    f_top = max(20.0, 1.5 * float(np.max(veh.frequencies_hz, initial=0.0)))
    if res.beam_frequencies_hz.size:
        f_top = max(f_top, 1.5 * float(res.beam_frequencies_hz[0]))
    f_top = min(f_top, nyquist)
    colors = matplotlib.colormaps["tab10"]
    for row, (rot, idx) in enumerate(groups):
        unit = "rad/s²" if rot else "m/s²"
        ax_t, ax_f = grid[row]
        shade_on_beam(ax_t, veh, res.t)
        any_positive = False
        for k, j in enumerate(idx):
            color = colors(k % 10)
            series(ax_t, res.t, veh.a[:, j], color=color, lw=0.8, label=veh.dof_names[j])
            f, p = spectrum(veh.a[:, j], res.dt)
            keep = f <= f_top
            ax_f.plot(f[keep], p[keep], color=color, lw=1.0, label=veh.dof_names[j])
            any_positive = any_positive or bool(np.any(p[keep] > 0))
        if any_positive:
            ax_f.set_yscale("log")
        for i, fn in enumerate(veh.frequencies_hz):
            if 0 < fn <= f_top:
                ax_f.axvline(float(fn), color="0.4", lw=0.7, ls=":",
                             label="natural frequencies" if i == 0 else None)
        ax_t.set_xlim(float(res.t[0]), float(res.t[-1]))
        ax_f.set_xlim(0.0, f_top)
        ax_t.set_xlabel("time t [s]")
        ax_f.set_xlabel("frequency f [Hz]")
        ax_t.set_ylabel(f"acceleration [{unit}]")
        ax_f.set_ylabel(f"PSD [({unit})²/Hz]")
        kind = "rotational" if rot else "translational"
        ax_t.set_title(f"{kind} accelerations", fontsize="medium")
        ax_f.set_title(f"{kind} acceleration PSD (Δf = {1 / (res.t.shape[0] * res.dt):.3g} Hz)",
                       fontsize="medium")
        for ax in (ax_t, ax_f):
            ax.grid(True, alpha=0.3)
        legend_right(ax_f)
    fig.suptitle(f"{vehicle_label(vehicle, veh)}: accelerations and their power spectral densities")
    return fig
