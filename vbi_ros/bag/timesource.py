"""Where a bag's log times come from, and the CDR layout of ``rosgraph_msgs/Clock``.

A bag's log time is the simulation time of the last ``/clock`` message *published before the
message itself* (``SIM``, see :class:`SimTimeline`); if no ``/clock`` is published the recorder
falls back to its node clock (``SYSTEM``) and says so in the bag's metadata
(``custom_data['vbi_ros.time_source']``).
"""

from __future__ import annotations

import bisect
import struct
from enum import Enum

from vbi_ros.simtime import NS_PER_S, split_ns

CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


class TimeSource(Enum):
    """The origin of log times."""

    AUTO = "auto"
    """Use ``/clock`` if it publishes within the wait period, else the node clock."""
    SIM = "sim"
    """Always ``/clock``; messages received before the first tick get its time."""
    SYSTEM = "system"
    """The node clock (system time): only for systems without ``/clock``."""


_LE = struct.Struct("<iI")
_BE = struct.Struct(">iI")


def decode_clock(data: bytes) -> int:
    """Nanoseconds of a serialised ``rosgraph_msgs/Clock`` (CDR, either byte order).

    Raises ``ValueError`` on a message too short to be a Clock.
    """
    if len(data) < 12:
        raise ValueError(f"Clock message of {len(data)} bytes (need 12)")
    little = data[1] & 1 == 1
    sec, nanosec = (_LE if little else _BE).unpack_from(data, 4)
    return int(sec) * NS_PER_S + int(nanosec)


def encode_clock(ns: int) -> bytes:
    """Serialise a time (ns) as a little-endian CDR ``rosgraph_msgs/Clock``."""
    sec, nanosec = split_ns(ns)
    return b"\x00\x01\x00\x00" + _LE.pack(sec, nanosec)


class SimTimeline:
    """Sim time at a message's *publication*, from the ``/clock`` ticks' source timestamps.

    Every DDS sample carries its publisher's ``source_timestamp`` (wall clock of the host). A
    message published after tick *k* and before tick *k+1* gets tick *k*'s sim time, however
    late the recorder's callbacks run and in whatever order the executor serves the
    subscriptions. A message published before the first tick gets the first tick's time. While
    no later tick has arrived yet, the answer is not known (:meth:`resolve` returns None): the
    caller holds the message, or settles for :meth:`latest` when ``/clock`` has stopped.
    """

    def __init__(self, max_ticks: int = 200_000) -> None:
        self._src: list[int] = []
        self._sim: list[int] = []
        self._max = max(2, int(max_ticks))

    @property
    def seen(self) -> bool:
        """Whether a tick has arrived."""
        return bool(self._src)

    @property
    def latest(self) -> int:
        """Sim time of the last tick (0 before the first)."""
        return self._sim[-1] if self._sim else 0

    @property
    def last_source(self) -> int:
        """Source timestamp of the last tick (-1 before the first)."""
        return self._src[-1] if self._src else -1

    def add_tick(self, source_ns: int, sim_ns: int) -> bool:
        """Add a tick; ``False`` (ignored) unless published after the last one (duplicates
        from a second subscription, or a reordered tick)."""
        if self._src and source_ns <= self._src[-1]:
            return False
        self._src.append(source_ns)
        self._sim.append(sim_ns)
        if len(self._src) > self._max:  # keep the newest half
            keep = self._max // 2
            del self._src[:-keep]
            del self._sim[:-keep]
        return True

    def resolve(self, source_ns: int) -> int | None:
        """Sim time in effect when a message was published at ``source_ns``; None while a
        tick published later than the message may still arrive (or before the first tick)."""
        if not self._src or source_ns >= self._src[-1]:
            return None
        k = bisect.bisect_right(self._src, source_ns) - 1
        if k < 0:  # published before the first tick (or before the oldest one kept)
            return self._sim[0]
        return self._sim[k]

    def settle(self, source_ns: int) -> int:
        """Like :meth:`resolve`, but with the last tick's time when the answer is still open."""
        got = self.resolve(source_ns)
        if got is not None:
            return got
        if self._src and source_ns >= self._src[-1]:
            return self._sim[-1]
        return self._sim[0] if self._sim else 0
