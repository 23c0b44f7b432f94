"""The ROS side of start gating and flow control: who subscribes, and probes of their executors.

:class:`ConsumerTracker` reads the ROS graph for the publisher's topics (which nodes subscribe
to what, with which reliability, and whether the publisher's writers have matched them) and
talks to each subscribing node through its standard parameter service
(``<node>/get_parameters``, served by every rclpy and rclcpp node unless disabled). One call
does three jobs (:mod:`vbi_ros.live.gate`, :mod:`vbi_ros.live.flow`):

* its answer is a discovery *barrier*: the client is (re)created after the publisher's latest
  writers, so an answer proves the node has matched them;
* it reads the node's declared capabilities (``vbi_ros.flow_control``, ``vbi_ros.subscribes``);
* it is a *probe* of the node's executor for the consumer windows.

The decisions stay in the pure classes; this module only observes and sends.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy

from vbi_ros.live.flow import FLOW_CONTROL_PARAMETER, SUBSCRIBES_PARAMETER, ConsumerKind
from vbi_ros.live.gate import Observation, node_key
from vbi_ros.live.probes import barrier_due, consumer_kinds, send_window_probes, start_candidates

PROBE_TIMEOUT_S = 1.0
"""A probe not answered within this many wall seconds is counted lost (and sent again)."""
NO_SERVICE_S = 2.0
"""A node whose parameter service cannot be reached for this long is paced by acks only."""
UNRESPONSIVE_S = 10.0
"""A node that answers no probe for this long is no longer waited for (a warning says so)."""
_CAPABILITIES = [FLOW_CONTROL_PARAMETER, SUBSCRIBES_PARAMETER]


@dataclass
class _Probed:
    """Probe state of one node."""

    name: str
    client: Any = None
    client_epoch: int = -1
    barrier_epoch: int = -1
    kind: ConsumerKind | None = None      # from its declared capabilities (None: not known yet)
    subscribes_all: bool = False
    pending: dict[int, tuple[Any, float, Any]] = field(default_factory=dict)  # id -> (future, sent, client)
    last_answer: float = 0.0
    created: float = 0.0
    answers: int = 0
    unanswered_since: float | None = None  # first probe sent after the last answer
    old_clients: list[Any] = field(default_factory=list)


class ConsumerTracker:
    """Graph observations and parameter-service probes for a publishing node.

    ``publishers`` returns the node's stream publishers by topic (``/clock`` included);
    ``on_answer(name)`` is called in the executor when a probe is answered.
    """

    def __init__(self, node: Node, publishers: Callable[[], Mapping[str, Any]],
                 on_answer: Callable[[str], None], clock_topic: str = "/clock",
                 lock: Any = None) -> None:
        self.node = node
        # Held while an answer updates the state (another thread may send probes).
        self._lock = lock if lock is not None else contextlib.nullcontext()
        self._publishers = publishers
        self._on_answer = on_answer
        self._clock_topic = clock_topic
        self._own = node_key(f"{node.get_namespace().rstrip('/')}/{node.get_name()}")
        self.epoch = 0
        self._probed: dict[str, _Probed] = {}
        self._ids = 0
        self.observations: dict[str, Observation] = {}
        self.topics_by_node: dict[str, frozenset[str]] = {}
        self.best_effort: dict[str, frozenset[str]] = {}
        self.present: set[str] = set()
        self.probes_sent = 0
        self.probes_lost = 0

    # -- writers and barrier epochs -------------------------------------------------------
    def new_writers(self) -> int:
        """Call after creating writers: later barriers must cover them. Returns the epoch."""
        self.epoch += 1
        return self.epoch

    # -- graph ---------------------------------------------------------------------------
    def refresh(self, watched: Iterable[str] = ()) -> None:
        """Re-read the graph for every topic, and the presence of ``watched`` nodes."""
        names = self.node.get_node_names_and_namespaces()
        self.present = {node_key(f"{ns.rstrip('/')}/{n}") for n, ns in names}
        reliable: dict[str, set[str]] = {}
        effort: dict[str, set[str]] = {}
        unmatched: dict[str, set[str]] = {}
        for topic, pub in self._publishers().items():
            infos = self.node.get_subscriptions_info_by_topic(topic)
            matched = pub.get_subscription_count()
            for info in infos:
                key = node_key(f"{info.node_namespace.rstrip('/')}/{info.node_name}")
                if key == self._own or not info.node_name or info.node_name.startswith("_"):
                    continue
                target = reliable if info.qos_profile.reliability == ReliabilityPolicy.RELIABLE else effort
                target.setdefault(key, set()).add(topic)
                if matched < len(infos):
                    unmatched.setdefault(key, set()).add(topic)
        clock = self._clock_topic
        # A node is a consumer if it reads a stream topic; /clock alone (use_sim_time) is not.
        self.topics_by_node = {k: frozenset(v) for k, v in reliable.items() if v - {clock}}
        self.best_effort = {k: frozenset(v) for k, v in effort.items()
                            if v - {clock} and k not in self.topics_by_node}
        obs: dict[str, Observation] = {}
        for key in {*self.topics_by_node, *(node_key(w) for w in watched)}:
            p = self._probed.get(key)
            obs[key] = Observation(
                present=key in self.present,
                topics=self.topics_by_node.get(key, frozenset()) - {clock},
                unmatched=frozenset(unmatched.get(key, set())),
                barrier_epoch=p.barrier_epoch if p else -1,
                subscribes_all=bool(p and p.subscribes_all),
            )
        self.observations = obs

    def kinds(self) -> dict[str, ConsumerKind]:
        """Known pacing kinds of the consumer nodes (declared, or unprobeable)."""
        return {k: p.kind for k, p in self._probed.items() if p.kind is not None}

    # -- probes ---------------------------------------------------------------------------
    def _client(self, p: _Probed) -> Any:
        if p.client is None or p.client_epoch < self.epoch:
            if p.client is not None:
                p.old_clients.append(p.client)
            p.client = self.node.create_client(GetParameters, f"{p.name}/get_parameters")
            p.client_epoch = self.epoch
        return p.client

    def probe(self, name: str, now: float | None = None) -> bool:
        """Send one probe to ``name``; False if its parameter service is not reachable yet."""
        key = node_key(name)
        now = time.monotonic() if now is None else now
        p = self._probed.setdefault(key, _Probed(key, last_answer=now, created=now))
        client = self._client(p)
        if not client.service_is_ready():
            return False
        # The capabilities once; later probes ask for nothing (the cheapest answer).
        request = GetParameters.Request(names=_CAPABILITIES if p.kind is None else [])
        future = client.call_async(request)
        self._ids += 1
        ident = self._ids
        epoch = p.client_epoch
        p.pending[ident] = (future, now, client)
        if p.unanswered_since is None:
            p.unanswered_since = now
        future.add_done_callback(lambda f, k=key, i=ident, e=epoch: self._answered(k, i, e, f))
        self.probes_sent += 1
        return True

    def in_flight(self, name: str) -> int:
        p = self._probed.get(node_key(name))
        return len(p.pending) if p else 0

    def _answered(self, key: str, ident: int, epoch: int, future: Any) -> None:
        with self._lock:
            self._answered_locked(key, ident, epoch, future)

    def _answered_locked(self, key: str, ident: int, epoch: int, future: Any) -> None:
        p = self._probed.get(key)
        if p is None or p.pending.pop(ident, None) is None:
            return
        try:
            result = future.result()
        except Exception:  # noqa: BLE001 - a failed call is a lost probe
            self.probes_lost += 1
            return
        if result is None:
            return
        p.last_answer = time.monotonic()
        p.unanswered_since = None
        p.answers += 1
        p.barrier_epoch = max(p.barrier_epoch, epoch)
        values = list(getattr(result, "values", []))
        if len(values) == len(_CAPABILITIES):
            flow, subscribes = (_string_value(v).strip().lower() for v in values)
            p.kind = ConsumerKind.ACKED if flow == "acks" else ConsumerKind.PROBED
            p.subscribes_all = subscribes == "all"
        elif p.kind is ConsumerKind.UNPROBEABLE:
            p.kind = ConsumerKind.PROBED  # it answers after all
        self._drop_old_clients(p)
        self._on_answer(key)

    def expire(self, now: float) -> tuple[list[str], list[str]]:
        """Forget probes older than :data:`PROBE_TIMEOUT_S`. Returns (nodes that lost a probe,
        nodes that have answered nothing for :data:`UNRESPONSIVE_S`)."""
        lost, silent = [], []
        for key, p in self._probed.items():
            for ident, (future, sent, client) in list(p.pending.items()):
                if now - sent >= PROBE_TIMEOUT_S:
                    del p.pending[ident]
                    try:
                        client.remove_pending_request(future)
                    except Exception:  # noqa: BLE001 - already gone
                        pass
                    self.probes_lost += 1
                    lost.append(key)
            if p.kind is ConsumerKind.UNPROBEABLE or key not in self.topics_by_node:
                continue
            never = p.answers == 0 and now - p.created >= NO_SERVICE_S and not (
                p.client is not None and p.client.service_is_ready())
            waiting = p.unanswered_since is not None and now - p.unanswered_since >= UNRESPONSIVE_S
            if never or waiting:
                p.kind = ConsumerKind.UNPROBEABLE
                silent.append(key)
        return lost, silent

    def _drop_old_clients(self, p: _Probed) -> None:
        busy = {id(c) for _, _, c in p.pending.values()}
        keep = []
        for c in p.old_clients:
            if id(c) in busy:
                keep.append(c)
            else:
                self.node.destroy_client(c)
        p.old_clients = keep

    def forget_absent(self) -> None:
        """Drop the probe state (and clients) of nodes no longer in the graph."""
        for key in [k for k in self._probed if k not in self.present]:
            p = self._probed.pop(key)
            for c in [p.client, *p.old_clients]:
                if c is not None:
                    self.node.destroy_client(c)

    def answered_recently(self, name: str, now: float, within: float) -> bool:
        p = self._probed.get(node_key(name))
        return p is not None and now - p.last_answer <= within


def _string_value(value: Any) -> str:
    if getattr(value, "type", ParameterType.PARAMETER_NOT_SET) == ParameterType.PARAMETER_STRING:
        return str(value.string_value)
    return ""


class ThreadedPacer:
    """Start gate and consumer windows for a publisher that publishes from its own thread
    (the bag player): the executor thread observes the graph and handles probe answers, the
    publishing thread waits in :meth:`wait_ready` and :meth:`admit`.

    ``publishers`` maps topic -> publisher (``/clock`` included if published); ``waited``
    names the nodes to wait for; ``delay_s`` is the discovery window before the gate is
    evaluated (subscribers already running are found in it and then confirmed by a barrier).
    """

    def __init__(self, node: Node, publishers: Mapping[str, Any], waited: Iterable[str] = (),
                 settle_s: float = 0.5, delay_s: float = 0.5, paced: bool = True,
                 clock_topic: str = "/clock", discover_s: float = 0.0) -> None:
        import threading

        from vbi_ros.live.flow import ConsumerWindows
        from vbi_ros.live.gate import StartGate
        from vbi_ros.nodes.ros_support import wall_timer

        self._pubs = dict(publishers)
        self._clock_topic = clock_topic
        self.gate = StartGate(tuple(waited), settle_s)
        self.windows = ConsumerWindows(window=4, max_in_flight=4)
        self.node = node
        self._lock = threading.Condition()  # re-entrant (an RLock inside)
        self.tracker = ConsumerTracker(node, lambda: self._pubs, self._answered, clock_topic, self._lock)
        self._paced = paced
        self._opened = time.monotonic() + delay_s
        # Until then, keep looking while no subscriber has been found at all: a participant
        # that is already running may only announce itself every 3 s (Fast DDS's period).
        self._discover_until = time.monotonic() + max(delay_s, discover_s)
        self.ready = threading.Event()
        self.waiting = "discovering subscribers"
        self.held_s = 0.0
        wall_timer(node, 0.05, self._refresh)

    def _refresh(self) -> None:
        with self._lock:  # the tracker is shared with the publishing thread's probes
            self._refresh_locked(time.monotonic())

    def _refresh_locked(self, now: float) -> None:
        self.tracker.refresh(self.gate.waited)
        self.tracker.forget_absent()
        kinds = consumer_kinds(self.tracker.kinds(), self.tracker.topics_by_node, self.tracker.best_effort,
                               acks_only=not self._paced)
        self.windows.update({**self.tracker.topics_by_node, **self.tracker.best_effort}, kinds)
        lost, silent = self.tracker.expire(now)
        for key in lost:
            self.windows.timed_out(key)
        for key in silent:
            self.windows.release(key)
        self._send_probes(now)
        self._lock.notify_all()
        for key, obs in self.tracker.observations.items():
            self.gate.observe(key, obs, now)
        for key in barrier_due(self.tracker.observations, self.tracker.epoch, self.tracker.in_flight):
            self.tracker.probe(key, now)
        if self.ready.is_set() or now < self._opened:
            return
        if now < self._discover_until and not any(o.topics for o in self.tracker.observations.values()):
            self.waiting = "no subscriber found yet"
            return
        considered = start_candidates(self.tracker.observations, self.tracker.kinds(), self.gate.waited)
        topics = [t for t in self._pubs if t != self._clock_topic]
        blockers = self.gate.start_blockers(considered, topics, self.tracker.epoch, now)
        self.waiting = "; ".join(blockers[:3])
        if not blockers:
            ready = sorted(k for k, o in considered.items() if o.topics)
            self.node.get_logger().info(  # type: ignore[no-untyped-call]
                f"{len(ready)} subscriber node(s) matched: {', '.join(ready) or 'none'}")
            self.ready.set()

    def _answered(self, name: str) -> None:
        with self._lock:
            self.windows.answered(name)
            self._lock.notify_all()

    def _send_probes(self, now: float) -> None:
        send_window_probes(self.windows, lambda name: self.tracker.probe(name, now))

    def wait_ready(self, stopped: Callable[[], bool]) -> bool:
        """Block until the gate opens; False if ``stopped()`` became true first."""
        while not self.ready.wait(0.05):
            if stopped():
                return False
        return True

    def admit(self, topic: str, stopped: Callable[[], bool]) -> float:
        """Block until one more message on ``topic`` fits every probed subscriber's window;
        returns the wall seconds held (0 if none)."""
        counts = {topic: 1}
        start = time.monotonic()
        with self._lock:
            while True:
                blocking = self.windows.blocking(counts)
                if not blocking or stopped():
                    break
                self.windows.held(blocking)
                self._send_probes(time.monotonic())
                self._lock.wait(0.02)
            self.windows.sent(counts)
            self._send_probes(time.monotonic())
        held = time.monotonic() - start
        if held > 1e-3:
            self.held_s += held
            return held
        return 0.0
