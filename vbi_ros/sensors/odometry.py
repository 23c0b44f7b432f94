"""A vehicle's own odometry/GNSS stream (no ROS): what a drive-by vehicle knows of where it is.

From the vehicle's ground-truth state (front-axle position x along the road and speed, the
``vehicle_state`` group at 100 Hz), :class:`OdometryStream` keeps the samples on the grid
k/``rate`` and adds Gaussian white noise of standard deviation ``position_noise`` [m] and
``speed_noise`` [m/s] (catalogue ``vehicles.odometry``; noise only when noise is on), seeded by
(seed, vehicle name, sample index), so the stream does not depend on batching. Group
``vehicles/<name>/odometry``, channels ``x``, ``speed``; as a bag topic one
``nav_msgs/Odometry`` per sample (``pose.pose.position.x``, ``twist.twist.linear.x``).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
CHANNELS = ("x", "speed")


@dataclass
class OdometryStream:
    """Odometry samples of every vehicle from its ground-truth state samples."""

    rate: float
    position_noise: float = 0.0
    speed_noise: float = 0.0
    seed: int = 0

    @classmethod
    def of(cls, catalogue: object, noise: bool, seed: int) -> OdometryStream:
        spec = getattr(getattr(catalogue, "vehicles"), "odometry")
        return cls(float(spec.rate), float(spec.position_noise) if noise else 0.0,
                   float(spec.speed_noise) if noise else 0.0, int(seed))

    def push(self, name: str, t: FloatArray, x: FloatArray, speed: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Samples (times (m,), values (m, 2)) among the state samples ``t`` on the rate grid."""
        tt = np.asarray(t, dtype=np.float64)
        k = np.rint(tt * self.rate)
        on = np.abs(tt * self.rate - k) < 1e-6
        ks = k[on].astype(np.int64)
        values = np.column_stack([np.asarray(x, dtype=np.float64)[on], np.asarray(speed, dtype=np.float64)[on]])
        if self.position_noise > 0 or self.speed_noise > 0:
            base = [int(self.seed) % 2**32, zlib.crc32(name.encode()), 0x0D0]
            for row, kk in enumerate(ks.tolist()):
                rng = np.random.default_rng([*base, int(kk) % 2**32])
                values[row] += rng.normal(0.0, 1.0, 2) * (self.position_noise, self.speed_noise)
        return ks / self.rate, values


__all__ = ["CHANNELS", "OdometryStream"]
