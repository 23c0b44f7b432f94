"""What the recorder reports, without ROS: its ``/diagnostics`` status and its closing totals.

:func:`diagnostic_status` builds the one ``diagnostic_msgs/DiagnosticStatus`` the recorder
publishes about once a second: level ERROR with the error once the bag writer has failed,
WARN while messages have been dropped (a full buffer, or too many waiting for the time source),
else OK; and the key/value counters, every value as text. :class:`ReceiveRate` turns the
received count into a rate [messages per wall s] between two reports. The closing functions
give the bag's ``custom_data`` totals and the end-of-recording log lines. Sizes in bytes
(MiB = 2**20 bytes in the log), durations in ns (s in the log).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

from vbi_ros.bag.buffer import BufferStats
from vbi_ros.bag.timesource import TimeSource
from vbi_ros.bag.writer import MiB

MIN_INTERVAL_S = 1e-6
"""Shortest interval a rate is divided by [s] (two reports in the same clock tick)."""


class Level(IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class RecorderCounts:
    """The recorder's counters at one instant."""

    topics: int
    received: int
    written: int
    dropped: int
    buffer: BufferStats
    bytes_written: int
    time_source: TimeSource | None  # None while undecided
    file_name: str  # the bag file being written


@dataclass(frozen=True)
class DiagnosticPayload:
    """The fields of the recorder's ``DiagnosticStatus``."""

    name: str
    hardware_id: str
    level: Level
    message: str
    values: tuple[tuple[str, str], ...]


@dataclass
class ReceiveRate:
    """Messages received per wall second since the previous :meth:`update`."""

    last_t: float  # monotonic s
    last_n: int = 0

    def update(self, now: float, received: int) -> float:
        """The rate from the previous update (or the start) to ``now`` [1/s]."""
        rate = (received - self.last_n) / max(now - self.last_t, MIN_INTERVAL_S)
        self.last_t, self.last_n = now, received
        return rate


def diagnostic_status(node_name: str, output: Path, counts: RecorderCounts, error: object | None,
                      rate_hz: float) -> DiagnosticPayload:
    """The status of the recording to ``output`` (see the module docstring)."""
    if error is not None:
        level, message = Level.ERROR, str(error)
    elif counts.dropped:
        level, message = Level.WARN, f"{counts.dropped} messages dropped"
    else:
        level, message = Level.OK, "recording"
    values: dict[str, object] = {
        "topics": counts.topics,
        "messages_received": counts.received,
        "messages_written": counts.written,
        "messages_dropped": counts.dropped,
        "receive_rate_hz": f"{rate_hz:.1f}",
        "buffer_queued": counts.buffer.queued,
        "buffer_high_water": counts.buffer.high_water,
        "bytes_written": counts.bytes_written,
        "time_source": counts.time_source.value if counts.time_source else "undecided",
        "file": counts.file_name,
    }
    return DiagnosticPayload(
        name=f"{node_name}: bag {output.name}",
        hardware_id=str(output),
        level=level,
        message=message,
        values=tuple((k, str(v)) for k, v in values.items()),
    )


def totals_metadata(dropped: int, received: int) -> dict[str, str]:
    """The recorder's totals in the bag's ``custom_data``."""
    return {
        "vbi_ros.messages_dropped": str(dropped),
        "vbi_ros.messages_received": str(received),
    }


def dropped_per_topic(dropped_by_key: Mapping[object, int], names: Sequence[str]) -> dict[str, int]:
    """The buffer's drops by topic name (its keys are bag topic ids; other keys are not topics)."""
    return {names[k]: v for k, v in dropped_by_key.items() if isinstance(k, int)}


def closed_line(output: Path, message_count: int, topic_count: int, duration_ns: int,
                bytes_written: int) -> str:
    """The log line of a closed bag."""
    return (f"bag {output} closed: {message_count} messages on {topic_count} topics, "
            f"{duration_ns / 1e9:.3f} s, {bytes_written / MiB:.2f} MiB")


def dropped_line(dropped: int, per_topic: Mapping[str, int]) -> str:
    """The log line of the drops (a warning when ``dropped``), by topic where known."""
    if not dropped:
        return "0 messages dropped"
    detail = ", ".join(f"{t}: {n}" for t, n in sorted(per_topic.items()))
    return f"{dropped} messages dropped (buffer full){': ' + detail if detail else ''}"
