"""Standard bridge property tables (Li 2006 thesis, as in VBI-2D B51).

Each table gives the mass per unit length rho [kg/m] and the second moment of area I [m⁴]
of a concrete beam bridge at a set of span lengths L [m]; E is 3.5e10 Pa for all of them.
Values between the tabulated spans come from monotone piecewise-cubic (pchip)
interpolation; spans outside a table's range are an error.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbi_ros.errors import ScenarioError, field_error

TABLE_YOUNGS_MODULUS = 3.5e10
"""E [Pa] of every table bridge."""


class BridgeTable(enum.Enum):
    """The three Li (2006) bridge types: ``T`` 9–21 m, ``Y`` 17–31 m, ``SY`` 33–43 m."""

    T = "T"
    Y = "Y"
    SY = "SY"


# (span L [m], rho [kg/m], I [m^4])
_ROWS: dict[BridgeTable, tuple[tuple[float, float, float], ...]] = {
    BridgeTable.T: ((9, 16875, 0.1139), (11, 20625, 0.2080), (13, 24375, 0.3433),
                    (15, 28125, 0.5273), (17, 31875, 0.7677), (19, 35625, 1.0717),
                    (21, 39375, 1.4470)),
    BridgeTable.Y: ((17, 15002, 0.4911), (19, 15741, 0.6660), (21, 16530, 0.8722),
                    (23, 17419, 1.1133), (25, 18358, 1.3901), (27, 19372, 1.7055),
                    (29, 20486, 2.0634), (31, 21650, 2.4651)),
    BridgeTable.SY: ((33, 20952, 2.9327), (35, 21752, 3.4162), (37, 22552, 3.9425),
                     (39, 23352, 4.5132), (41, 24152, 5.1305), (43, 24952, 5.7957)),
}


@dataclass(frozen=True)
class TableProperties:
    """Beam properties of a table bridge: E [Pa], I [m⁴], mass per length [kg/m]."""

    youngs_modulus: float
    second_moment_of_area: float
    mass_per_length: float


def span_range(table: BridgeTable) -> tuple[float, float]:
    """Shortest and longest tabulated span [m] of ``table``."""
    rows = _ROWS[table]
    return float(rows[0][0]), float(rows[-1][0])


def table_properties(table: BridgeTable, length: float, field: str = "bridge.length") -> TableProperties:
    """Properties of a ``table`` bridge of span ``length`` [m]; raise :class:`ScenarioError`
    (naming ``field``) outside the table's span range."""
    lo, hi = span_range(table)
    if not lo - 1e-9 <= length <= hi + 1e-9:
        raise field_error(ScenarioError, field, length,
                          f"outside the span range of bridge table '{table.value}' "
                          f"({lo:g}..{hi:g} m; tables: T 9..21 m, Y 17..31 m, SY 33..43 m)")
    data = np.array(_ROWS[table], dtype=np.float64)
    span = float(np.clip(length, lo, hi))
    rho = pchip(data[:, 0], data[:, 1], span)
    inertia = pchip(data[:, 0], data[:, 2], span)
    return TableProperties(TABLE_YOUNGS_MODULUS, inertia, rho)


def _pchip_slopes(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Node derivatives of the monotone cubic (Fritsch & Carlson 1980, with Fritsch & Butland's
    weighted harmonic mean inside and the shape-preserving three-point rule at the ends, as
    Moler's pchip and scipy's PchipInterpolator do)."""
    h = np.diff(x)
    m = np.diff(y) / h
    if m.size == 1:
        return np.array([m[0], m[0]])
    d = np.zeros_like(y)
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    same = (np.sign(m[:-1]) == np.sign(m[1:])) & (m[:-1] != 0.0) & (m[1:] != 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = (w1 + w2) / (w1 / m[:-1] + w2 / m[1:])
    d[1:-1] = np.where(same, inner, 0.0)

    def edge(h0: float, h1: float, m0: float, m1: float) -> float:
        e = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        if np.sign(e) != np.sign(m0):
            return 0.0
        if np.sign(m0) != np.sign(m1) and abs(e) > 3.0 * abs(m0):
            return 3.0 * m0
        return float(e)

    d[0] = edge(h[0], h[1], m[0], m[1])
    d[-1] = edge(h[-1], h[-2], m[-1], m[-2])
    return d


def pchip(x: NDArray[np.float64], y: NDArray[np.float64], at: float) -> float:
    """Monotone piecewise-cubic Hermite interpolation of the samples ``(x, y)`` (``x``
    strictly increasing, at least two points) at ``at`` in ``[x[0], x[-1]]``. numpy only:
    scipy.interpolate costs a third of a second to import, more than a whole E01 run."""
    d = _pchip_slopes(x, y)
    k = int(np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2))
    h = float(x[k + 1] - x[k])
    t = (at - float(x[k])) / h
    h00, h10 = (1 + 2 * t) * (1 - t) ** 2, t * (1 - t) ** 2
    h01, h11 = t * t * (3 - 2 * t), t * t * (t - 1)
    return float(h00 * y[k] + h10 * h * d[k] + h01 * y[k + 1] + h11 * h * d[k + 1])
