"""Which subscriber nodes to probe, and how they are paced (no ROS).

The ROS side (:class:`vbi_ros.nodes.consumers.ConsumerTracker`) observes the graph and sends
parameter-service probes; these rules say to whom:

* a *barrier* probe goes to every node in the graph that subscribes to one of the publisher's
  topics, has not answered a barrier of the current writer epoch and has no probe in flight
  (:func:`barrier_due`, :mod:`vbi_ros.live.gate`);
* *window* probes move each probed node's consumer window on (:func:`send_window_probes`,
  :mod:`vbi_ros.live.flow`);
* each node's pacing kind is the one it declared, best-effort subscribers are never waited for,
  and ``flow_control: acks`` paces everyone by acknowledgements only (:func:`consumer_kinds`);
* t = 0 considers every observed node but those without a parameter service, unless they were
  named as waited for (:func:`start_candidates`).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from typing import TypeVar

from vbi_ros.live.flow import ConsumerKind, ConsumerWindows
from vbi_ros.live.gate import Observation

T = TypeVar("T")


def barrier_due(observations: Mapping[str, Observation], epoch: int,
                in_flight: Callable[[str], int]) -> list[str]:
    """Nodes to send a barrier probe of ``epoch`` to (``in_flight(node)``: its probes unanswered)."""
    return [key for key, obs in observations.items()
            if obs.present and obs.topics and obs.barrier_epoch < epoch and in_flight(key) == 0]


def send_window_probes(windows: ConsumerWindows, probe: Callable[[str], bool]) -> int:
    """Send the probes the consumer windows want; ``probe(node)`` sends one and says whether it
    could (a node whose service is not reachable yet gets no more now). Returns those sent."""
    sent = 0
    for name, n in windows.probes_wanted().items():
        for _ in range(n):
            if not probe(name):
                break
            windows.probe_sent(name)
            sent += 1
    return sent


def consumer_kinds(declared: Mapping[str, ConsumerKind], reliable: Collection[str],
                   best_effort: Collection[str], acks_only: bool) -> dict[str, ConsumerKind]:
    """Pacing kinds of the subscriber nodes: as ``declared`` (or found unprobeable), best-effort
    subscribers as such unless declared; with ``acks_only`` every ``reliable`` one is ACKED."""
    if acks_only:
        return dict.fromkeys(reliable, ConsumerKind.ACKED)
    kinds = dict(declared)
    for key in best_effort:
        kinds.setdefault(key, ConsumerKind.BEST_EFFORT)
    return kinds


def start_candidates(observations: Mapping[str, T], kinds: Mapping[str, ConsumerKind],
                     waited: Collection[str]) -> dict[str, T]:
    """The observed nodes t = 0 waits for: nodes without a parameter service cannot answer a
    barrier, so they are left out (and started without, warned), unless named in ``waited``."""
    unprobeable = {k for k, kind in kinds.items() if kind is ConsumerKind.UNPROBEABLE}
    return {k: o for k, o in observations.items() if k not in unprobeable or k in waited}
