"""Vehicle injections as they arrive from the ROS graph: parsed with limits (no ROS).

Any process on the domain can publish on the inject topic, so each message is untrusted input.
:func:`parse_injection` turns one message into a validated vehicle and its start time, or
raises :class:`InjectionError` with a one-line reason, never anything else, and does so in
bounded time and memory:

* the text is at most :attr:`InjectionLimits.max_bytes` long and nests JSON at most
  :attr:`InjectionLimits.max_depth` deep (checked before ``json.loads``, which would otherwise
  recurse until the interpreter gives up);
* ``NaN``/``Infinity`` are refused; every number must be finite;
* ``start_time`` [s of sim time] is a number no earlier than 0 and no later than the run's end
  (or :attr:`InjectionLimits.horizon_s` after the current sim time when the run has none); a
  start time already past joins at once;
* the vehicle ``name`` becomes part of topic names (``/vehicles/<name>/imu``): it must be a ROS
  name token, ``[A-Za-z_][A-Za-z0-9_]*``, at most :attr:`InjectionLimits.max_name` characters;
* the vehicle entry is then checked like a scenario's (the scenario schema).

:class:`RejectLog` counts rejections and says which ones to log (rate-limited), so a flood of
bad messages cannot flood the log.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

from pydantic import TypeAdapter, ValidationError

from vbi_ros.errors import VbiError
from vbi_ros.scenario.load import format_validation_error
from vbi_ros.scenario.vehicles import VehicleParameters

NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_ADAPTER: TypeAdapter[Any] = TypeAdapter(VehicleParameters)


class InjectionError(VbiError):
    """A vehicle injection was refused (the node logs it, counts it and carries on)."""


@dataclass(frozen=True)
class InjectionLimits:
    """Bounds on what one injection may ask for (documented parameters of bridge_solver)."""

    max_bytes: int = 65_536      #: length of the JSON text
    max_depth: int = 16          #: nesting of JSON arrays/objects
    max_name: int = 64           #: characters of a vehicle name
    horizon_s: float = 86_400.0  #: latest start, s after the current sim time (runs without an end)


@dataclass(frozen=True)
class Injection:
    """A parsed injection: the vehicle (scenario schema), when it starts [s of sim time], and
    the run it is meant for (``run``: the launch's run token; '' if not given)."""

    vehicle: VehicleParameters
    start_time: float
    run: str = ""


def _shown(text: object, limit: int = 40) -> str:
    value = repr(text)
    return value if len(value) <= limit else value[: limit - 3] + "..."


def json_depth(text: str) -> int:
    """Deepest nesting of ``[``/``{`` in JSON ``text`` (brackets inside strings do not count)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _no_constants(name: str) -> float:
    raise InjectionError(f"injection: {name} is not allowed (numbers must be finite)")


def _finite(value: Any, where: str = "vehicle") -> None:
    """Raise unless every number in ``value`` is finite (JSON may still spell 1e999)."""
    stack = [(where, value)]
    while stack:
        path, item = stack.pop()
        if isinstance(item, float) and not math.isfinite(item):
            raise InjectionError(f"injection: {path} = {item!r}: must be a finite number")
        if isinstance(item, dict):
            stack.extend((f"{path}.{k}", v) for k, v in item.items())
        elif isinstance(item, list):
            stack.extend((f"{path}[{i}]", v) for i, v in enumerate(item))


def parse_injection(raw: str | bytes, now: float, end: float | None = None,
                    limits: InjectionLimits = InjectionLimits()) -> Injection:
    """One injection message -> :class:`Injection`; :class:`InjectionError` otherwise.

    ``now`` is the current sim time [s] (the default start time), ``end`` the run's end
    [s] if it has one."""
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise InjectionError("injection: not UTF-8 text") from None
    if len(raw) > limits.max_bytes:
        raise InjectionError(f"injection: {len(raw)} characters: at most {limits.max_bytes}")
    if json_depth(raw) > limits.max_depth:
        raise InjectionError(f"injection: JSON nested deeper than {limits.max_depth} levels")
    try:
        payload = json.loads(raw, parse_constant=_no_constants)
    except InjectionError:
        raise
    except (ValueError, RecursionError) as exc:
        raise InjectionError(f"injection: not JSON ({type(exc).__name__}: {str(exc)[:60]})") from None
    if not isinstance(payload, dict) or not isinstance(payload.get("vehicle"), dict):
        raise InjectionError('injection: expected a JSON object {"vehicle": {...}, "start_time": s}')
    unknown = sorted(set(payload) - {"vehicle", "start_time", "run"})
    if unknown:
        raise InjectionError(f"injection: unknown field {_shown(unknown[0])}: allowed are vehicle, "
                             "start_time, run")
    run = payload.get("run", "")
    if not isinstance(run, str) or len(run) > 64:
        raise InjectionError(f"injection: run = {_shown(run)}: a run token of at most 64 characters")
    vehicle = payload["vehicle"]
    _finite(vehicle)
    start = payload.get("start_time", now)
    if isinstance(start, bool) or not isinstance(start, (int, float)) or not math.isfinite(start):
        raise InjectionError(f"injection: start_time = {_shown(start)}: must be a finite number of seconds")
    start = float(start)
    latest = end if end is not None and end > 0 else now + limits.horizon_s
    if not 0.0 <= start <= latest:
        where = "the end of the run" if end is not None and end > 0 else f"{limits.horizon_s:g} s after now"
        raise InjectionError(f"injection: start_time = {start!r}: must lie between 0 and {latest:.6g} s "
                             f"({where})")
    name = vehicle.get("name")
    if name is not None:
        if not isinstance(name, str) or not NAME_TOKEN.match(name) or len(name) > limits.max_name:
            raise InjectionError(f"injection: vehicle.name = {_shown(name)}: letters, digits and _, not "
                                 f"starting with a digit, at most {limits.max_name} characters "
                                 "(it becomes part of topic names)")
    try:
        parsed = _ADAPTER.validate_python(vehicle)
    except ValidationError as exc:
        where = format_validation_error(exc, "injection").removeprefix("injection: ")
        where = "vehicle" + where.removeprefix("(scenario)") if where.startswith("(scenario)") else f"vehicle.{where}"
        raise InjectionError(f"injection: {where}") from None
    return Injection(parsed, start, run)


@dataclass
class RejectLog:
    """Counts refused messages and rate-limits their log lines: at most ``burst`` lines per
    ``period_s`` of wall time, then one summary of how many were not shown."""

    burst: int = 5
    period_s: float = 10.0
    count: int = 0
    last: str = ""
    _window_start: float = -math.inf
    _shown_in_window: int = 0
    _suppressed: int = field(default=0)

    def reject(self, why: str, now: float) -> list[str]:
        """Record one rejection at wall time ``now``; the lines to log now (maybe none)."""
        self.count += 1
        self.last = why
        lines = []
        if now - self._window_start >= self.period_s:
            if self._suppressed:
                lines.append(f"{self._suppressed} more injections rejected (not shown)")
            self._window_start, self._shown_in_window, self._suppressed = now, 0, 0
        if self._shown_in_window < self.burst:
            self._shown_in_window += 1
            lines.append(f"vehicle injection rejected: {why}")
        else:
            self._suppressed += 1
        return lines
