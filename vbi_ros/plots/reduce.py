"""Data reduction for the figures of ``vbi-ros plot``: numbers from a result, no drawing.

Everything here reads a :class:`~vbi_ros.core.simulate.SimulationResult` (or plain arrays)
and returns numbers; nothing imports matplotlib, so these helpers can be used and tested
where matplotlib is absent (``tests/test_import_contracts.py`` holds that). numpy, plus
``scipy.signal`` for the spectra.

Units are those of the result file (SI, unprefixed): time s, position m, displacement m
(positive upward), rotation rad, frequency Hz; a PSD is unit²/Hz of its signal. Scaling to
mm, kN etc. is the drawing's business (:mod:`vbi_ros.plots.draw`).

* the vehicles of a result: which DOFs are rotations, wheel counts, legend labels, the
  time on the beam;
* the beam response: Hermite deflection at any position, the mid-span node;
* spectra: periodogram / Welch PSD and its peak;
* decimation for drawing: contour fields (:data:`MAX_CONTOUR_T` x :data:`MAX_CONTOUR_X`
  cells, time blocks keep their largest-magnitude sample) and time series (min/max
  envelope of :data:`MAX_LINE_POINTS` points), so peaks survive.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import scipy.signal

from vbi_ros.core.simulate import FloatArray, SimulationResult, VehicleResult

MAX_CONTOUR_T = 2000
"""Largest number of time rows drawn in a contour."""
MAX_CONTOUR_X = 400
"""Largest number of node columns drawn in a contour."""
MAX_LINE_POINTS = 3000
"""Largest number of points of a drawn time series (min/max envelope beyond)."""

_ROTATION_WORDS = ("pitch", "roll", "rot", "theta", "yaw")


# --------------------------------------------------------------------------------------
# the vehicles of a result
# --------------------------------------------------------------------------------------


def is_rotational_dof(name: str) -> bool:
    """True if a DOF name denotes a rotation (unit rad), judged by its name."""
    lowered = name.lower()
    return any(word in lowered for word in _ROTATION_WORDS)


def rotational_dofs(veh: VehicleResult) -> list[int]:
    """Indices of the rotational DOFs of ``veh`` (unit rad)."""
    return [i for i, n in enumerate(veh.dof_names) if is_rotational_dof(n)]


def translational_dofs(veh: VehicleResult) -> list[int]:
    """Indices of the translational DOFs of ``veh`` (unit m)."""
    return [i for i, n in enumerate(veh.dof_names) if not is_rotational_dof(n)]


def n_wheels(veh: VehicleResult) -> int:
    """Number of wheels (axles) of ``veh``."""
    return int(veh.static_wheel_loads.shape[0])


def vehicle_label(index: int, veh: VehicleResult) -> str:
    """Short legend label of vehicle ``index``, e.g. ``veh0 truck (5-axle)``."""
    text = f"veh{index}"
    if veh.name:
        text += f" {veh.name}"
    if veh.preset and veh.preset != veh.name:
        text += f" ({veh.preset})"
    return text


# --------------------------------------------------------------------------------------
# the beam response, spectra and decimation
# --------------------------------------------------------------------------------------


def spectrum(
    signal: FloatArray,
    dt: float,
    method: Literal["periodogram", "welch"] = "periodogram",
    nperseg: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """One-sided power spectral density of ``signal`` sampled every ``dt`` seconds.

    Returns ``(f [Hz], psd [unit²/Hz])``. The default is a Hann-windowed periodogram of the
    whole record (finest resolution, ``1 / (n dt)``; vehicle crossings are short), like
    VBI-2D's ``spectrum.periodogram``; ``method="welch"`` averages segments of ``nperseg``
    samples (default ``n // 4``) for a smoother but coarser estimate. NaNs count as zero.
    """
    x = np.nan_to_num(np.asarray(signal, dtype=np.float64))
    fs = 1.0 / dt
    if method == "welch":
        seg = nperseg if nperseg is not None else max(8, x.shape[0] // 4)
        f, p = scipy.signal.welch(x, fs=fs, window="hann", nperseg=min(seg, x.shape[0]))
    else:
        f, p = scipy.signal.periodogram(x, fs=fs, window="hann", detrend="constant")
    return np.asarray(f, dtype=np.float64), np.asarray(p, dtype=np.float64)


def peak_frequency(signal: FloatArray, dt: float, f_min: float = 0.0) -> float:
    """Frequency [Hz] of the largest PSD value above ``f_min`` (periodogram)."""
    f, p = spectrum(signal, dt)
    keep = f > f_min
    return float(f[keep][np.argmax(p[keep])])


def deflection_at(res: SimulationResult, xq: FloatArray) -> FloatArray:
    """Beam displacement [m] at positions ``xq`` (n_t, k): cubic Hermite in each element.

    Uses the nodal displacement and rotation, i.e. the Euler-Bernoulli element shape
    functions; positions outside the beam give NaN.
    """
    xq = np.asarray(xq, dtype=np.float64)
    bx = res.beam_x
    inside = (xq >= bx[0]) & (xq <= bx[-1])
    k = np.clip(np.searchsorted(bx, xq, side="right") - 1, 0, bx.shape[0] - 2)
    h = bx[k + 1] - bx[k]
    s = np.where(inside, (xq - bx[k]) / h, 0.0)
    rows = np.arange(res.t.shape[0])[:, None]
    w0, w1 = res.beam_disp[rows, k], res.beam_disp[rows, k + 1]
    r0, r1 = res.beam_rot[rows, k], res.beam_rot[rows, k + 1]
    s2, s3 = s * s, s * s * s
    out = (
        (1 - 3 * s2 + 2 * s3) * w0
        + h * (s - 2 * s2 + s3) * r0
        + (3 * s2 - 2 * s3) * w1
        + h * (s3 - s2) * r1
    )
    return np.where(inside, out, np.nan)


def midspan_x(res: SimulationResult) -> float:
    """Centre [m] of the longest span between consecutive supports (L/2 if unknown)."""
    sup = np.sort(res.beam_supports_x)
    if sup.shape[0] >= 2:
        spans = np.diff(sup)
        i = int(np.argmax(spans))
        return float(0.5 * (sup[i] + sup[i + 1]))
    return 0.5 * res.beam_length


def midspan_node(res: SimulationResult) -> int:
    """Index of the FE node nearest :func:`midspan_x`."""
    return int(np.argmin(np.abs(res.beam_x - midspan_x(res))))


def subsample_field(
    t: FloatArray,
    x: FloatArray,
    z: FloatArray,
    max_t: int = MAX_CONTOUR_T,
    max_x: int = MAX_CONTOUR_X,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reduce a (n_t, n_x) field to at most ``max_t`` x ``max_x`` cells for drawing.

    Time is cut into blocks whose sample of largest magnitude is kept (so peaks are not
    lost); nodes are strided, always keeping both ends.
    """
    n_t, n_x = z.shape
    if n_x > max_x:
        cols = np.unique(np.linspace(0, n_x - 1, max_x).round().astype(int))
        x, z = x[cols], z[:, cols]
    if n_t > max_t:
        block = math.ceil(n_t / max_t)
        n_b = math.ceil(n_t / block)
        pad = n_b * block - n_t
        zp = np.concatenate([z, np.repeat(z[-1:], pad, axis=0)]) if pad else z
        zb = zp.reshape(n_b, block, z.shape[1])
        pick = np.argmax(np.abs(np.nan_to_num(zb)), axis=1)
        z = np.take_along_axis(zb, pick[:, None, :], axis=1)[:, 0, :]
        tp = np.concatenate([t, np.repeat(t[-1:], pad)]) if pad else t
        t = tp.reshape(n_b, block).mean(axis=1)
    return t, x, z


def on_beam_interval(veh: VehicleResult, t: FloatArray) -> tuple[float, float] | None:
    """(first, last) time [s] at which any wheel of ``veh`` is on the beam, or None."""
    any_on = np.any(veh.wheel_on_beam, axis=1)
    if not np.any(any_on):
        return None
    idx = np.flatnonzero(any_on)
    return float(t[idx[0]]), float(t[idx[-1]])


def envelope(
    t: FloatArray, y: FloatArray, max_points: int = MAX_LINE_POINTS
) -> tuple[FloatArray, FloatArray]:
    """Min/max decimation of a time series for drawing: at most ``max_points`` points.

    Each block keeps its smallest and largest sample in time order, so peaks and the
    visual envelope survive; NaN samples (e.g. wheel off the beam) are kept as gaps.
    """
    n = t.shape[0]
    if n <= max_points:
        return t, y
    n_b = max_points // 2
    block = math.ceil(n / n_b)
    n_b = math.ceil(n / block)
    idx = np.minimum(np.arange(n_b * block), n - 1).reshape(n_b, block)
    yb = y[idx]
    nan = np.isnan(yb)
    lo = np.argmin(np.where(nan, np.inf, yb), axis=1)
    hi = np.argmax(np.where(nan, -np.inf, yb), axis=1)
    pick = np.sort(np.stack([lo, hi], axis=1), axis=1) + (np.arange(n_b) * block)[:, None]
    pick = np.minimum(pick.ravel(), n - 1)
    return t[pick], y[pick]
