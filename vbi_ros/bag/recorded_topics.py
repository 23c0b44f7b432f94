"""The recorder's topic bookkeeping, without ROS: which topics discovery subscribes to, the
bag topic id of each, what it has received, and which subscriptions to retire.

A topic gets a bag topic id (0, 1, ... in order of first subscription) once and keeps it: when
every publisher of a recorded topic has gone (a vehicle that left the bridge) its subscription
is retired after it is :attr:`RecordedTopics.orphan_after_s` s old, the topic becomes
*dormant*, and if publishers come back it is subscribed again under the same bag topic.
``/clock`` is never retired (the timeline needs every tick). A topic that cannot be recorded
(several types, an unknown type) is skipped for good, and reported once.

The subscriptions themselves are opaque *handles* here (whatever the node keeps per topic);
times are monotonic s, passed in by the caller, so the rules are tested in-process.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Generic, Protocol, TypeVar

from vbi_ros.bag.timesource import CLOCK_TOPIC
from vbi_ros.bag.topics import TopicFilter

H = TypeVar("H")


class Endpoint(Protocol):
    """What :func:`foreign` reads of a graph endpoint (rclpy's ``TopicEndpointInfo``)."""

    @property
    def node_name(self) -> str: ...

    @property
    def node_namespace(self) -> str: ...


E = TypeVar("E", bound=Endpoint)


def foreign(endpoints: Iterable[E], node_name: str, node_namespace: str) -> list[E]:
    """The endpoints not of the node ``node_namespace``/``node_name`` (the recorder's own
    ``/diagnostics`` publisher is not a reason to record ``/diagnostics``)."""
    return [e for e in endpoints if not (e.node_name == node_name and e.node_namespace == node_namespace)]


class RecordedTopics(Generic[H]):
    """See the module docstring. ``selection`` is the topic filter of the recording."""

    def __init__(self, selection: TopicFilter, orphan_after_s: float, clock_topic: str = CLOCK_TOPIC) -> None:
        self.selection = selection
        self.orphan_after_s = orphan_after_s
        self.clock_topic = clock_topic
        self.names: list[str] = []
        """Bag topic id -> topic name."""
        self.received: list[int] = []
        """Bag topic id -> messages received (the node's callbacks add to it)."""
        self.ids: dict[str, int] = {}
        self.dormant: set[str] = set()
        self.skipped: set[str] = set()
        self._live: dict[str, tuple[H, float]] = {}  # subscribed topic -> (handle, created at)

    @property
    def total_received(self) -> int:
        """Messages received on every topic."""
        return sum(self.received)

    def wanted(self, name: str) -> bool:
        """Whether discovery should subscribe to ``name`` (given publishers and one type):
        selected, not skipped, and not subscribed now (a dormant topic is wanted again)."""
        if (name in self.ids and name not in self.dormant) or name in self.skipped:
            return False
        return self.selection.matches(name)

    def skip(self, name: str) -> bool:
        """Never record ``name``; True the first time (report it then)."""
        if name in self.skipped:
            return False
        self.skipped.add(name)
        return True

    def register(self, name: str) -> tuple[int, bool]:
        """The bag topic id of ``name``, about to be subscribed, and whether it is new (its
        :class:`~vbi_ros.bag.writer.TopicSpec` must then go to the writer): a dormant topic
        keeps its id."""
        if name in self.dormant:
            self.dormant.discard(name)
            return self.ids[name], False
        tid = len(self.names)
        self.ids[name] = tid
        self.names.append(name)
        self.received.append(0)
        return tid, True

    def attach(self, name: str, handle: H, now: float) -> None:
        """``name`` is subscribed through ``handle`` since ``now``."""
        self._live[name] = (handle, now)

    def orphans(self, now: float, has_publishers: Callable[[str], bool]) -> list[tuple[str, H]]:
        """The subscribed topics to retire at ``now``: not ``/clock``, subscribed at least
        :attr:`orphan_after_s` s ago and without publishers (asked only of those old enough)."""
        return [(name, handle) for name, (handle, created) in list(self._live.items())
                if name != self.clock_topic and now - created >= self.orphan_after_s
                and not has_publishers(name)]

    def retire(self, name: str) -> None:
        """``name``'s subscription is gone: the topic is dormant until publishers return."""
        del self._live[name]
        self.dormant.add(name)

    def handles(self) -> list[H]:
        """The live subscriptions' handles, the recorded ``/clock`` first (ticks before the
        data they date), the others in order of subscription."""
        ordered = sorted(self._live.items(), key=lambda item: item[0] != self.clock_topic)
        return [handle for _, (handle, _) in ordered]

    def detach_all(self) -> list[H]:
        """Forget every live subscription (the recording ends); their handles, to destroy."""
        handles = [handle for handle, _ in self._live.values()]
        self._live.clear()
        return handles
