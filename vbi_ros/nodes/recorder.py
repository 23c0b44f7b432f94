"""Recorder node: record ROS 2 topics into a rosbag2-compatible MCAP bag.

Subscribes with raw (serialised) subscriptions to every topic matching the selection (names,
regex, exclusions; re-checked every ``discovery_period`` s), requesting the QoS that connects to
all publishers (rosbag2's rule). Every ``poll_period`` s one timer takes everything queued on
every subscription (the subscriptions are kept out of the executor's wait set): rclpy rebuilds
its wait set over all subscriptions and their QoS event handlers at every wake-up, which costs
far more than taking a message, so a Python recorder woken per message tops out early
(``poll_period := 0`` gives that event-driven mode back). The bytes are stamped with the log
time and handed to a bounded buffer; a writer thread writes the bag. A full buffer drops (and
counts) messages instead of blocking. Drops, rates and the writer's state go to
``/diagnostics`` about once a second, and the totals are logged at the end.

Log time is the simulation time in effect when the message was *published*: the last
``/clock`` tick published before it, found from the DDS source timestamps
(:class:`~vbi_ros.bag.timesource.SimTimeline`), so it does not depend on how late or in which
order the callbacks run (``time_source: auto|sim``); or the node clock when no ``/clock``
arrives within ``clock_wait`` s (``auto``) or when asked (``system``); the choice is stored in
the bag. SIGINT/SIGTERM finalise the bag.

This module is the ROS side only: the rules live in :mod:`vbi_ros.bag` without rclpy and are
tested in-process: parameter validation (:mod:`~vbi_ros.bag.recorder_config`), topic
bookkeeping and orphan retirement (:mod:`~vbi_ros.bag.recorded_topics`), dating
(:mod:`~vbi_ros.bag.dating`), the writer thread (:mod:`~vbi_ros.bag.writer_loop`) and the
diagnostics and totals (:mod:`~vbi_ros.bag.recorder_report`).

Run: ``python -m vbi_ros.nodes.recorder --ros-args -p output:=my_bag`` or ``vbi-ros record``.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import vbi_ros.nodes  # noqa: F401 - localhost discovery before rclpy

# isort: split

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from vbi_ros.bag.buffer import BoundedBuffer
from vbi_ros.bag.dating import MessageDating
from vbi_ros.bag.errors import BagError, TypeDefinitionError
from vbi_ros.bag.msgdef import load_definition
from vbi_ros.bag.qos import History, Reliability, adapt_request_to_offers
from vbi_ros.bag.recorded_topics import RecordedTopics, foreign
from vbi_ros.bag.recorder_config import (
    RecorderConfig,
    RecorderParameters,
    build_config,
    default_bag_name,
    parse_choice,
)
from vbi_ros.bag.recorder_report import (
    Level,
    ReceiveRate,
    RecorderCounts,
    closed_line,
    diagnostic_status,
    dropped_line,
    dropped_per_topic,
    totals_metadata,
)
from vbi_ros.bag.timesource import CLOCK_TOPIC, TimeSource, decode_clock
from vbi_ros.bag.writer import BagWriter, Compression, MiB, Provenance, TopicSpec
from vbi_ros.bag.writer_loop import Item, WriterLoop
from vbi_ros.live.heap import release_free_heap
from vbi_ros.nodes.polling import PolledGroup, take_all
from vbi_ros.nodes.ros_support import (
    declare_bool,
    declare_consumer,
    declare_float,
    declare_int,
    declare_str,
    declare_str_list,
    destroy_entity,
    from_rclpy_qos,
    import_message_type,
    system_clock,
    to_rclpy_qos,
    wall_timer,
)
from vbi_ros.nodes.simclock import poll_sim_time
from vbi_ros.nodes.standalone import run_standalone
from vbi_ros.simtime import format_epoch

__all__ = ["NODE_NAME", "Recorder", "RecorderConfig", "RecorderNode", "default_bag_name", "load_config",
           "main", "make_node"]  # RecorderConfig and default_bag_name live in vbi_ros.bag.recorder_config

NODE_NAME = "recorder"
DRAIN_MAX = 1000
"""Most messages one callback takes from its subscription's queue after the first."""
FINISH_ROUNDS = 20
"""Most :data:`DRAIN_MAX`-sized takes per subscription when the recorder stops."""
ORPHAN_AFTER_S = 2.0
"""A recorded topic without publishers is unsubscribed once its subscription is this old (s)."""
EARLY_DISCOVERY_S = 10.0
"""Wall seconds after start during which topics are looked for every
:data:`EARLY_DISCOVERY_PERIOD_S` (then every ``discovery_period``)."""
EARLY_DISCOVERY_PERIOD_S = 0.1
TIMELINE_TICKS = 20_000
"""/clock ticks kept to date messages by (200 s at the solver's 100 ticks per sim s and rtf 1):
a message is dated within SETTLE_AFTER_S, so older ticks are never needed."""
HEAP_TRIM_PERIOD_S = 60.0
"""Wall seconds between returns of freed heap memory to the OS (long recordings)."""
SETTLE_AFTER_S = 0.25
"""A message still waiting for a later /clock tick after this long (wall) gets the last tick."""

