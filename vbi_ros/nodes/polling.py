"""Subscriptions that are polled from a timer instead of woken per message.

rclpy's executors rebuild their wait set over every subscription, timer and QoS event
handler of a node at each wake-up; with a callback per message that costs far more than the
message (with bridge_solver streaming E01 into a recorder, RTF 24–27 with a callback per
arrival against 31–33 with the recorder polling every 10 ms, on 2 cores). A subscription
created in a :class:`PolledGroup` is never put in the executor's wait set (nor are its event
handlers): its owner takes everything queued with :func:`take_all` from a timer. Queued
messages wait in the subscription's history (``depth``), which must hold what arrives between
two polls.
"""

from __future__ import annotations

from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle

Taken = list[tuple[Any, dict[str, object]]]
"""(message or bytes for raw subscriptions, message info) pairs."""

TAKE_MAX = 10_000
"""Most messages :func:`take_all` takes from one subscription per call."""


class PolledGroup(CallbackGroup):
    """A callback group whose entities the executor never waits on or runs (their QoS event
    handlers neither: rclpy's incompatible-QoS warnings do not appear for them)."""

    def can_execute(self, entity: object) -> bool:
        return False

    def beginning_execution(self, entity: object) -> bool:
        return False

    def ending_execution(self, entity: object) -> None:
        return None


def take_all(subscription: Any, limit: int = TAKE_MAX) -> Taken:
    """Everything queued on ``subscription`` (at most ``limit``), oldest first; an empty list
    for a destroyed subscription."""
    items: Taken = []
    try:
        with subscription.handle:
            for _ in range(limit):
                got = subscription.handle.take_message(subscription.msg_type, subscription.raw)
                if got is None:
                    break
                items.append((got[0], got[1]))
    except InvalidHandle:  # destroyed subscription: keep what we have
        pass
    return items
