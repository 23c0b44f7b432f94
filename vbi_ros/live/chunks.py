"""Cut a stream of samples into publication windows (no ROS).

The engine may advance in batches longer than a publication (fewer, cheaper calls of the
sensor models), while batched topics carry one message per ``publish_period`` of samples.
:class:`WindowChunker` collects a group's samples and hands out whole windows: window k holds
the samples with k·P <= t < (k+1)·P (P = ``period_ns``; times compared in integer ns), in time
order, once no later sample can fall into it — when a sample of a later window has arrived or
the stream is complete past the window's end (:meth:`complete`) — or when the stream ends
(:meth:`flush`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass
class WindowChunker:
    """Samples of one group cut into windows of ``period_ns`` (see the module docstring)."""

    period_ns: int
    _t: list[FloatArray] = field(default_factory=list)
    _v: list[FloatArray] = field(default_factory=list)
    _window: int | None = None  # window of the samples held

    def __post_init__(self) -> None:
        if self.period_ns <= 0:
            raise ValueError(f"period_ns = {self.period_ns}: must be > 0")

    def _windows(self, t: FloatArray) -> NDArray[np.int64]:
        return np.floor_divide(np.rint(t * 1e9).astype(np.int64), self.period_ns)

    def add(self, t: FloatArray, values: FloatArray) -> list[tuple[FloatArray, FloatArray]]:
        """Add samples ``t`` (m,) [s] with ``values`` (m, channels); the windows they complete."""
        out: list[tuple[FloatArray, FloatArray]] = []
        if t.size == 0:
            return out
        win = self._windows(t)
        cuts = np.flatnonzero(np.diff(win)) + 1
        starts = [0, *cuts.tolist()]
        ends = [*cuts.tolist(), t.size]
        for a, b in zip(starts, ends):
            w = int(win[a])
            if self._window is not None and w != self._window:
                out.append(self._take())
            self._window = w
            self._t.append(t[a:b])
            self._v.append(values[a:b])
        return out

    def complete(self, t_complete: float) -> list[tuple[FloatArray, FloatArray]]:
        """The held window if the stream is complete through its end (no sample can join it)."""
        if self._window is None:
            return []
        end_ns = (self._window + 1) * self.period_ns
        if int(round(t_complete * 1e9)) >= end_ns:
            return [self._take()]
        return []

    def flush(self) -> list[tuple[FloatArray, FloatArray]]:
        """The held (partial) window: the stream ends."""
        return [self._take()] if self._window is not None else []

    def _take(self) -> tuple[FloatArray, FloatArray]:
        t = np.concatenate(self._t) if len(self._t) > 1 else self._t[0]
        v = np.concatenate(self._v) if len(self._v) > 1 else self._v[0]
        self._t, self._v, self._window = [], [], None
        return t, v
