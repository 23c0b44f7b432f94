"""The recorder's validated configuration and its validation rules, without ROS.

:mod:`vbi_ros.nodes.recorder` declares the parameters (names, types, defaults, descriptions)
and hands the raw values to the functions here: :func:`parse_choice` for the enumerated ones
(called where each is declared, so the first bad parameter is the one reported) and
:func:`build_config` for the rest. Units: periods and waits in s, sizes in bytes,
``max_bag_duration`` in s (stored as integer ns), ``clock_epoch`` an ISO 8601 date-time
(stored as integer ns since the Unix epoch). Every refusal is a :class:`BagError` naming the
parameter.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import TypeVar

from vbi_ros.bag.errors import BagError
from vbi_ros.bag.timesource import TimeSource
from vbi_ros.bag.topics import TopicFilter
from vbi_ros.bag.writer import Compression, WriterOptions
from vbi_ros.simtime import parse_epoch, to_ns

MAX_POLL_PERIOD_S = 0.1
"""Longest ``poll_period`` [s]: what arrives between two polls waits in a subscription's
history, whose ``queue_depth`` must hold it."""

E = TypeVar("E", bound=Enum)


@dataclass(frozen=True)
class RecorderConfig:
    """Validated recorder parameters."""

    output: Path
    topics: TopicFilter
    writer: WriterOptions
    time_source: TimeSource
    clock_wait_s: float
    buffer_messages: int
    buffer_bytes: int
    scenario: Path | None
    discovery_period_s: float
    diagnostics_period_s: float
    flush_period_s: float
    queue_depth: int
    poll_period_s: float
    clock_epoch_ns: int | None = None


@dataclass(frozen=True)
class RecorderParameters:
    """The raw parameter values :func:`build_config` validates (the enumerated ones already
    parsed by :func:`parse_choice`); names as the ROS parameters, units as documented there."""

    output: str
    topics: tuple[str, ...]
    regex: str
    exclude_topics: tuple[str, ...]
    exclude_regex: str
    include_hidden: bool
    compression: Compression
    chunk_size: int
    max_bag_size: int
    max_bag_duration_s: float
    min_free_space: int
    fsync: bool
    time_source: TimeSource
    clock_wait_s: float
    buffer_messages: int
    buffer_bytes: int
    scenario: str
    discovery_period_s: float
    diagnostics_period_s: float
    flush_period_s: float
    queue_depth: int
    poll_period_s: float
    clock_epoch: str


def default_bag_name() -> str:
    """rosbag2's default name, ``rosbag2_YYYY_MM_DD-HH_MM_SS`` (only the name uses wall time)."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def parse_choice(cls: type[E], name: str, value: str) -> E:
    """The member of ``cls`` whose value is ``value`` (case and surrounding blanks ignored)."""
    try:
        return cls(value.strip().lower())
    except ValueError:
        allowed = ", ".join(str(m.value) for m in cls)
        raise BagError(f"parameter {name} = {value!r}: one of {allowed}") from None


def build_config(p: RecorderParameters) -> RecorderConfig:
    """Validate ``p``: the epoch, ``poll_period`` in [0, :data:`MAX_POLL_PERIOD_S`], the
    writer options, that the scenario file exists, then the topic selection's regular
    expressions (in that order: the first refusal is reported)."""
    epoch_ns = parse_epoch(p.clock_epoch, "parameter clock_epoch") if p.clock_epoch else None
    if not 0.0 <= p.poll_period_s <= MAX_POLL_PERIOD_S:
        raise BagError(f"parameter poll_period = {p.poll_period_s!r}: must be between 0 and 0.1 s")
    options = WriterOptions(
        compression=p.compression,
        chunk_size=p.chunk_size,
        max_file_size=p.max_bag_size,
        max_file_duration_ns=to_ns(p.max_bag_duration_s),
        min_free_bytes=p.min_free_space,
        fsync=p.fsync,
    )
    options.validate()
    scenario_path = Path(p.scenario) if p.scenario else None
    if scenario_path is not None and not scenario_path.is_file():
        raise BagError(f"parameter scenario = {p.scenario!r}: no such file")
    return RecorderConfig(
        output=Path(p.output) if p.output else Path(default_bag_name()),
        topics=TopicFilter.build(p.topics, p.regex, p.exclude_topics, p.exclude_regex, p.include_hidden),
        writer=options,
        time_source=p.time_source,
        clock_wait_s=p.clock_wait_s,
        buffer_messages=p.buffer_messages,
        buffer_bytes=p.buffer_bytes,
        scenario=scenario_path,
        discovery_period_s=p.discovery_period_s,
        diagnostics_period_s=p.diagnostics_period_s,
        flush_period_s=p.flush_period_s,
        queue_depth=p.queue_depth,
        poll_period_s=p.poll_period_s,
        clock_epoch_ns=epoch_ns,
    )
