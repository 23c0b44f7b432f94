"""Player node: publish a bag's recorded bytes in log-time order, with ``/clock``.

Plays bags of ``vbi-ros record`` and of rosbag2 itself (a bag folder or a bare ``.mcap``).
Each topic is re-published with the QoS its publishers offered when recorded (rosbag2's
adaptation rule), at ``rate`` times real time from ``start_offset`` s into the bag, optionally
in a ``loop``. ``/clock`` is synthesised at ``clock_rate`` Hz from the bag time (``clock: auto``
does so only if the bag has no ``/clock`` topic of its own; ``on`` always, replacing the
recorded one; ``off`` never). Remap topics with ROS remapping rules (``-r /a:=/b``).

Pause/resume: publish ``std_msgs/Bool`` on ``~/pause`` (true pauses, false resumes), or press
space on a terminal (``q`` stops). A progress line goes to stderr on a terminal. A corrupt or
truncated bag is rejected before playback with a hint to run ``vbi-ros bag recover``; a chunk
that cannot be decoded and topics whose type is not installed are skipped with a warning.

Exit status (:mod:`vbi_ros.bag.playback_end`): 0 when the bag was played to its end, 128 + N
when signal N stopped it before, 1 if playback failed or skipped damaged chunks, 2 for a bad
parameter or bag.

Run: ``python -m vbi_ros.nodes.player --ros-args -p bag:=BAG`` or ``vbi-ros play BAG`` (like
every node, through :func:`~vbi_ros.nodes.standalone.run_standalone`).
"""

from __future__ import annotations

import os
import select
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any, TextIO

import vbi_ros.nodes  # noqa: F401 - localhost discovery before rclpy

# isort: split

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool

from vbi_ros.bag.errors import BagError
from vbi_ros.bag.playback_end import PlaybackEnd, playback_end
from vbi_ros.bag.playclock import PlaybackClock
from vbi_ros.bag.qos import Reliability, adapt_offer_to_recorded
from vbi_ros.bag.reader import BagReader
from vbi_ros.bag.timesource import CLOCK_TOPIC
from vbi_ros.bag.topics import TopicFilter
from vbi_ros.nodes.consumers import ThreadedPacer
from vbi_ros.nodes.ros_support import (
    declare_bool,
    declare_choice,
    declare_float,
    declare_str,
    declare_str_list,
    import_message_type,
    to_rclpy_qos,
    wall_timer,
)
from vbi_ros.nodes.standalone import run_standalone
from vbi_ros.simtime import to_ns

NODE_NAME = "player"
AUTO_DELAY_S = 0.5
"""Default ``delay``: wall s to discover the subscribers already running ..."""
AUTO_DISCOVER_S = 3.5
"""... and, while none has been found (and ``delay`` > 0), up to this long: a running
participant may only announce itself every 3 s (Fast DDS's period)."""
START_DELAY_S = 0.001
"""Wall s from the node's construction to the start of playback (at the executor's first turn)."""
FINISH_WAIT_S = 5.0
"""Longest wall wait for the playback thread once asked to stop (its last acknowledgement
wait, ``wait_acked``, included)."""


class ClockMode(Enum):
    """Whether the player synthesises ``/clock``."""

    AUTO = "auto"
    ON = "on"
    OFF = "off"


class ProgressMode(Enum):
    """Whether a progress line is printed."""

    AUTO = "auto"
    """Only when stderr is a terminal."""
    ON = "on"
    OFF = "off"


@dataclass(frozen=True)
class PlayerConfig:
    """Validated player parameters."""

    bag: Path
    rate: float
    start_offset_s: float
    loop: bool
    topics: TopicFilter
    clock: ClockMode
    clock_rate_hz: float
    delay_s: float
    start_paused: bool
    progress: ProgressMode
    keyboard: bool
    wait_acked_s: float
    wait_for: tuple[str, ...] = ()
    wait_for_settle_s: float = 0.5
    paced: bool = True


def _enum(cls: type[ClockMode] | type[ProgressMode], name: str, value: str) -> Any:
    try:
        return cls(value.strip().lower())
    except ValueError:
        raise BagError(
            f"parameter {name} = {value!r}: one of {', '.join(m.value for m in cls)}"
        ) from None


