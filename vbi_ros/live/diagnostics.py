"""What a live stream reports on ``/diagnostics``: level, message and values (no ROS).

:class:`StreamStatus` is one snapshot of the bridge_solver's counters; :meth:`StreamStatus.values`
gives the key/value pairs of its ``DiagnosticStatus`` in their published order and format.
Units: sim times in s of sim time, wall times in s of wall (monotonic) time, real-time factors
as sim s per wall s. Levels are ``diagnostic_msgs/DiagnosticStatus``'s: 0 OK, 1 WARN, 2 ERROR.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from vbi_ros.live.flow import Consumer, ConsumerKind

OK, WARN, ERROR = 0, 1, 2


@dataclass
class RateMeter:
    """The real-time factor achieved between two reads: sim time released per wall second."""

    wall: float  #: wall time of the last read [s]
    released_ns: int = 0  #: sim time released at the last read [ns]

    def read(self, now: float, released_ns: int) -> float:
        """The factor since the last read (0 when no wall time passed); starts a new interval."""
        achieved = (released_ns - self.released_ns) * 1e-9 / (now - self.wall) if now > self.wall else 0.0
        self.wall, self.released_ns = now, released_ns
        return achieved


def unpaced(consumers: Iterable[Consumer]) -> list[str]:
    """Subscriber nodes nothing waits for (best-effort, or no parameter service), sorted."""
    return sorted(c.name for c in consumers if c.kind in (ConsumerKind.BEST_EFFORT, ConsumerKind.UNPROBEABLE))


def slowest(consumers: Iterable[Consumer]) -> str:
    """The subscriber node that held back the most release steps ('' if none held any)."""
    worst = max(consumers, key=lambda c: c.waited, default=None)
    return worst.name if worst is not None and worst.waited else ""


def level(failed: bool, conflict: bool, rejected: int, joined_late: int, unpaced_nodes: Sequence[str]) -> int:
    """ERROR for a failed run or one beside another clock source; WARN once an injection was
    rejected, a vehicle joined without its subscribers, or a subscriber is not paced."""
    if failed or conflict:
        return ERROR
    return WARN if rejected or joined_late or unpaced_nodes else OK


def message(conflict: str, last_error: str, started: bool, waiting: str) -> str:
    """The status message: the clock conflict, else the last error, else what the run does."""
    return conflict or last_error or ("running" if started else waiting)


@dataclass(frozen=True)
class StreamStatus:
    """One snapshot of a live stream's counters (see the module docstring for units)."""

    sim_time: float  #: sim time of the last ``/clock`` [s]
    engine_time: float  #: sim time the engine has reached [s]
    rtf_target: float
    rtf_achieved: float  #: since the previous snapshot
    wall_time_running: float  #: wall s since t = 0 (to the stop, once stopped)
    stalled_s: float  #: wall s release steps were held back
    held_for_subscribers: int  #: holds (a held step counts once) by reason
    held_for_acks: int
    held_for_joins: int
    steps: int  #: engine steps taken
    vehicles_in_event: int
    vehicles_on_bridge: int
    vehicles_pending: int
    vehicles_joined_late: int  #: joined before the waited-for nodes had subscribed
    wheel_liftoffs: int
    vehicles_lifted: int
    rejected_injections: int
    injections_dropped: int  #: beyond the inbox
    injections_lost: int  #: reported lost by DDS
    injections_waiting: int
    max_vehicles: int
    messages_published: int
    messages_queued: int
    subscriber_nodes: int
    slowest_subscriber: str
    unpaced_subscribers: tuple[str, ...]
    probes_sent: int
    probes_lost: int
    clock_epoch: str  #: ISO 8601 date-time of t = 0

    def values(self) -> dict[str, object]:
        """The status's key/value pairs, in their published order and format."""
        return {
            "sim_time": f"{self.sim_time:.6f}",
            "engine_time": f"{self.engine_time:.6f}",
            "rtf_target": self.rtf_target,
            "rtf_achieved": f"{self.rtf_achieved:.3f}",
            "wall_time_running": f"{self.wall_time_running:.6f}",
            "stalled_s": f"{self.stalled_s:.3f}",
            "held_for_subscribers": self.held_for_subscribers,
            "held_for_acks": self.held_for_acks,
            "held_for_joins": self.held_for_joins,
            "steps": self.steps,
            "vehicles_in_event": self.vehicles_in_event,
            "vehicles_on_bridge": self.vehicles_on_bridge,
            "vehicles_pending": self.vehicles_pending,
            "vehicles_joined_late": self.vehicles_joined_late,
            "wheel_liftoffs": self.wheel_liftoffs,
            "vehicles_lifted": self.vehicles_lifted,
            "rejected_injections": self.rejected_injections,
            "injections_dropped": self.injections_dropped,
            "injections_lost": self.injections_lost,
            "injections_waiting": self.injections_waiting,
            "max_vehicles": self.max_vehicles,
            "messages_published": self.messages_published,
            "messages_queued": self.messages_queued,
            "subscriber_nodes": self.subscriber_nodes,
            "slowest_subscriber": self.slowest_subscriber,
            "unpaced_subscribers": ",".join(self.unpaced_subscribers),
            "probes_sent": self.probes_sent,
            "probes_lost": self.probes_lost,
            "clock_epoch": self.clock_epoch,
        }


def run_summary(sim_s: float, wall_s: float, stalled_s: float, published: int) -> str:
    """The line a run logs at its end: sim time streamed [s] in wall time [s], the achieved
    real-time factor, the wall time subscribers held it back [s] and the messages published."""
    rtf = sim_s / wall_s if wall_s > 0 else 0.0
    return (f"streamed {sim_s:.3f} s of sim time in {wall_s:.2f} s of wall time (RTF {rtf:.2f}, "
            f"held back by subscribers {stalled_s:.2f} s); {published} messages published")
