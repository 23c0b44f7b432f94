"""The exception hierarchy of vbi_ros.

Every error the package raises on purpose derives from :class:`VbiError`, so callers can
catch one type. Messages name the offending field, its value and what is allowed, in one
line, so the CLI can print them as they are.
"""

from __future__ import annotations

import reprlib

SHOWN_VALUE_CHARS = 100
"""At most this many characters of a value are quoted in an error message (see
:func:`shown`); listed with the other input limits in :mod:`vbi_ros.scenario.limits`."""


class VbiError(Exception):
    """Base class of every error raised by vbi_ros.

    An error about one input field (built by :func:`field_error`) carries it: ``field`` (its
    dotted path), ``value`` (as given) and ``allowed`` (what would be accepted); None otherwise.
    """

    field: str | None = None
    value: object = None
    allowed: str | None = None


class ScenarioError(VbiError):
    """A scenario (or parameter) value is missing, mistyped or out of range."""


class ModelError(VbiError):
    """The described beam or vehicle cannot be built (mechanism, singular mass, ...)."""


class ProfileError(VbiError):
    """A road profile is invalid or does not cover the vehicles' path."""


class SolverError(VbiError):
    """The time integration cannot proceed (blow-up, non-convergence, bad time step).

    Besides the one-line message, the fields say where, for programs that act on it (None when
    they do not apply): ``step`` the time step index, ``t`` its sim time [s], ``iteration`` the
    iteration of an iterative procedure, ``residual`` its last relative change (the
    convergence measure), ``vehicles`` the vehicles whose state became non-finite.
    """

    def __init__(self, message: str, *, step: int | None = None, t: float | None = None,
                 iteration: int | None = None, residual: float | None = None,
                 vehicles: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.step = step
        self.t = t
        self.iteration = iteration
        self.residual = residual
        self.vehicles = vehicles


class OutputError(VbiError):
    """A result file cannot be written or read."""


class ArgumentError(VbiError, ValueError):
    """A function of the Python API was called with an argument outside its domain (arrays of
    mismatched shapes, a position behind a vehicle's start, an unknown figure name, a frame
    rate that is not positive). Also a :class:`ValueError`, which these functions raised
    before they had an error class of their own."""


class MessageDecodingError(VbiError, ValueError):
    """A message's JSON payload (an axle detection, an axle ground-truth event, a vehicle-list
    entry) is not JSON, lacks a field or has a field of the wrong type. Also a
    :class:`ValueError`, which the parsers raised before (subscribers catch it and count the
    message as undecodable)."""


def field_error(
    cls: type[VbiError], field: str, value: object, allowed: str
) -> VbiError:
    """Build the standard one-line message ``field = value: allowed`` (the value cut by
    :func:`shown`); the error also carries ``field``, ``value`` (as given) and ``allowed``."""
    error = cls(f"{field} = {shown(value)}: {allowed}")
    error.field, error.value, error.allowed = field, value, allowed
    return error


def prefixed(exc: VbiError, prefix: str, cls: type[VbiError] | None = None) -> VbiError:
    """``exc`` re-raised as ``cls`` (default its own class) with ``prefix: `` before its
    message (the file or run it came from), keeping its structured fields."""
    new = (cls or type(exc))(f"{prefix}: {exc}")
    for name in ("field", "value", "allowed"):
        if getattr(exc, name, None) is not None:
            setattr(new, name, getattr(exc, name))
    if isinstance(exc, SolverError) and isinstance(new, SolverError):
        new.step, new.t, new.iteration = exc.step, exc.t, exc.iteration
        new.residual, new.vehicles = exc.residual, exc.vehicles
    return new


class _ShortRepr(reprlib.Repr):
    """:mod:`reprlib` with every size bounded, integers included (``repr`` of an integer with
    thousands of digits is slow, and refused past 4300)."""

    def __init__(self, limit: int) -> None:
        super().__init__()
        self.maxlevel = 3
        self.maxtuple = self.maxlist = self.maxarray = self.maxdict = 6
        self.maxset = self.maxfrozenset = self.maxdeque = 6
        self.maxstring = self.maxother = max(limit, 8)
        self.maxlong = min(max(limit, 8), 40)

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > 128:
            return f"<{x.bit_length()}-bit integer>"
        return super().repr_int(x, level)

    def repr_str(self, x: str, level: int) -> str:
        # reprlib would repr() the whole text first; cut it before.
        if len(x) > 4 * self.maxstring:
            x = x[: 2 * self.maxstring] + x[-2 * self.maxstring:]
        return super().repr_str(x, level)

    def repr_bytes(self, x: bytes, level: int) -> str:
        head = bytes(x[: self.maxstring])
        return repr(head) + ("..." if len(x) > len(head) else "")


def shown(value: object, limit: int = SHOWN_VALUE_CHARS) -> str:
    """``repr(value)`` cut to about ``limit`` characters, in time independent of the value's
    size (long texts keep their start and end, containers their first items, nesting three
    levels); never raises."""
    try:
        text = _ShortRepr(limit).repr(value)
    except Exception:  # a broken __repr__ of some object must not hide the real error
        text = f"<{type(value).__name__}>"
    if len(text) > limit:
        text = text[: max(limit - 3, 1)] + "..."
    return " ".join(text.split("\n")) if "\n" in text else text


class ParameterError(ScenarioError):
    """A ROS parameter has the wrong type or an out-of-range value."""
