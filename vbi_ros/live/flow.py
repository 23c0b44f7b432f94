"""Flow control of a live stream: publish no faster than every subscriber takes (no ROS).

Two mechanisms, both needed because DDS acknowledgements do not say what an application has
*taken*:

* **Acknowledgement windows** (:class:`AckWindows`). A reliable writer keeps its last 1000
  messages; before a topic has :attr:`AckWindows.window` messages in flight the publisher waits
  until every reliable reader has acknowledged them, so the writer's history never overflows.
  For a reader with ``KEEP_ALL`` history (the vbi_ros recorder) that is exact: such a reader
  refuses, and does not acknowledge, what it has no room for.
* **Consumer windows** (:class:`ConsumerWindows`). A ``KEEP_LAST`` reader (every plain
  ``create_subscription(Type, topic, cb, 10)``) acknowledges a message when it is queued and
  silently replaces the oldest queued one when a new one arrives and its depth is full. Its
  executor takes one message per subscription per wake-up, so the publisher learns how far it
  got by a round trip through the node's own executor: a request to the parameter service every
  ROS 2 node serves (``~/get_parameters``), answered on one of those wake-ups (a *probe*).
  Each answer means one more message taken per topic that had one waiting. The publisher keeps
  every probed node within :attr:`ConsumerWindows.window` unconfirmed messages per topic — far
  below the default depth of 10 — and sends probes to move the window on.

A node that takes whole queues (``KEEP_ALL``, polled) may declare the parameter
``vbi_ros.flow_control: acks``; it is then paced by acknowledgements only (cheaper).
Best-effort readers are never waited for (they asked not to be); they are counted.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import Enum


class ConsumerKind(Enum):
    """How a subscribing node is paced."""

    PROBED = "probed"          #: unconfirmed messages bounded through parameter-service probes
    ACKED = "acked"            #: declared ``vbi_ros.flow_control: acks``: acknowledgements suffice
    UNPROBEABLE = "unprobeable"  #: no parameter service answers: acknowledgements only, with a warning
    BEST_EFFORT = "best_effort"  #: only best-effort subscriptions: never waited for


FLOW_CONTROL_PARAMETER = "vbi_ros.flow_control"
"""Parameter a consumer node may declare (value ``acks``) to be paced by acknowledgements only."""
SUBSCRIBES_PARAMETER = "vbi_ros.subscribes"
"""Parameter a consumer may declare (value ``all``): it subscribes to every topic published, so
a start or a joining vehicle waits until it does."""


@dataclass
class AckWindows:
    """Messages per topic published since every reader last acknowledged them."""

    window: int = 400
    _unacked: dict[str, int] = field(default_factory=dict)

    def would_overflow(self, counts: Mapping[str, int]) -> list[str]:
        """Topics that must be acknowledged before ``counts`` more messages go out."""
        return [t for t, n in counts.items() if n and self._unacked.get(t, 0) + n > self.window
                and self._unacked.get(t, 0) > 0]

    def sent(self, counts: Mapping[str, int]) -> None:
        for t, n in counts.items():
            self._unacked[t] = self._unacked.get(t, 0) + n

    def acknowledged(self, topic: str) -> None:
        self._unacked[topic] = 0

    def pending(self) -> list[str]:
        """Topics with unacknowledged messages."""
        return [t for t, n in self._unacked.items() if n]

    def forget(self, topic: str) -> None:
        self._unacked.pop(topic, None)


@dataclass
class Consumer:
    """One probed subscriber node: its topics and the state of its window."""

    name: str
    topics: frozenset[str] = frozenset()
    kind: ConsumerKind = ConsumerKind.PROBED
    pending: dict[str, int] = field(default_factory=dict)  #: per topic: sent, not known to be taken
    in_flight: int = 0     #: probes sent and not yet answered
    answered: int = 0      #: probes answered so far
    timeouts: int = 0      #: probes that were never answered
    waited: int = 0        #: release steps this consumer held back

    @property
    def unconfirmed(self) -> int:
        """The most messages of one topic sent and not yet known to be taken."""
        return max(self.pending.values(), default=0)


@dataclass
class ConsumerWindows:
    """Per-node windows of unconfirmed messages (see the module docstring)."""

    window: int = 4
    max_in_flight: int = 4
    consumers: dict[str, Consumer] = field(default_factory=dict)

    def update(self, topics_by_node: Mapping[str, Iterable[str]],
               kinds: Mapping[str, ConsumerKind] | None = None) -> None:
        """Set the subscribing nodes and their topics (from the ROS graph); nodes that are gone
        are dropped, new ones start with an empty window."""
        kinds = kinds or {}
        for name in list(self.consumers):
            if name not in topics_by_node:
                del self.consumers[name]
        for name, topics in topics_by_node.items():
            c = self.consumers.get(name)
            if c is None:
                c = self.consumers[name] = Consumer(name)
            c.topics = frozenset(topics)
            c.pending = {t: n for t, n in c.pending.items() if t in c.topics}
            if name in kinds:
                c.kind = kinds[name]

    def set_kind(self, name: str, kind: ConsumerKind) -> None:
        c = self.consumers.get(name)
        if c is not None:
            c.kind = kind
            if kind is not ConsumerKind.PROBED:
                c.pending.clear()

    def blocking(self, counts: Mapping[str, int]) -> list[str]:
        """Probed nodes whose window cannot take ``counts`` (messages per topic) now. A step
        larger than the window goes out once the node has confirmed that topic's backlog."""
        out = []
        for c in self.consumers.values():
            if c.kind is not ConsumerKind.PROBED:
                continue
            for t, n in counts.items():
                have = c.pending.get(t, 0)
                if n and t in c.topics and have > 0 and have + n > self.window:
                    out.append(c.name)
                    break
        return out

    def room(self, topics: Iterable[str]) -> dict[str, int]:
        """Per topic of ``topics`` that a probed node reads: how many more messages may go out
        there now without any such node having more than :attr:`window` unconfirmed (0 when one
        is at or over it). Topics no probed node reads are left out."""
        out: dict[str, int] = {}
        for c in self.consumers.values():
            if c.kind is not ConsumerKind.PROBED:
                continue
            for t in topics:
                if t in c.topics:
                    free = max(0, self.window - c.pending.get(t, 0))
                    out[t] = min(out.get(t, free), free)
        return out

    def sent(self, counts: Mapping[str, int]) -> None:
        """Record published messages (per topic)."""
        for c in self.consumers.values():
            if c.kind is ConsumerKind.PROBED:
                for t, n in counts.items():
                    if n and t in c.topics:
                        c.pending[t] = c.pending.get(t, 0) + n

    def probes_wanted(self) -> dict[str, int]:
        """Probes to send now, per node: enough to confirm what is unconfirmed, at most
        :attr:`max_in_flight` outstanding."""
        out = {}
        for c in self.consumers.values():
            if c.kind is not ConsumerKind.PROBED:
                continue
            want = min(c.unconfirmed, self.max_in_flight) - c.in_flight
            if want > 0:
                out[c.name] = want
        return out

    def probe_sent(self, name: str) -> None:
        c = self.consumers.get(name)
        if c is not None:
            c.in_flight += 1

    def answered(self, name: str) -> None:
        """A probe answer: the node's executor ran once more, taking one message per topic."""
        c = self.consumers.get(name)
        if c is None:
            return
        c.in_flight = max(0, c.in_flight - 1)
        c.answered += 1
        for t, n in list(c.pending.items()):
            if n <= 1:
                del c.pending[t]
            else:
                c.pending[t] = n - 1

    def timed_out(self, name: str) -> None:
        """A probe never answered (lost request or reply): send another one."""
        c = self.consumers.get(name)
        if c is not None:
            c.in_flight = max(0, c.in_flight - 1)
            c.timeouts += 1

    def held(self, names: Iterable[str]) -> None:
        for name in names:
            c = self.consumers.get(name)
            if c is not None:
                c.waited += 1

    def release(self, name: str) -> None:
        """Stop pacing to a node that does not answer (it keeps its subscriptions)."""
        self.set_kind(name, ConsumerKind.UNPROBEABLE)
