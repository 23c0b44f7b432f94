"""The mapping between wall time and bag time during playback (rate, pause, resume).

``bag = anchor_bag + (wall - anchor_wall) * rate`` while playing; pausing freezes bag time and
resuming re-anchors, so paused wall time is simply skipped. Pure Python, testable offline.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from vbi_ros.simtime import to_ns


class PlaybackClock:
    """Thread-safe playback time base."""

    def __init__(self, rate: float, now: Callable[[], float] = time.monotonic) -> None:
        if rate <= 0:
            raise ValueError(f"rate = {rate}: must be > 0")
        self.rate = rate
        self._now = now
        self._lock = threading.Lock()
        self._anchor_wall = now()
        self._anchor_bag = 0
        self._paused = False

    def reset(self, bag_ns: int, wall: float | None = None) -> None:
        """Bag time ``bag_ns`` happens at wall time ``wall`` (default: now)."""
        with self._lock:
            self._anchor_wall = self._now() if wall is None else wall
            self._anchor_bag = bag_ns

    def _bag_at(self, wall: float) -> int:
        if self._paused:
            return self._anchor_bag
        return self._anchor_bag + to_ns((wall - self._anchor_wall) * self.rate)

    def bag_now(self) -> int:
        """Current bag time (ns); never before the anchor."""
        with self._lock:
            wall = self._now()
            if wall < self._anchor_wall:
                return self._anchor_bag
            return self._bag_at(wall)

    def wall_until(self, bag_ns: int) -> float:
        """Seconds of wall time until ``bag_ns`` is reached (inf while paused)."""
        with self._lock:
            if self._paused:
                return float("inf")
            target = self._anchor_wall + (bag_ns - self._anchor_bag) / (self.rate * 1e9)
            return target - self._now()

    @property
    def paused(self) -> bool:
        """Whether bag time is frozen."""
        return self._paused

    def pause(self) -> None:
        """Freeze bag time."""
        with self._lock:
            if not self._paused:
                wall = max(self._now(), self._anchor_wall)
                self._anchor_bag = self._bag_at(wall)
                self._anchor_wall = wall
                self._paused = True

    def resume(self) -> None:
        """Continue from the frozen bag time."""
        with self._lock:
            if self._paused:
                self._paused = False
                self._anchor_wall = max(self._now(), self._anchor_wall)

    def toggle(self) -> bool:
        """Pause if playing, resume if paused; returns the new paused state."""
        if self._paused:
            self.resume()
        else:
            self.pause()
        return self._paused
