"""Streaming resampling of solver-rate signals to a sensor's own sample rate.

Samples are taken at t_s = s / rate (s = 0, 1, 2, …) in sim time, independent of the solver
step dt, and linearly interpolated between solver instants. When the sensor rate is below the
solver rate an anti-aliasing filter runs on the solver-rate stream first: a linear-phase FIR
low-pass (Hamming window, pass band up to 40 % of the sensor rate, stop band from its Nyquist
frequency, ~50 dB). Its constant group delay D = (taps − 1)/2·dt is compensated in the time
stamps, so a sample stamped t really describes the signal at t (no phase lag between channels
of different rates); the price is latency: samples up to t are available once the solver has
reached t + D. At or above the solver rate there is no filter and samples on solver instants
are exact (a sample within 1e-6 of a sample period of a solver instant takes its value).

Output is identical, bit for bit, whatever the batching of the input: one whole record (the
sweep) or one batch per publication (the live node) give the same samples.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from vbi_ros.errors import ScenarioError, field_error

FloatArray = NDArray[np.float64]

PASS_FRACTION = 0.4
"""Upper pass-band edge as a fraction of the sensor rate (the stop band starts at 0.5)."""


@functools.lru_cache(maxsize=64)
def antialias_taps(rate: float, dt: float) -> FloatArray | None:
    """FIR taps (numtaps,) for resampling from 1/dt to ``rate`` Hz, or None when no filter is
    needed. Cached per (rate, dt) (a sweep builds the same resamplers for every run): the
    array is read-only."""
    fs = 1.0 / dt
    if rate >= fs * (1 - 1e-9):
        return None
    transition = (0.5 - PASS_FRACTION) * rate
    numtaps = int(math.ceil(3.3 * fs / transition)) | 1
    cutoff = 0.5 * (PASS_FRACTION + 0.5) * rate  # centre of the transition band
    taps = lowpass_taps(numtaps, cutoff, fs)
    taps.flags.writeable = False
    return taps


def lowpass_taps(numtaps: int, cutoff: float, fs: float) -> FloatArray:
    """Windowed-sinc linear-phase low-pass FIR (Hamming window, unit gain at 0 Hz): the
    design of scipy.signal.firwin(numtaps, cutoff, fs=fs, window="hamming"), in numpy
    (scipy.signal costs a node about 0.4 s of start-up). ``cutoff`` [Hz] is the -6 dB point."""
    band = 2.0 * cutoff / fs  # cutoff as a fraction of the Nyquist frequency
    m = np.arange(numtaps) - 0.5 * (numtaps - 1)
    taps = band * np.sinc(band * m) * np.hamming(numtaps)
    return np.asarray(taps / taps.sum(), dtype=np.float64)


class StreamResampler:
    """Resample an (n, channels) stream with solver step ``dt`` to ``rate`` [Hz]."""

    def __init__(self, rate: float, dt: float, n_channels: int, field: str = "rate",
                 antialias: bool = True, start: float = 0.0) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise field_error(ScenarioError, field, rate, "must be a sample rate > 0 Hz")
        self.rate = float(rate)
        self.dt = float(dt)
        self.n_channels = int(n_channels)
        # Ground truth is sampled, never filtered: antialias=False.
        self._taps = antialias_taps(rate, dt) if antialias else None
        self._history: FloatArray | None = None  # last (taps - 1) inputs, (channels, taps - 1)
        self._last_t: float | None = None
        self._last_v: FloatArray | None = None
        # Index s of the next output sample: the first at or after ``start`` [s] (a vehicle's
        # sensors start when it joins, not a filter delay before).
        self._next = max(0, math.ceil(start * self.rate - 1e-6))

    @property
    def delay(self) -> float:
        """Group delay [s] of the anti-aliasing filter (0 without one)."""
        return 0.0 if self._taps is None else (self._taps.size - 1) / 2 * self.dt

    def _filter(self, values: FloatArray) -> FloatArray:
        """Causal FIR over the stream: out[k] = Σ_j taps[j]·in[k − j], channel by channel
        (``np.convolve`` on contiguous rows: about 2.5× a sliding-window product here)."""
        if self._taps is None or values.shape[0] == 0:
            return values
        n_hist = self._taps.size - 1
        if self._history is None:
            # Steady state at the first value: no start-up transient.
            self._history = np.repeat(values[:1].T, n_hist, axis=1)
        joined = np.concatenate((self._history, values.T), axis=1)  # (channels, n_hist + n)
        out = np.empty_like(values)
        for c in range(self.n_channels):
            out[:, c] = np.convolve(joined[c], self._taps, mode="valid")
        self._history = joined[:, -n_hist:]
        return out

    def push(self, t: FloatArray, values: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Feed solver samples ``t`` (n,) [s], ``values`` (n, channels); return the sensor
        samples (m,), (m, channels) that the data received so far determine."""
        t = np.asarray(t, dtype=np.float64)
        if t.size == 0:
            return np.zeros(0), np.zeros((0, self.n_channels))
        if self.delay:
            t = t - self.delay
        v = self._filter(np.asarray(values, dtype=np.float64).reshape(t.size, self.n_channels))
        if self._last_t is not None:
            t = np.concatenate(([self._last_t], t))
            v = np.concatenate((self._last_v, v))  # type: ignore[arg-type]
        last = math.floor(t[-1] * self.rate + 1e-6)
        first = max(self._next, math.ceil((t[0] - 1e-9) * self.rate - 1e-6))
        index = np.arange(first, last + 1, dtype=np.float64)  # sample numbers s
        ts = index / self.rate
        keep = ts >= t[0] - 1e-9
        ts, index = ts[keep], index[keep]
        if t.size == 1:
            out = np.repeat(v[:1], ts.size, axis=0)
        else:
            # Sample s goes with the first solver instant k whose s_k + 1e-6 >= s (s_k = t_k·rate,
            # the emission rule above: instant k is the one whose arrival releases sample s).
            # Within 1e-6 of a sample period of it, s takes its value: the batch may end at k,
            # so the value must not depend on k + 1. Otherwise s lies strictly between k - 1
            # and k, both in this batch (the previous batch's last instant is prepended), and
            # every channel is interpolated linearly at once.
            right = np.searchsorted(t * self.rate + 1e-6, index, side="left")
            np.minimum(right, t.size - 1, out=right)
            left = np.maximum(right - 1, 0)
            tl = t[left]
            span = t[right] - tl
            w = (ts - tl) / np.where(span > 0, span, 1.0)
            np.minimum(np.maximum(w, 0.0, out=w), 1.0, out=w)
            vl = v[left]
            out = vl + (v[right] - vl) * w[:, None]
            on = (t[right] * self.rate - 1e-6 <= index) | (right == 0)
            if on.any():
                out[on] = v[right[on]]
        self._next = max(self._next, last + 1)
        self._last_t = float(t[-1])
        self._last_v = v[-1:].copy()
        return ts, out