_Info = dict[str, object]
_Batch = Callable[[list[tuple[bytes, _Info]]], None]
"""A subscription's handler of the messages taken from it (bytes, message info)."""
_LEVELS = {Level.OK: DiagnosticStatus.OK, Level.WARN: DiagnosticStatus.WARN, Level.ERROR: DiagnosticStatus.ERROR}


def load_config(node: Node) -> RecorderConfig:
    """Declare every parameter with its type and validate it (the rules:
    :mod:`vbi_ros.bag.recorder_config`)."""
    output = declare_str(node, "output", "", "bag folder to create (default rosbag2_<date>)")
    topics = declare_str_list(node, "topics", "topic names to record")
    regex = declare_str(node, "regex", "", "record topics matching this regular expression")
    exclude = declare_str_list(node, "exclude_topics", "topic names not to record")
    exclude_regex = declare_str(node, "exclude_regex", "", "do not record topics matching this")
    include_hidden = declare_bool(node, "include_hidden", False, "also record hidden topics")
    compression = parse_choice(
        Compression, "compression",
        declare_str(node, "compression", "zstd", "chunk compression: zstd, lz4 or none"),
    )
    chunk_size = declare_int(node, "chunk_size", 1 * MiB, "uncompressed chunk size, bytes", 1024)
    max_bag_size = declare_int(node, "max_bag_size", 0, "split files at this size, bytes (0: off)")
    max_bag_duration = declare_float(
        node, "max_bag_duration", 0.0, "split files at this log-time span, s (0: off)"
    )
    min_free = declare_int(node, "min_free_space", 64 * MiB, "refuse/stop below this free space")
    fsync = declare_bool(node, "fsync", True, "fsync the bag at every periodic flush")
    time_source = parse_choice(
        TimeSource, "time_source",
        declare_str(node, "time_source", "auto", "log time: auto, sim (/clock) or system"),
    )
    clock_wait = declare_float(node, "clock_wait", 1.0, "auto: wait this long for /clock, s")
    buffer_messages = declare_int(node, "buffer_messages", 100_000, "buffer bound, messages", 1)
    buffer_bytes = declare_int(node, "buffer_bytes", 256 * MiB, "buffer bound, bytes", 1024)
    scenario = declare_str(node, "scenario", "", "scenario file stored in the bag")
    discovery = declare_float(node, "discovery_period", 0.5, "topic discovery period, s",
                              strictly_positive=True)
    diagnostics = declare_float(node, "diagnostics_period", 1.0, "/diagnostics period, s (0: off)")
    flush = declare_float(node, "flush_period", 1.0, "close the open chunk this often, s",
                          strictly_positive=True)
    depth = declare_int(node, "queue_depth", 1000, "subscription history depth", 1)
    poll_period = declare_float(node, "poll_period", 0.01,
                                "take all queued messages this often, s (0: a callback per arrival)")
    epoch = declare_str(node, "clock_epoch", "", "date-time of sim time t = 0, stored in the bag")
    return build_config(RecorderParameters(
        output=output,
        topics=tuple(topics),
        regex=regex,
        exclude_topics=tuple(exclude),
        exclude_regex=exclude_regex,
        include_hidden=include_hidden,
        compression=compression,
        chunk_size=chunk_size,
        max_bag_size=max_bag_size,
        max_bag_duration_s=max_bag_duration,
        min_free_space=min_free,
        fsync=fsync,
        time_source=time_source,
        clock_wait_s=clock_wait,
        buffer_messages=buffer_messages,
        buffer_bytes=buffer_bytes,
        scenario=scenario,
        discovery_period_s=discovery,
        diagnostics_period_s=diagnostics,
        flush_period_s=flush,
        queue_depth=depth,
        poll_period_s=poll_period,
        clock_epoch=epoch,
    ))