def load_config(node: Node) -> PlayerConfig:
    """Declare every parameter with its type and validate it."""
    bag = declare_str(node, "bag", "", "bag folder or .mcap file to play")
    if not bag:
        raise BagError("parameter bag = '': the bag to play is required")
    return PlayerConfig(
        bag=Path(bag),
        rate=declare_float(node, "rate", 1.0, "playback speed factor", strictly_positive=True),
        start_offset_s=declare_float(node, "start_offset", 0.0, "start this many s into the bag"),
        loop=declare_bool(node, "loop", False, "restart at the end"),
        topics=TopicFilter.build(
            declare_str_list(node, "topics", "topics to play (default: all)"),
            declare_str(node, "regex", "", "play topics matching this regular expression"),
            declare_str_list(node, "exclude_topics", "topics not to play"),
            declare_str(node, "exclude_regex", "", "do not play topics matching this"),
            include_hidden=True,
        ),
        clock=_enum(ClockMode, "clock",
                    declare_choice(node, "clock", "auto", "synthesise /clock: auto, on, off")),
        clock_rate_hz=declare_float(node, "clock_rate", 100.0, "/clock rate, Hz",
                                    strictly_positive=True),
        delay_s=declare_float(node, "delay", -1.0, "wall s to discover running subscribers before "
                              "playing (each is then confirmed by a barrier); < 0: auto", minimum=-1.0),
        start_paused=declare_bool(node, "start_paused", False, "start paused"),
        progress=_enum(ProgressMode, "progress",
                       declare_choice(node, "progress", "auto", "progress line: auto, on, off")),
        keyboard=declare_bool(node, "keyboard", True, "space pauses, q quits (on a terminal)"),
        wait_acked_s=declare_float(node, "wait_acked", 1.0,
                                   "at the end, wait up to this long for reliable delivery"),
        wait_for=tuple(declare_str_list(node, "wait_for", "nodes whose subscriptions playback waits for")),
        wait_for_settle_s=declare_float(node, "wait_for_settle", 0.5,
                                        "s a waited-for node's subscriptions must stay unchanged"),
        paced=_flow(declare_str(node, "flow_control", "subscribers",
                                "subscribers (never faster than any subscriber takes) or acks")),
    )


def _flow(value: str) -> bool:
    text = value.strip().lower()
    if text not in ("subscribers", "acks"):
        raise BagError(f"parameter flow_control = {value!r}: one of subscribers, acks")
    return text == "subscribers"


