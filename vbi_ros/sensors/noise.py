"""Sensor noise: white noise, bias with random walk, and quantisation, seeded.

Discrete forms (Kalibr/RotorS convention) for a sample period Δt = 1/rate:
white-noise standard deviation σ_w = noise_density/√Δt, bias b_{k+1} = b_k + σ_b·√Δt·n_k with
σ_b = ``bias_random_walk`` (both per channel, n_k standard normal), then the reading is rounded
to a multiple of ``resolution`` (0 = no quantisation). The same seed gives the same noise.

The readings do not depend on how the samples are batched (one call for a whole record or one
per publication give the same bits): the white noise and the bias steps come from two
generators of their own (white: ``default_rng(seed)``, walk: the first child of
``SeedSequence(seed)``), and the walk is accumulated sample after sample from its last value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.errors import ScenarioError, field_error

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class NoiseSpec:
    """Noise parameters in the units of the signal: ``noise_density`` [unit/√Hz],
    ``bias`` [unit], ``bias_random_walk`` [unit/s/√Hz... i.e. unit·s^-0.5], ``resolution`` [unit]."""

    noise_density: float = 0.0
    bias: float = 0.0
    bias_random_walk: float = 0.0
    resolution: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("noise_density", "bias_random_walk", "resolution"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise field_error(ScenarioError, name, value, "must be finite and >= 0")
        if not math.isfinite(self.bias):
            raise field_error(ScenarioError, "bias", self.bias, "must be finite")

    @property
    def is_clean(self) -> bool:
        return self.noise_density == 0 and self.bias == 0 and self.bias_random_walk == 0 and self.resolution == 0


class NoiseModel:
    """Streaming noise for ``n_channels`` channels sampled at ``rate`` [Hz]."""

    def __init__(self, spec: NoiseSpec, rate: float, n_channels: int) -> None:
        self.spec = spec
        self.dt = 1.0 / rate
        self._rng = np.random.default_rng(spec.seed)
        self._walk_rng = (np.random.default_rng(np.random.SeedSequence(spec.seed).spawn(1)[0])
                          if spec.bias_random_walk > 0 else None)
        self._bias = np.full(n_channels, spec.bias, dtype=np.float64)

    def apply(self, values: FloatArray) -> FloatArray:
        """Return the noisy readings of clean samples ``values`` (m, channels)."""
        spec = self.spec
        if spec.is_clean:
            return values
        out = np.array(values, dtype=np.float64, copy=True)
        m = out.shape[0]
        if self._walk_rng is not None:
            # b_k = b_{k-1} + step_k, summed in sample order from the last bias (a cumulative
            # sum over [b_last, steps...]), so the walk is the same whatever the batching.
            steps = np.empty((m + 1, out.shape[1]))
            steps[0] = self._bias
            steps[1:] = self._walk_rng.standard_normal(out.shape)
            steps[1:] *= spec.bias_random_walk * math.sqrt(self.dt)
            walk = np.cumsum(steps, axis=0)
            out += walk[1:]
            self._bias = walk[-1].copy()
        else:
            out += self._bias[None, :]
        if spec.noise_density > 0:
            out += self._rng.standard_normal(out.shape) * spec.noise_density / math.sqrt(self.dt)
        if spec.resolution > 0:
            out = np.round(out / spec.resolution) * spec.resolution
        return out
