"""``use_sim_time`` at a bounded cost: the node clock follows ``/clock`` from a polled subscription.

rclpy's time source runs a callback for every ``/clock`` message. The bridge solver ticks every
10 ms of sim time, so at 20× real time a node with ``use_sim_time`` would spend a third of a
core on ticks it mostly overwrites. :func:`poll_sim_time` keeps rclpy's semantics — the node
clock, its sim-time timers and its log stamps follow ``/clock`` — but reads only the latest tick
every ``period_s`` of wall time (default 50 ms: each executor wake-up costs about a millisecond
of Python, and the vbi_ros nodes use their sim-time clock only for log and diagnostics stamps;
the recorder dates messages from its own tick timeline). A node without ``use_sim_time`` is
left alone.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from vbi_ros.bag.timesource import CLOCK_TOPIC, decode_clock
from vbi_ros.nodes.polling import PolledGroup, take_all
from vbi_ros.nodes.ros_support import wall_timer


def poll_sim_time(node: Node, period_s: float = 0.05) -> bool:
    """Replace the node's per-tick ``/clock`` callback by a poll every ``period_s`` wall
    seconds; False (nothing changed) when ``use_sim_time`` is off."""
    source: Any = getattr(node, "_time_source", None)
    if source is None or not source.ros_time_is_active:
        return False
    old = source._clock_sub  # noqa: SLF001 - rclpy's TimeSource keeps its subscription here
    if old is not None:
        node.destroy_subscription(old)
    sub = node.create_subscription(
        Clock, CLOCK_TOPIC, lambda _raw: None,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),  # type: ignore[no-untyped-call]
        raw=True, callback_group=PolledGroup())
    source._clock_sub = sub  # noqa: SLF001 - so that turning use_sim_time off destroys it

    def poll() -> None:
        items = take_all(sub, 1000)
        if not items:
            return
        try:
            ns = decode_clock(items[-1][0])
        except ValueError:
            return
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        source.clock_callback(msg)

    wall_timer(node, period_s, poll)
    return True