class Player:
    """Playback of one bag through a node."""

    def __init__(self, node: Node, config: PlayerConfig, reader: BagReader) -> None:
        self.node = node
        self.config = config
        self.reader = reader
        self.log = node.get_logger()  # type: ignore[no-untyped-call]
        self.done = threading.Event()
        self.stop = threading.Event()
        self.clock = PlaybackClock(config.rate)
        if config.start_paused:
            self.clock.pause()
        self.published = 0
        self.skipped = 0
        self.completed = False  #: played to the end of the bag
        self.failed = False     #: playback raised
        self._publishers: dict[str, Publisher] = {}
        self._reliable: list[Publisher] = []
        has_clock_topic = any(t.name == CLOCK_TOPIC and config.topics.matches(t.name)
                              for t in reader.topics)
        self.synth_clock = config.clock == ClockMode.ON or (
            config.clock == ClockMode.AUTO and not has_clock_topic
        )
        for topic in reader.topics:
            if not config.topics.matches(topic.name):
                continue
            if topic.name == CLOCK_TOPIC and self.synth_clock:
                continue  # replaced by the synthesised clock
            if topic.serialization_format != "cdr":
                self.log.warn(f"skipping {topic.name}: serialization '{topic.serialization_format}'")
                continue
            try:
                msg_class = import_message_type(topic.type)
            except BagError as exc:
                self.log.warn(f"skipping {topic.name}: {exc}")
                continue
            profile = adapt_offer_to_recorded(topic.offered_qos)
            pub = node.create_publisher(msg_class, topic.name, to_rclpy_qos(profile))
            self._publishers[topic.name] = pub
            if profile.reliability == Reliability.RELIABLE:
                self._reliable.append(pub)
        self._clock_pub: Publisher | None = None
        if self.synth_clock:
            self._clock_pub = node.create_publisher(
                Clock, CLOCK_TOPIC,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),  # type: ignore[no-untyped-call]
            )
        node.create_subscription(Bool, "~/pause", self._on_pause, 10)
        # Start gate and flow control: playback starts once the subscribers (those already
        # running, found within ``delay``, and the ``wait_for`` nodes) have matched every
        # topic, and never publishes faster than a KEEP_LAST subscriber takes.
        topics = dict(self._publishers)
        if self._clock_pub is not None:
            topics[CLOCK_TOPIC] = self._clock_pub
        delay = AUTO_DELAY_S if config.delay_s < 0 else config.delay_s
        self.pacer = ThreadedPacer(node, topics, config.wait_for, config.wait_for_settle_s,
                                   delay_s=delay, paced=config.paced, clock_topic=CLOCK_TOPIC,
                                   discover_s=AUTO_DISCOVER_S if delay > 0 else 0.0)
        self.start_ns = reader.start_ns
        self.end_ns = reader.end_ns
        self.base_ns = self.start_ns + to_ns(config.start_offset_s)
        if self.base_ns > self.end_ns and reader.message_count:
            raise BagError(
                f"parameter start_offset = {config.start_offset_s}: beyond the bag's "
                f"{(self.end_ns - self.start_ns) / 1e9:.3f} s"
            )
        self._progress_stream: TextIO | None = None
        if config.progress == ProgressMode.ON or (
            config.progress == ProgressMode.AUTO and sys.stderr.isatty()
        ):
            self._progress_stream = sys.stderr
        self._thread = threading.Thread(target=self._run, name="bag-player", daemon=True)
        self._keyboard: threading.Thread | None = None
        self._next_clock = 0.0
        self._next_progress = 0.0
        if config.keyboard and sys.stdin.isatty():
            self._keyboard = threading.Thread(target=self._read_keys, name="keys", daemon=True)

    # -- control ---------------------------------------------------------------------------
    def _on_pause(self, msg: Bool) -> None:
        if msg.data:
            self.clock.pause()
        else:
            self.clock.resume()
        self.log.info("paused" if self.clock.paused else "resumed")

    def _read_keys(self) -> None:
        import termios
        import tty

        fd = sys.stdin.fileno()
        saved = termios.tcgetattr(fd)
        try:
            tty.setcbreak(fd)
            while not self.done.is_set():
                ready, _, _ = select.select([fd], [], [], 0.2)
                if not ready:
                    continue
                key = os.read(fd, 1)
                if key == b" ":
                    self.clock.toggle()
                elif key in (b"q", b"Q"):
                    self.stop.set()
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)

    def start(self) -> None:
        """Start playback (and keyboard) threads."""
        self._thread.start()
        if self._keyboard is not None:
            self._keyboard.start()

    # -- playback ------------------------------------------------------------------------
    def _publish_clock(self, ns: int) -> None:
        if self._clock_pub is not None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(max(ns, 0), 1_000_000_000)
            self._clock_pub.publish(msg)

    def _show_progress(self, bag_ns: int, final: bool = False) -> None:
        stream = self._progress_stream
        if stream is None:
            return
        total = max(self.end_ns - self.start_ns, 1)
        elapsed = min(max(bag_ns - self.start_ns, 0), total)
        state = "PAUSED " if self.clock.paused else "PLAYING"
        line = (f"[{state}] {elapsed / 1e9:9.3f} / {total / 1e9:.3f} s "
                f"({100.0 * elapsed / total:5.1f} %)  x{self.config.rate:g}  "
                f"{self.published} msgs")
        if stream.isatty():
            stream.write("\r" + line + ("\n" if final else ""))
        else:
            stream.write(line + "\n")
        stream.flush()

    def _wait_until(self, target_ns: int) -> bool:
        """Sleep until bag time ``target_ns``, publishing /clock; False if stopped."""
        clock_period = 1.0 / self.config.clock_rate_hz
        progress_period = 0.25 if (self._progress_stream and self._progress_stream.isatty()) else 1.0
        while True:
            if self.stop.is_set():
                return False
            now = time.monotonic()
            if self.synth_clock and now >= self._next_clock:
                self._publish_clock(min(self.clock.bag_now(), max(target_ns, self.base_ns)))
                self._next_clock = now + clock_period
            if now >= self._next_progress:
                self._show_progress(self.clock.bag_now())
                self._next_progress = now + progress_period
            remaining = self.clock.wall_until(target_ns)
            if remaining <= 0:
                return True
            wake = min(remaining, 0.05)
            if self.synth_clock:
                wake = min(wake, max(self._next_clock - now, 0.0))
            time.sleep(max(wake, 0.0))

    def _run(self) -> None:
        try:
            self._play()
            self.completed = not self.stop.is_set()
        except Exception as exc:  # noqa: BLE001 - report, never leave the node hanging
            self.failed = True
            self.log.error(f"playback failed: {type(exc).__name__}: {exc}")
        finally:
            self.done.set()

    def _warn(self, text: str) -> None:
        self.skipped += 1
        self.log.warn(text)

    def _play(self) -> None:
        wanted = list(self._publishers)
        self._next_clock = 0.0
        self._next_progress = 0.0
        first = True
        next_log = time.monotonic() + 5.0

        def stopped() -> bool:
            nonlocal next_log
            if time.monotonic() >= next_log:
                next_log = time.monotonic() + 5.0
                self.log.info(f"waiting before playback: {self.pacer.waiting}")
            return self.stop.is_set()

        if not self.pacer.wait_ready(stopped):
            return
        while not self.stop.is_set():
            wall0 = time.monotonic()
            self.clock.reset(self.base_ns, wall0)
            if first and self.synth_clock:
                self._publish_clock(self.base_ns)
            first = False
            for message in self.reader.messages(wanted, self.base_ns, self._warn):
                if not self._wait_until(message.log_time_ns):
                    break
                if self.pacer.admit(message.topic, self.stop.is_set) and not self.clock.paused:
                    # Held for a subscriber: resume the bag's timing from here.
                    self.clock.reset(message.log_time_ns, time.monotonic())
                self._publishers[message.topic].publish(message.data)
                self.published += 1
            if not self.config.loop or self.stop.is_set():
                break
        if self.synth_clock and not self.stop.is_set():
            self._publish_clock(self.end_ns)
        self._show_progress(self.clock.bag_now() if self.stop.is_set() else self.end_ns, final=True)
        deadline = Duration(seconds=self.config.wait_acked_s)
        for pub in self._reliable:
            try:
                pub.wait_for_all_acked(deadline)
            except Exception:  # noqa: BLE001 - best effort only
                pass