class Recorder:
    """The recording machinery attached to a node."""

    def __init__(self, node: Node, config: RecorderConfig) -> None:
        self.node = node
        self.config = config
        self.log = node.get_logger()  # type: ignore[no-untyped-call]
        scenario_text = ""
        if config.scenario is not None:
            try:
                scenario_text = config.scenario.read_text(encoding="utf-8")
            except (OSError, UnicodeDecodeError) as exc:
                raise BagError(f"scenario {config.scenario}: cannot read: {exc}") from exc
        self._scenario_text = scenario_text
        # The sim clock's epoch (from the launcher), so readers can turn stamps into sim time.
        self._epoch_extra = ({"clock_epoch": format_epoch(config.clock_epoch_ns),
                              "clock_epoch_ns": str(config.clock_epoch_ns)}
                             if config.clock_epoch_ns is not None else {})
        self.writer = BagWriter(config.output, config.writer)  # raises before anything starts
        self.buffer: BoundedBuffer[Item] = BoundedBuffer(config.buffer_messages, config.buffer_bytes)
        # Recorded topic -> (subscription, its batch handler); topics whose publishers have all
        # gone (a departed vehicle) are unsubscribed ("dormant") and subscribed again, under
        # the same bag topic, if publishers come back (vbi_ros.bag.recorded_topics, no ROS).
        self.topics: RecordedTopics[tuple[object, _Batch]] = RecordedTopics(config.topics, ORPHAN_AFTER_S)
        self._close_error: BagError | None = None
        self.writer_loop = WriterLoop(self.buffer, self.writer, config.flush_period_s)
        self.failed = self.writer_loop.failed
        self._own_name = node.get_name()
        self._own_ns = node.get_namespace()
        # Which clock dates the messages, and their dating (vbi_ros.bag.dating, no ROS).
        self.dating = MessageDating(
            time_source=config.time_source, clock_wait_s=config.clock_wait_s, started=time.monotonic(),
            on_decide=self._on_decide, on_warn=self.log.warn, max_pending=config.buffer_messages,
            timeline_ticks=TIMELINE_TICKS, settle_after_s=SETTLE_AFTER_S)
        self._polled_group = PolledGroup()
        poll_sim_time(node)
        f = config.topics
        declare_consumer(node, takes_all=f.selects_all and not f.exclude_names and not f.exclude_regex)
        # The timeline's own /clock feed, from the start: reliable (bridge_solver, sim tools),
        # plus a best-effort one if discovery finds a best-effort-only publisher. Ticks must
        # not be lost: a message published in a missing tick's period would get an earlier
        # tick's time. The recorded /clock subscription, if any, feeds the timeline too.
        self._clock_feeds: dict[ReliabilityPolicy, object] = {}
        self._add_clock_feed(ReliabilityPolicy.RELIABLE)
        if config.poll_period_s > 0:
            wall_timer(node, config.poll_period_s, self._poll)
        self._diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._thread = threading.Thread(target=self.writer_loop.run, name="bag-writer", daemon=True)
        self._thread.start()
        wall_timer(node, config.discovery_period_s, self._discover)
        # The first seconds decide how soon a run can start (the solver holds t = 0 until the
        # recorder has subscribed to its topics): look every 0.1 s then.
        self._early_until = time.monotonic() + EARLY_DISCOVERY_S
        self._early_timer = wall_timer(node, EARLY_DISCOVERY_PERIOD_S, self._discover_early)
        wall_timer(node, 0.1, self._check_clock_wait)
        wall_timer(node, 0.05, self._settle_awaiting)
        if config.diagnostics_period_s > 0:
            wall_timer(node, config.diagnostics_period_s, self._publish_diagnostics)
        # Topics of departed vehicles come and go all day: give their freed memory back.
        wall_timer(node, HEAP_TRIM_PERIOD_S, release_free_heap)
        self._rate = ReceiveRate(time.monotonic())
        self._discover()
        self.log.info(f"recording to {config.output} ({config.writer.compression.value} chunks)")

    @property
    def error(self) -> BagError | None:
        """Why the recording failed (the bag writer's error first), or None."""
        return self.writer_loop.error or self._close_error

    def _foreign_publishers(self, topic: str) -> list[Any]:
        """The publishers of ``topic`` other than this node's own."""
        return foreign(self.node.get_publishers_info_by_topic(topic), self._own_name, self._own_ns)

    # -- time ------------------------------------------------------------------------------
    def _set_provenance(self, mode: TimeSource, why: str) -> None:
        name = self.config.scenario.name if self.config.scenario else ""
        self.buffer.put_control(
            Provenance(
                time_source=mode.value,
                scenario_name=name,
                scenario_text=self._scenario_text,
                extra={"time_source_reason": why, **self._epoch_extra},
            )
        )

    def _on_decide(self, mode: TimeSource, why: str) -> None:
        if why == "time_source parameter":
            pass  # asked for: nothing to report
        elif mode == TimeSource.SYSTEM:
            self.log.warn(f"log times come from the node clock (system time): {why}")
        else:
            self.log.info(f"log times come from /clock (sim time): {why}")
        self._set_provenance(mode, why)

    def _put(self, dated: list[tuple[int, int, bytes]]) -> None:
        for tid, stamp, data in dated:
            self.buffer.put((tid, stamp, data), len(data), tid)

    def _settle_awaiting(self) -> None:
        self._put(self.dating.settle(time.monotonic()))

    def _make_clock_callback(self, holder: list[object]) -> Callable[[bytes, _Info], None]:
        def on_clock(data: bytes, info: _Info) -> None:
            self._on_clock_batch(_drain(holder, data, info))
        return on_clock

    def _on_clock_batch(self, items: list[tuple[bytes, _Info]]) -> None:
        ticks = []
        for data, info in items:
            try:
                ns = decode_clock(data)
            except ValueError:
                continue
            ticks.append((int(info.get("source_timestamp") or 0), ns))  # type: ignore[call-overload]
        self._put(self.dating.ticks(ticks, time.monotonic()))

    def _check_clock_wait(self) -> None:
        dating = self.dating
        now = time.monotonic()
        if dating.mode is None and dating.time_source == TimeSource.AUTO \
                and now - dating.started >= dating.clock_wait_s:
            # a /clock publisher that has not ticked yet keeps it waiting
            self._put(dating.check_wait(now, bool(self._foreign_publishers(CLOCK_TOPIC))))

    # -- discovery ---------------------------------------------------------------------------
    def _skip(self, topic: str, why: str) -> None:
        if self.topics.skip(topic):
            self.log.warn(f"not recording {topic}: {why}")

    def _discover_early(self) -> None:
        if time.monotonic() > self._early_until:
            self._early_timer.cancel()
            return
        self._discover()

    def _discover(self) -> None:
        if self.buffer.closed:
            return
        self._retire_orphans()
        if ReliabilityPolicy.BEST_EFFORT not in self._clock_feeds:
            offers = [i.qos_profile.reliability for i in self._foreign_publishers(CLOCK_TOPIC)]
            if ReliabilityPolicy.BEST_EFFORT in offers:
                self._add_clock_feed(ReliabilityPolicy.BEST_EFFORT)
        for name, types in self.node.get_topic_names_and_types():
            if not self.topics.wanted(name):
                continue
            if len(types) != 1:
                self._skip(name, f"several types {types}")
                continue
            others = self._foreign_publishers(name)
            if not others:
                continue  # no publisher yet (or only ourselves, e.g. /diagnostics)
            self._subscribe(name, types[0], others)

    def _retire_orphans(self) -> None:
        """Unsubscribe from topics that have had no publisher for a while (after taking what
        is queued): a long random-traffic recording would otherwise keep, and poll, three
        subscriptions of every vehicle that ever crossed."""
        orphans = self.topics.orphans(time.monotonic(), lambda name: self.node.count_publishers(name) > 0)
        for name, (sub, on_batch) in orphans:
            items = take_all(sub, DRAIN_MAX)
            if items:
                on_batch(items)
            self.topics.retire(name)
            destroy_entity(self.node, sub)  # not destroy_subscription: rclpy#1356, see there

    def _add_clock_feed(self, reliability: ReliabilityPolicy) -> None:
        holder: list[object] = []
        callback = self._make_clock_callback(holder)
        feed = self.node.create_subscription(
            # rclpy passes the message info to two-argument callbacks; its stubs don't say so.
            Clock, CLOCK_TOPIC, callback,  # type: ignore[arg-type]
            QoSProfile(depth=1000, reliability=reliability,  # type: ignore[no-untyped-call]
                       history=HistoryPolicy.KEEP_ALL if reliability == ReliabilityPolicy.RELIABLE
                       else HistoryPolicy.KEEP_LAST),
            raw=True, callback_group=self._group(),
        )
        holder.append(feed)
        self._clock_feeds[reliability] = feed

    def _group(self) -> CallbackGroup | None:
        """The callback group of a new subscription: polled ones are never run by the executor."""
        return self._polled_group if self.config.poll_period_s > 0 else None

    def _sources(self) -> list[tuple[object, _Batch]]:
        """Every subscription with its handler, in the order to take from them: ticks before
        data, the reliable /clock feed first (a best-effort feed may drop ticks, and a tick
        older than the newest one known is ignored), then the recorded /clock, then the rest."""
        feeds = [(feed, self._on_clock_batch) for feed in self._clock_feeds.values()]  # reliable first
        return [*feeds, *self.topics.handles()]

    def _poll(self) -> None:
        """Take everything queued on every polled subscription."""
        for sub, on_batch in self._sources():
            items = take_all(sub, DRAIN_MAX)
            if items:
                on_batch(items)

    def _subscribe(self, name: str, type_name: str, infos: Sequence[Any]) -> None:
        try:
            definition = load_definition(type_name)
            msg_class = import_message_type(type_name)
        except (TypeDefinitionError, BagError) as exc:
            self._skip(name, str(exc))
            return
        offered = tuple(from_rclpy_qos(i.qos_profile) for i in infos)
        type_hash = definition.type_hash or str(getattr(infos[0], "topic_type_hash", "") or "")
        if not type_hash.startswith("RIHS01_"):
            type_hash = definition.type_hash
        tid, new = self.topics.register(name)  # a dormant topic's publishers came back: same id
        if new:
            self.buffer.put_control(TopicSpec(name, type_name, definition, offered, type_hash))
        request = adapt_request_to_offers(offered, self.config.queue_depth)
        if request.reliability == Reliability.RELIABLE:
            # KEEP_ALL: a full history refuses (and does not acknowledge) rather than replacing
            # what is not yet taken, so the publishers' acknowledgement flow control is exact.
            request = replace(request, history=History.KEEP_ALL)
        holder: list[object] = []
        callback, batch = self._make_callback(tid, holder, clock=name == CLOCK_TOPIC)
        sub = self.node.create_subscription(msg_class, name, callback,  # type: ignore[arg-type]
                                            to_rclpy_qos(request), raw=True, callback_group=self._group())
        holder.append(sub)
        self.topics.attach(name, (sub, batch), time.monotonic())
        self.log.info(f"recording {name} [{type_name}] {request.reliability.value}/"
                      f"{request.durability.value}")

    def _make_callback(
        self, tid: int, holder: list[object], clock: bool = False
    ) -> tuple[Callable[[bytes, _Info], None], _Batch]:
        received = self.topics.received
        node_clock = system_clock()  # the log time of a recording without /clock
        dating = self.dating

        def on_batch(items: list[tuple[bytes, _Info]]) -> None:
            received[tid] += len(items)
            if clock:
                self._on_clock_batch(items)
            sources = [(int(info.get("source_timestamp") or 0), data)  # type: ignore[call-overload]
                       for data, info in items]
            self._put(dating.messages(tid, sources, node_clock.now().nanoseconds, time.monotonic()))

        def on_message(data: bytes, info: _Info) -> None:
            on_batch(_drain(holder, data, info))

        return on_message, on_batch

    # -- diagnostics ---------------------------------------------------------------------
    def dropped(self) -> int:
        """Messages dropped so far (full buffer, or full pending list before time was known)."""
        return self.buffer.stats().dropped + self.dating.pending_dropped

    def _publish_diagnostics(self) -> None:
        stats = self.buffer.stats()
        now = time.monotonic()
        received = self.topics.total_received
        rate = self._rate.update(now, received)
        counts = RecorderCounts(
            topics=len(self.topics.names), received=received, written=self.writer_loop.written,
            dropped=self.dropped(), buffer=stats, bytes_written=self.writer.bytes_written,
            time_source=self.dating.mode, file_name=self.writer.current_path.name)
        payload = diagnostic_status(self._own_name, self.config.output, counts, self.error, rate)
        status = DiagnosticStatus()
        status.name, status.hardware_id = payload.name, payload.hardware_id
        status.level, status.message = _LEVELS[payload.level], payload.message
        status.values = [KeyValue(key=k, value=v) for k, v in payload.values]
        array = DiagnosticArray()
        stamp_ns = (self.dating.clock_ns if self.dating.mode is TimeSource.SIM
                    else self.node.get_clock().now().nanoseconds)
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        array.status = [status]
        self._diag_pub.publish(array)

    # -- shutdown ------------------------------------------------------------------------
    def finish(self) -> int:
        """Stop receiving, drain the buffer, close the bag, log the totals; exit status."""
        # What DDS has already delivered to our subscriptions is recorded too (ticks first;
        # a bounded number of rounds: a publisher may still be sending).
        for sub, on_batch in self._sources():
            for _ in range(FINISH_ROUNDS):
                if not (items := take_all(sub, DRAIN_MAX)):
                    break
                on_batch(items)
        for sub, _ in self.topics.detach_all():
            self.node.destroy_subscription(sub)  # type: ignore[arg-type]
        self._clock_feeds.clear()  # nothing is taken any more
        self._put(self.dating.finish(time.monotonic()))
        self.buffer.close()
        self._thread.join()
        dropped = self.dropped()
        per_topic = dropped_per_topic(self.buffer.dropped_by_key, self.topics.names)
        try:
            metadata = self.writer.close(totals_metadata(dropped, self.topics.total_received))
        except BagError as exc:
            self._close_error = exc
            metadata = None
        if self.error is not None:
            self.log.error(f"recording failed: {self.error}")
        if metadata is not None:
            self.log.info(closed_line(self.config.output, metadata.message_count, len(metadata.topics),
                                      metadata.duration_ns, self.writer.bytes_written))
        if dropped:
            self.log.warn(dropped_line(dropped, per_topic))
        else:
            self.log.info(dropped_line(dropped, per_topic))
        return 1 if self.error is not None else 0


