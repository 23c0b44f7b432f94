"""When a live stream may start, and when a joining vehicle's streams may begin (no ROS).

A publisher that counts a reader as matched may still be unknown to that reader: DDS
discovery runs both ways, and a volatile reader drops what arrives from a writer it has not
matched yet (seen here as a listener missing the first 1.15 s of a replay). The gate therefore
waits for evidence from the reader's side: a *barrier*. The publisher creates a service client
after all its writers and calls the reader node's parameter service. A node's participant
learns of remote endpoints in the order they were announced (one reliable, ordered discovery
stream), and it can only accept the request once it knows the client's request writer, so an
answer proves the node also knows — and has matched — every writer created before that
client. Each batch of new writers (a vehicle's topics) starts a new barrier *epoch*.

:class:`StartGate` holds sim time t = 0 until, for every node waited for by name:

* the node is in the ROS graph and subscribes to at least one of the publisher's topics;
* every such subscription is matched by the publisher's writer;
* it has answered a barrier of the current epoch;
* its subscriptions have not changed for ``settle_s`` (a node that subscribes to topics as it
  discovers them, e.g. one per timer tick, has finished doing so), and, when it declared
  ``vbi_ros.subscribes: all`` (the recorder), it subscribes to every topic;

and every other node already subscribed has answered a barrier too. :meth:`StartGate.join_blockers`
holds a vehicle's first samples until each waited-for node that follows vehicles (subscribes to
that kind of topic of another vehicle or of this one, or to everything) subscribes to the new
vehicle's topic of that kind, is matched on it and has answered a barrier of the vehicle's epoch.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Observation:
    """What the publisher knows of one subscriber node."""

    present: bool
    topics: frozenset[str] = frozenset()      #: the publisher's topics it subscribes to
    unmatched: frozenset[str] = frozenset()   #: of those, topics whose writer has not matched it
    barrier_epoch: int = -1                   #: newest writer epoch it has confirmed
    subscribes_all: bool = False              #: declared ``vbi_ros.subscribes: all``


def node_key(name: str) -> str:
    """A node name as a fully qualified key: ``recorder`` -> ``/recorder``."""
    text = name.strip()
    return text if text.startswith("/") else "/" + text


@dataclass
class StartGate:
    """The start and join conditions (see the module docstring)."""

    waited: Sequence[str]
    settle_s: float = 0.5
    _seen: dict[str, tuple[frozenset[str], float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.waited = tuple(node_key(n) for n in self.waited)

    def observe(self, name: str, obs: Observation, now: float) -> None:
        """Record a node's subscriptions; a change restarts its settle time."""
        key = node_key(name)
        previous = self._seen.get(key)
        if previous is None or previous[0] != obs.topics:
            self._seen[key] = (obs.topics, now)

    def _settled(self, key: str, now: float) -> bool:
        seen = self._seen.get(key)
        return seen is not None and now - seen[1] >= self.settle_s

    def start_blockers(self, observations: Mapping[str, Observation], topics: Iterable[str],
                       epoch: int, now: float) -> list[str]:
        """Why t = 0 cannot start yet (empty: it can). ``observations`` covers the waited-for
        nodes and every node subscribed to the publisher; ``topics`` are all its topics;
        ``epoch`` is the current barrier epoch."""
        every = frozenset(topics)
        out = []
        for key in self.waited:
            obs = observations.get(key)
            if obs is None or not obs.present:
                out.append(f"{key}: not in the ROS graph yet")
                continue
            if not obs.topics:
                out.append(f"{key}: subscribes to none of the topics yet")
                continue
            if obs.subscribes_all and not every <= obs.topics:
                missing = sorted(every - obs.topics)
                out.append(f"{key}: not yet subscribed to {len(missing)} topics ({missing[0]}, ...)")
                continue
            if obs.unmatched:
                out.append(f"{key}: {sorted(obs.unmatched)[0]} not matched yet")
                continue
            if obs.barrier_epoch < epoch:
                out.append(f"{key}: has not answered the discovery barrier yet")
                continue
            if not self._settled(key, now):
                out.append(f"{key}: its subscriptions changed less than {self.settle_s:g} s ago")
        for key, obs in observations.items():
            if key in self.waited or not obs.present or not obs.topics:
                continue
            if obs.unmatched:
                out.append(f"{key}: {sorted(obs.unmatched)[0]} not matched yet")
            elif obs.barrier_epoch < epoch:
                out.append(f"{key}: has not answered the discovery barrier yet")
        return out

    def join_blockers(self, vehicle: str, vehicle_topics: Mapping[str, Mapping[str, str]],
                      observations: Mapping[str, Observation], epoch: int) -> list[str]:
        """Why ``vehicle``'s first samples cannot go out yet. ``vehicle_topics`` maps every
        known vehicle to its topics by kind (``imu``, ``vehicle_state``...); ``epoch`` is the
        barrier epoch in which the vehicle's writers were created."""
        own = vehicle_topics.get(vehicle, {})
        out = []
        for key in self.waited:
            obs = observations.get(key)
            if obs is None or not obs.present:
                continue
            for kind, topic in own.items():
                follows = obs.subscribes_all or topic in obs.topics or any(
                    other != vehicle and t.get(kind) in obs.topics for other, t in vehicle_topics.items())
                if not follows:
                    continue
                if topic not in obs.topics:
                    out.append(f"{key}: not yet subscribed to {topic}")
                elif topic in obs.unmatched:
                    out.append(f"{key}: {topic} not matched yet")
                elif obs.barrier_epoch < epoch:
                    out.append(f"{key}: has not answered the discovery barrier for {vehicle} yet")
        return out