class PlayerNode(Node):
    """The player ROS 2 node: a :class:`Player` of the bag of its ``bag`` parameter on a node of
    its own (the node-module convention of :mod:`vbi_ros.launch.single_process`:
    ``exit_status``, ``stopped_by``, ``finish``). Playback starts at the first turn of the
    executor, once the node is built and a signal asks it to stop rather than interrupting."""

    def __init__(self, name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.reader: BagReader | None = None
        try:
            self.config = load_config(self)
            self.reader = BagReader(self.config.bag)
            self.player = Player(self, self.config, self.reader)
        except BaseException:  # a bad parameter or bag, or a signal while starting
            self.destroy_node()
            raise
        self._signal: str | None = None
        self._started = False
        self._starter = wall_timer(self, START_DELAY_S, self._start)

    def _start(self) -> None:
        self._starter.cancel()
        if self._started:
            return
        self._started = True
        reader, config = self.player.reader, self.config
        self.get_logger().info(  # type: ignore[no-untyped-call]
            f"playing {config.bag}: {reader.message_count} messages, "
            f"{(reader.end_ns - reader.start_ns) / 1e9:.3f} s at x{config.rate:g}"
            + (", synthesising /clock" if self.player.synth_clock else "")
        )
        self.player.start()

    def _end(self) -> PlaybackEnd:
        reader = self.player.reader
        return playback_end(failed=self.player.failed, damaged_chunks=reader.damaged_chunks,
                            skipped_messages=reader.skipped_messages, completed=self.player.completed,
                            loop=self.config.loop, stopped_by=self._signal)

    def exit_status(self) -> int | None:
        """None while playing; once the replay has ended by itself, its status
        (:mod:`vbi_ros.bag.playback_end`)."""
        return self._end().status if self.player.done.is_set() else None

    def stopped_by(self, signal_name: str | None) -> int:
        """Stop the replay; whether it was cut short is judged by :meth:`finish`."""
        self._signal = signal_name or ""
        self.player.stop.set()
        return 0

    def finish(self) -> int:
        """Stop (if still playing), wait for the playback thread, log the totals; the status."""
        player = self.player
        player.stop.set()
        if self._started:
            player.done.wait(timeout=FINISH_WAIT_S)
        log = self.get_logger()  # type: ignore[no-untyped-call]
        log.info(f"published {player.published} messages"
                 + (f", {player.skipped} warnings" if player.skipped else ""))
        end = self._end()
        if end.error is not None:
            log.error(end.error)
        if end.warning is not None:
            log.warn(end.warning)
        return end.status

    def _close(self) -> None:
        if self.reader is not None:
            self.reader.close()
            self.reader = None

    def destroy_node(self) -> None:
        """Close the bag too."""
        self._close()
        super().destroy_node()  # type: ignore[no-untyped-call]


def make_node(args: Sequence[str] | None = None, context: Any = None) -> PlayerNode:
    """Build the node (rclpy initialised by the caller); ``args`` are its own ROS arguments."""
    return PlayerNode(cli_args=list(args) if args is not None else None, context=context)


def main(args: Sequence[str] | None = None) -> int:
    """Play a bag until it ends (or SIGINT/SIGTERM); returns the exit status: 0 when the bag
    was played to its end, 128 + N when signal N stopped it earlier, 1 if playback failed or
    skipped damaged chunks, 2 for a bad parameter or bag (:mod:`vbi_ros.bag.playback_end`)."""
    return run_standalone(make_node, args)


if __name__ == "__main__":
    # Through the package module, so that run_standalone labels errors "player" (it names the
    # module of make_node, which is "__main__" here).
    from vbi_ros.nodes import player

    sys.exit(player.main())
