"""Which parameter changes a running live stream accepts (no ROS).

``rtf`` (a number >= 0, below 1e9) and ``duration`` (a number >= 0 s of sim time; 0 = until
stopped) may change at any time, but a duration cannot be set to a sim time already released.
The parameters that shape the run (:data:`FIXED_WHILE_RUNNING`) cannot change once t = 0 has
gone out. Booleans are refused where numbers are asked for (``True`` is an ``int`` in Python).
"""

from __future__ import annotations

FIXED_WHILE_RUNNING = ("scenario", "sensors", "seed", "noise", "scenario_vehicles", "publish_period",
                       "leave_distance", "wait_for_vehicles", "clock_epoch", "flow_control")
"""Parameters a running stream refuses to change."""
MAX_RTF = 1e9


def _number(value: object) -> int | float | None:
    """``value`` if it is a number (not a boolean), else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return value


def refusal(name: str, value: object, started: bool, released_s: float) -> str | None:
    """Why setting parameter ``name`` to ``value`` is refused (None: accepted); ``started``: t = 0
    has gone out, ``released_s``: the sim time released so far [s]."""
    number = _number(value)
    if name == "rtf":
        if number is None or not 0 <= number < MAX_RTF:
            return f"rtf = {value!r}: must be a number >= 0"
    elif name == "duration":
        if number is None or number < 0:
            return f"duration = {value!r}: must be a number >= 0 s"
        if started and 0 < number < released_s:
            return f"duration = {value!r}: sim time is already past it"
    elif name in FIXED_WHILE_RUNNING and started:
        return f"{name} cannot change while running"
    return None
