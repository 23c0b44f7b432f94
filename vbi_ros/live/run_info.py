"""A run's identity on a ROS domain: its run info, and the rules for other clock sources (no ROS).

Every bridge_solver publishes a latched *run info* (JSON, see :func:`run_info_payload`) with a
random ``run_id``. A run that receives the run info of another ``run_id``, or sees a second
``/clock`` publisher in the graph, shares its ROS domain with another run: the two would mix
their data and ``/clock`` would jump. Before t = 0 the run refuses to start
(:data:`REFUSED_STATUS`); once streaming it warns, goes on to its end and then exits
:data:`MIXED_STATUS`. A refused run stays until the other run has its run info
(:func:`conflict_noticed`), so both report the clash whichever discovered the other first.

Units: ``dt``, ``clock_period`` and ``publish_period`` in s of sim time, ``bridge_length`` in m,
``clock_epoch_ns`` in ns since the Unix epoch (UTC).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from vbi_ros.simtime import format_epoch

MAX_RUN_INFO_CHARS = 65_536
"""Characters of a received run info that are parsed (a longer one is cut, then fails to parse)."""
REFUSED_STATUS = 2
"""Exit status of a run refused before t = 0 beside another clock source."""
MIXED_STATUS = 1
"""Exit status of a run that streamed to its end beside another clock source."""

NodeName = tuple[str, str]
"""(namespace, name) of a node in the ROS graph."""


def run_info_payload(run_id: str, scenario: str, epoch_ns: int, dt: float, clock_period: float,
                     publish_period: float, bridge_length: float,
                     vehicle_topics: Mapping[str, str] | None = None) -> dict[str, object]:
    """The latched run info of a run (see the module docstring for units). ``vehicle_topics``
    are the catalogue's vehicle topic templates by kind (:mod:`vbi_ros.sensors.vehicle_streams`),
    so that a bag says where its vehicles' messages are, whatever catalogue reads it."""
    info: dict[str, object] = {
        "run_id": run_id, "scenario": scenario, "clock_epoch": format_epoch(epoch_ns),
        "clock_epoch_ns": epoch_ns, "dt": dt, "clock_period": clock_period,
        "publish_period": publish_period, "bridge_length": bridge_length,
        "stamps": "header stamps and /clock are clock_epoch + sim time; JSON times are sim seconds"}
    if vehicle_topics is not None:
        info["vehicle_topics"] = dict(vehicle_topics)
    return info


@dataclass
class OtherRuns:
    """The other runs whose run info this one received, as labels for the logs."""

    own_id: str
    labels: list[str] = field(default_factory=list)

    def receive(self, text: str) -> str | None:
        """A received run info message; the label of the run it names if that is another
        run's (None: ours, or not a run info). Each run is listed once."""
        try:
            info = json.loads(str(text)[:MAX_RUN_INFO_CHARS])
        except ValueError:
            return None
        if not isinstance(info, dict) or info.get("run_id") in (None, self.own_id):
            return None
        label = f"run {str(info.get('run_id'))[:8]} of {str(info.get('scenario'))[:60]}"
        if label not in self.labels:
            self.labels.append(label)
        return label


def other_clocks(other_runs: Iterable[str], clock_publishers: Sequence[NodeName]) -> list[str]:
    """Other clock sources: the runs whose run info was received (another bridge_solver, or a
    player replaying a bag of one), and the ``/clock`` publishers once the graph shows two —
    ours among them (another run's solver may have our very name). A publisher whose node is
    not named yet (``_UNKNOWN_``) is our own, just created."""
    found = list(other_runs)
    if len(clock_publishers) >= 2:
        found += sorted({f"{ns.rstrip('/')}/{name}" for ns, name in clock_publishers if "_UNKNOWN_" not in name})
    return found


def conflict_text(clock_topic: str, domain_id: str, others: Sequence[str]) -> str:
    """The error (before t = 0) or warning (after) that another clock source is on the domain."""
    return (f"another clock source publishes {clock_topic} on ROS_DOMAIN_ID {domain_id} "
            f"({', '.join(others)}): two runs on one domain mix their data; stop it or give this "
            "run a ROS_DOMAIN_ID of its own")


def conflict_noticed(clock_publishers: Iterable[NodeName], run_info_subscribers: Iterable[NodeName],
                     matched: int, all_acked: Callable[[], bool]) -> bool:
    """Whether the other run has our (latched) run info: the nodes of two clock sources
    subscribe to it (ours and theirs may share a name, so two such subscriptions are needed),
    our run info writer has matched at least two readers and ``all_acked()`` says every one
    acknowledged it (asked last: it talks to DDS). Seeing the other's subscription alone is not
    enough: a refused newcomer that left then could be gone before the other run's graph ever
    showed it."""
    clocks = set(clock_publishers)
    subscribers = [n for n in run_info_subscribers if n in clocks]
    return len(subscribers) >= 2 and matched >= 2 and all_acked()


def mixed_run_text(conflict: str) -> str:
    """The error at the end of a run that streamed beside another clock source."""
    return (f"the run finished beside another clock source ({conflict.split(' (')[0]}); "
            "its data may be mixed with that run's")