def _drain(holder: list[object], data: bytes | None, info: _Info | None) -> list[tuple[bytes, _Info]]:
    """The message the executor took (if any) plus everything else queued on the subscription
    (up to :data:`DRAIN_MAX`): one executor wake-up per burst instead of one per message."""
    items: list[tuple[bytes, _Info]] = [] if data is None else [(data, info or {})]
    if holder:
        items += take_all(holder[0], DRAIN_MAX)
    return items


class RecorderNode(Node):
    """The recorder ROS 2 node: a :class:`Recorder` on a node of its own (the node-module
    convention of :mod:`vbi_ros.launch.single_process`: ``exit_status``, ``stopped_by``,
    ``finish``)."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.recorder = Recorder(self, load_config(self))

    def exit_status(self) -> int | None:
        """1 once the bag writer has failed (the run cannot be recorded); None while recording."""
        return 1 if self.recorder.failed.is_set() else None

    def stopped_by(self, signal_name: str | None) -> int:
        """A signal is the recorder's normal end: the bag is closed by :meth:`finish`."""
        self.get_logger().info(f"{signal_name or 'a signal'} received, closing the bag")  # type: ignore[no-untyped-call]
        return 0

    def finish(self) -> int:
        return self.recorder.finish()


def make_node(args: Sequence[str] | None = None, context: Any = None) -> RecorderNode:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return RecorderNode(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM (or the death of the launcher); the exit status."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
