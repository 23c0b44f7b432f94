"""The live-delivery rules without ROS: the release schedule, flow-control windows, the start
and join gate, the clock epoch, and where each stream starts and ends (LiveEvent)."""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np
import pytest

from vbi_ros.errors import ScenarioError
from vbi_ros.live.flow import AckWindows, ConsumerKind, ConsumerWindows
from vbi_ros.live.gate import Observation, StartGate
from vbi_ros.live.release import ReleaseQueue
from vbi_ros.simtime import DEFAULT_EPOCH_NS, format_epoch, parse_epoch, stamp_to_t, stamps_to_t

from conftest import SCENARIOS

MS = 1_000_000


# -- release schedule -----------------------------------------------------------------------
def test_a_message_goes_out_in_the_first_step_at_or_after_its_last_sample() -> None:
    q: ReleaseQueue[str] = ReleaseQueue(10 * MS)
    for t_ms, name in ((0, "a0"), (5, "a5"), (10, "a10"), (10.000001, "late"), (20, "a20"), (-3, "neg")):
        q.push("/a", int(round(t_ms * MS)), name)
    # step k covers ((k-1)*10 ms, k*10 ms]; step 0 holds t <= 0
    assert [o.payload for o in q.peek(0)] == ["neg", "a0"]
    assert [o.payload for o in q.peek(1)] == ["a5", "a10"]
    assert [o.payload for o in q.peek(2)] == ["late", "a20"]
    assert q.time_of(2) == 20 * MS and len(q) == 6


def test_a_step_is_in_release_time_order_and_ties_keep_the_queue_order() -> None:
    q: ReleaseQueue[int] = ReleaseQueue(10 * MS)
    q.push("/slow", 9 * MS, 1)   # e.g. a filtered sample queued first
    q.push("/fast", 2 * MS, 2)
    q.push("/fast", 9 * MS, 3)
    q.push("/clockless", 9 * MS, 4)
    assert [o.payload for o in q.peek(1)] == [2, 1, 3, 4]
    assert q.counts(1) == {"/slow": 1, "/fast": 2, "/clockless": 1}
    assert [o.payload for o in q.pop(1)] == [2, 1, 3, 4] and len(q) == 0 and q.peek(1) == []


def test_release_queue_drops_what_comes_after_the_end() -> None:
    q: ReleaseQueue[int] = ReleaseQueue(10 * MS)
    for k in range(10):
        q.push("/a", k * 10 * MS, k)
    assert q.discard_after(4) == 5 and len(q) == 5 and q.last_step == 4
    with pytest.raises(ValueError):
        ReleaseQueue(0)



def test_push_many_queues_exactly_what_push_one_by_one_does() -> None:
    """The bulk path (the live node's per-sample topics) against the one-message path: same
    steps, same release order with ties in queueing order, same counts."""
    rng = np.random.default_rng(7)
    times = [int(t) for t in rng.integers(-5 * MS, 60 * MS, size=300)] + [10 * MS] * 5 + [0, 1, 10 * MS + 1]
    one: ReleaseQueue[int] = ReleaseQueue(10 * MS)
    bulk: ReleaseQueue[int] = ReleaseQueue(10 * MS)
    one.push("/first", 10 * MS, -1)
    bulk.push("/first", 10 * MS, -1)
    for k, t in enumerate(times):
        one.push("/a" if k % 2 else "/b", t, k)
    bulk.push_many("/b", times[0::2], range(0, len(times), 2))
    bulk.push_many("/a", times[1::2], range(1, len(times), 2))
    assert len(bulk) == len(one) == len(times) + 1 and bulk.last_step == one.last_step
    for step in range(one.last_step + 1):
        assert bulk.counts(step) == one.counts(step)
        out = bulk.pop(step)
        got = [(m.release_ns, m.topic) for m in out]
        want = [(m.release_ns, m.topic) for m in one.pop(step)]
        assert sorted(got) == sorted(want)
        assert [r for r, _ in got] == sorted(r for r, _ in got)  # release order
        for topic in ("/a", "/b"):  # ties of a topic in queueing order
            mine = [(m.release_ns, m.payload) for m in out if m.topic == topic]
            assert mine == sorted(mine)
    assert len(bulk) == 0

# -- flow control -----------------------------------------------------------------------------
def test_consumer_window_bounds_the_unconfirmed_messages_per_topic() -> None:
    w = ConsumerWindows(window=4, max_in_flight=4)
    w.update({"/n": ["/a", "/b"], "/other": ["/c"]})
    step = {"/a": 2, "/b": 1, "/clock": 1}
    assert w.blocking(step) == []
    w.sent(step)
    w.sent(step)  # /a: 4 unconfirmed, /b: 2
    assert w.consumers["/n"].unconfirmed == 4 and w.consumers["/other"].unconfirmed == 0
    assert w.blocking(step) == ["/n"]          # 4 + 2 > 4
    assert w.blocking({"/c": 3}) == []         # /other has room
    assert w.probes_wanted() == {"/n": 4}
    for _ in range(4):
        w.probe_sent("/n")
    assert w.probes_wanted() == {}
    w.answered("/n")                           # one executor cycle: one message per topic
    assert w.consumers["/n"].pending == {"/a": 3, "/b": 1}
    assert w.blocking(step) == ["/n"]
    w.answered("/n")
    assert w.blocking(step) == [] and w.consumers["/n"].pending == {"/a": 2}
    w.timed_out("/n")
    assert w.consumers["/n"].in_flight == 1 and w.consumers["/n"].timeouts == 1


def test_a_step_bigger_than_the_window_waits_for_an_empty_backlog() -> None:
    w = ConsumerWindows(window=4)
    w.update({"/n": ["/a"]})
    assert w.blocking({"/a": 9}) == []         # nothing unconfirmed: it may go
    w.sent({"/a": 9})
    assert w.blocking({"/a": 1}) == ["/n"]
    for _ in range(9):
        w.answered("/n")
    assert w.blocking({"/a": 1}) == []


def test_acked_best_effort_and_silent_nodes_are_not_paced_by_probes() -> None:
    w = ConsumerWindows(window=4)
    w.update({"/rec": ["/a"], "/be": ["/a"], "/n": ["/a"]},
             {"/rec": ConsumerKind.ACKED, "/be": ConsumerKind.BEST_EFFORT})
    w.sent({"/a": 10})
    assert w.blocking({"/a": 1}) == ["/n"] and set(w.probes_wanted()) == {"/n"}
    w.release("/n")                             # never answers: no longer waited for
    assert w.blocking({"/a": 1}) == [] and w.consumers["/n"].kind is ConsumerKind.UNPROBEABLE
    w.update({"/rec": ["/a"]})                  # nodes that left are forgotten
    assert set(w.consumers) == {"/rec"}


def test_ack_windows_ask_for_acknowledgements_before_the_history_overflows() -> None:
    a = AckWindows(window=400)
    a.sent({"/a": 399})
    assert a.would_overflow({"/a": 1}) == [] and a.would_overflow({"/a": 2}) == ["/a"]
    a.acknowledged("/a")
    assert a.would_overflow({"/a": 500}) == []  # an empty window takes any step
    assert a.pending() == []


# -- start and join gate ---------------------------------------------------------------------
def _obs(**kw: object) -> Observation:
    base = dict(present=True, topics=frozenset({"/a", "/b"}), unmatched=frozenset(), barrier_epoch=3)
    base.update(kw)
    return Observation(**base)  # type: ignore[arg-type]


def test_start_waits_for_every_condition_of_a_named_node() -> None:
    gate = StartGate(["sub"], settle_s=0.5)
    topics = ["/a", "/b", "/c"]
    cases = [
        ({}, "not in the ROS graph"),
        ({"/sub": _obs(present=False)}, "not in the ROS graph"),
        ({"/sub": _obs(topics=frozenset())}, "subscribes to none"),
        ({"/sub": _obs(unmatched=frozenset({"/b"}))}, "/b not matched"),
        ({"/sub": _obs(barrier_epoch=2)}, "discovery barrier"),
    ]
    for observations, why in cases:
        blockers = gate.start_blockers(observations, topics, epoch=3, now=10.0)
        assert len(blockers) == 1 and why in blockers[0], (observations, blockers)
    gate.observe("sub", _obs(), now=10.0)
    assert "changed less than" in gate.start_blockers({"/sub": _obs()}, topics, 3, now=10.2)[0]
    assert gate.start_blockers({"/sub": _obs()}, topics, 3, now=10.6) == []
    gate.observe("/sub", _obs(topics=frozenset({"/a"})), now=10.7)  # subscriptions changed
    assert gate.start_blockers({"/sub": _obs(topics=frozenset({"/a"}))}, topics, 3, now=11.0)


def test_a_node_that_records_everything_waits_for_every_topic() -> None:
    gate = StartGate(["/recorder"], settle_s=0.0)
    some = _obs(subscribes_all=True)
    gate.observe("/recorder", some, 0.0)
    blockers = gate.start_blockers({"/recorder": some}, ["/a", "/b", "/c"], 3, 1.0)
    assert "not yet subscribed to 1 topics (/c" in blockers[0]
    assert gate.start_blockers({"/recorder": some}, ["/a", "/b"], 3, 1.0) == []


def test_other_subscribed_nodes_must_answer_the_barrier_too() -> None:
    gate = StartGate([])
    assert gate.start_blockers({"/x": _obs(barrier_epoch=0)}, ["/a"], 1, 0.0) == [
        "/x: has not answered the discovery barrier yet"]
    assert gate.start_blockers({"/x": _obs(barrier_epoch=1), "/only_clock": _obs(topics=frozenset())},
                               ["/a"], 1, 0.0) == []


def test_a_joining_vehicle_waits_for_the_nodes_that_follow_vehicles() -> None:
    gate = StartGate(["bwim", "accel_only"])
    vehicles = {"v1": {"imu": "/vehicles/v1/imu", "state": "/gt/v1"},
                "v2": {"imu": "/vehicles/v2/imu", "state": "/gt/v2"}}
    follows = _obs(topics=frozenset({"/vehicles/v1/imu", "/a"}), barrier_epoch=5)
    accel = _obs(topics=frozenset({"/a"}), barrier_epoch=0)
    obs = {"/bwim": follows, "/accel_only": accel}
    # bwim reads v1's IMU, so v2's IMU must be subscribed too; nobody reads vehicle states.
    assert gate.join_blockers("v2", vehicles, obs, epoch=5) == ["/bwim: not yet subscribed to /vehicles/v2/imu"]
    obs["/bwim"] = _obs(topics=frozenset({"/vehicles/v1/imu", "/vehicles/v2/imu"}), barrier_epoch=4)
    assert "barrier for v2" in gate.join_blockers("v2", vehicles, obs, epoch=5)[0]
    obs["/bwim"] = _obs(topics=frozenset({"/vehicles/v1/imu", "/vehicles/v2/imu"}), barrier_epoch=5)
    assert gate.join_blockers("v2", vehicles, obs, epoch=5) == []
    # The first vehicle has no other to tell who follows vehicles: a node already subscribed to
    # its topic (it found it in the graph) follows it, and is waited for until it is matched.
    first = {"v1": vehicles["v1"]}
    obs = {"/bwim": _obs(topics=frozenset({"/vehicles/v1/imu"}), unmatched=frozenset({"/vehicles/v1/imu"}),
                         barrier_epoch=5), "/accel_only": accel}
    assert gate.join_blockers("v1", first, obs, epoch=5) == ["/bwim: /vehicles/v1/imu not matched yet"]
    obs["/bwim"] = _obs(topics=frozenset({"/vehicles/v1/imu"}), barrier_epoch=5)
    assert gate.join_blockers("v1", first, obs, epoch=5) == []
    # Shared vehicle topics (one topic, every vehicle): the node on it follows each new vehicle
    # (through either clause; a guard that sharing a topic keeps the barrier wait).
    shared = {"v1": {"imu": "/vehicles/imu"}, "v2": {"imu": "/vehicles/imu"}}
    obs["/bwim"] = _obs(topics=frozenset({"/vehicles/imu"}), barrier_epoch=4)
    assert "barrier for v2" in gate.join_blockers("v2", shared, obs, epoch=5)[0]
    assert gate.join_blockers("v2", shared, obs, epoch=4) == []


# -- clock epoch ------------------------------------------------------------------------------
def test_clock_epoch_parses_iso_8601_and_keeps_nanoseconds_exact() -> None:
    assert DEFAULT_EPOCH_NS == 1_767_225_600 * 10**9  # 2026-01-01T00:00:00Z
    assert parse_epoch("2026-01-01T00:00:00Z") == DEFAULT_EPOCH_NS
    assert parse_epoch("2026-01-01 02:00:00+02:00") == DEFAULT_EPOCH_NS
    assert parse_epoch("2026-01-01T00:00:00") == DEFAULT_EPOCH_NS  # no offset: UTC
    assert parse_epoch("2026-01-01T00:00:00.123456Z") == DEFAULT_EPOCH_NS + 123_456_000
    assert parse_epoch("now", now=1_800_000_000.1234) == 1_800_000_000_123 * MS
    assert format_epoch(DEFAULT_EPOCH_NS + 5 * MS) == "2026-01-01T00:00:00.005Z"
    stamp = DEFAULT_EPOCH_NS + 1_234_567_891
    assert stamp_to_t(stamp, DEFAULT_EPOCH_NS) == 1.234567891
    assert stamps_to_t(np.array([stamp]), DEFAULT_EPOCH_NS)[0] == 1.234567891
    assert float(stamp) * 1e-9 - DEFAULT_EPOCH_NS * 1e-9 != 1.234567891  # why integers first
    for bad in ("yesterday", "2026-13-01T00:00:00Z", "1969-12-31T23:59:59Z", "2040-01-01T00:00:00Z"):
        with pytest.raises(ScenarioError, match="clock.epoch"):
            parse_epoch(bad)


def test_scenario_clock_epoch_field_is_validated(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from vbi_ros.scenario import load_scenario

    text = (SCENARIOS / "e01_example.yaml").read_text()
    good = tmp_path / "good.yaml"
    good.write_text(text + "\nclock:\n  epoch: '2024-06-01T08:30:00+02:00'\n")
    epoch = load_scenario(good).scenario.clock.epoch
    assert parse_epoch(epoch) == int(datetime(2024, 6, 1, 6, 30, tzinfo=UTC).timestamp()) * 10**9
    bad = tmp_path / "bad.yaml"
    bad.write_text(text + "\nclock:\n  epoch: 'tomorrow'\n")
    with pytest.raises(ScenarioError, match="clock.epoch"):
        load_scenario(bad)


# -- where streams start and end ----------------------------------------------------------------
def _event():  # type: ignore[no-untyped-def]
    from vbi_ros.live.event import LiveEvent
    from vbi_ros.scenario import build_config, load_scenario
    from vbi_ros.sensors.catalogue import load_catalogue

    config = build_config(load_scenario(SCENARIOS / "e01_example.yaml"))
    cat = load_catalogue(None)
    return LiveEvent(config, cat, noise=False), cat


def test_each_stream_ends_with_its_last_sample_at_or_before_the_duration() -> None:
    event, cat = _event()
    duration = 0.7
    event.stop_at(duration)
    batches = [event.start()]
    while event.complete_through < duration - 1e-12:
        batches.append(event.advance(min(50, max(1, event.steps_to_complete(duration)))))
    # The engine ran past the end by the longest filter delay, to the step.
    assert event.t == pytest.approx(duration + event.max_delay, abs=event.dt)
    times: dict[str, list[float]] = {}
    for b in batches:
        for s in b.bridge:
            times.setdefault(s.group, []).extend(s.t.tolist())
        for groups in b.vehicles.values():
            for s in groups:
                times.setdefault("vehicle/" + s.group, []).extend(s.t.tolist())
    rates = {"accelerometers": cat.bridge.accelerometers.rate, "strain_gauges": cat.bridge.strain_gauges.rate,
             "displacements": cat.bridge.displacements.rate, "bridge_shape": cat.ground_truth.bridge_shape.rate}
    for group, rate in rates.items():
        t = np.array(times[group])
        n = math.floor(duration * rate + 1e-9) + 1  # samples k/rate, k = 0 .. floor(T*rate)
        assert t.size == n, group
        np.testing.assert_allclose(t, np.arange(n) / rate, atol=1e-12)
    for group in ("vehicle/imu", "vehicle/vehicle_state"):
        assert max(times[group]) == pytest.approx(duration), group


def test_a_vehicle_streams_from_its_join_time_not_a_filter_delay_before() -> None:
    from pydantic import TypeAdapter

    from vbi_ros.scenario.build import vehicle_entry
    from vbi_ros.scenario.vehicles import VehicleParameters

    event, cat = _event()
    params = TypeAdapter(VehicleParameters).validate_python(
        {"name": "late", "model": "sprung_mass", "mass": 1000.0, "stiffness": 1.0e6,
         "motion": {"direction": "left_to_right", "start_x": -5.0, "speed": 20.0}})
    event.queue(vehicle_entry(params, 2, 25.0), 0.4017)
    event.start()
    firsts: dict[str, float] = {}
    while event.t < 0.8:
        b = event.advance(50)
        for rec in b.joined:
            if rec.name == "late":
                join = rec.join_time
        for vid, groups in b.vehicles.items():
            for s in groups:
                if s.t.size and vid == 2:
                    firsts.setdefault(s.group, float(s.t[0]))
    assert join == pytest.approx(0.402)  # first step boundary at or after 0.4017 s
    rate = cat.vehicles.imu.rate
    assert firsts["imu"] == pytest.approx(math.ceil(join * rate - 1e-9) / rate)  # 0.405 s
    assert firsts["axle_accelerometers"] >= join - 1e-12 and firsts["vehicle_state"] == pytest.approx(0.41)


def test_vehicles_due_within_one_batch_each_join_at_their_own_start_time() -> None:
    """Two vehicles 0.15 s apart, advanced in 0.2 s batches: the second joins at its start
    (the nearest step), not at the end of the batch in which the first joined."""
    from pydantic import TypeAdapter

    from vbi_ros.scenario.build import vehicle_entry
    from vbi_ros.scenario.vehicles import VehicleParameters

    event, _cat = _event()
    starts = {"first": 0.3193, "second": 0.4687}
    for k, (name, start) in enumerate(starts.items()):
        params = TypeAdapter(VehicleParameters).validate_python(
            {"name": name, "model": "sprung_mass", "mass": 1000.0, "stiffness": 1.0e6,
             "motion": {"direction": "left_to_right", "start_x": -5.0, "speed": 20.0}})
        event.queue(vehicle_entry(params, 2 + k, 25.0), start)
    event.start()
    joined = {}
    while event.t < 1.0:
        for rec in event.advance(200).joined:
            joined[rec.name] = rec
    for name, start in starts.items():
        assert abs(joined[name].join_time - start) <= 0.5 * event.dt + 1e-12, name
        assert joined[name].start_time == start, name  # its motion was not shifted


def test_a_vehicle_queued_past_the_end_does_not_shrink_the_batches() -> None:
    """After stop_at, a vehicle whose start lies beyond the end never joins, and the engine
    keeps its batch size while it completes the streams."""
    from pydantic import TypeAdapter

    from vbi_ros.scenario.build import vehicle_entry
    from vbi_ros.scenario.vehicles import VehicleParameters

    event, _cat = _event()
    params = TypeAdapter(VehicleParameters).validate_python(
        {"name": "too_late", "model": "sprung_mass", "mass": 1000.0, "stiffness": 1.0e6,
         "motion": {"direction": "left_to_right", "start_x": -5.0, "speed": 20.0}})
    event.queue(vehicle_entry(params, 2, 25.0), 0.5)
    event.stop_at(0.45)
    event.start()
    sizes, joined = [], []
    while event.complete_through < 0.45 - 1e-12:
        t0 = event.t
        batch = event.advance(200)
        joined += [r.name for r in batch.joined]
        sizes.append(round((event.t - t0) / event.dt))
    assert "too_late" not in joined
    assert len(sizes) <= 5 and min(sizes[:-1]) >= 100, sizes  # no one-step tail


# -- publication windows ---------------------------------------------------------------------
def test_window_chunker_hands_out_whole_windows_whatever_the_batching() -> None:
    from vbi_ros.live.chunks import WindowChunker

    t = np.arange(0, 1.0, 1 / 512)  # 512 Hz: windows of 50 ms hold 25 or 26 samples
    v = np.column_stack([t, -t])
    for batch in (7, 50, 200, 1000):
        chunker = WindowChunker(50 * MS)
        got = []
        for a in range(0, t.size, batch):
            got += chunker.add(t[a:a + batch], v[a:a + batch])
        got += chunker.flush()
        assert len(got) == 20
        for k, (tw, vw) in enumerate(got):
            assert np.all((tw >= k * 0.05 - 1e-12) & (tw < (k + 1) * 0.05 - 1e-12))
            np.testing.assert_array_equal(vw[:, 0], tw)
        np.testing.assert_array_equal(np.concatenate([g[0] for g in got]), t)
    chunker = WindowChunker(50 * MS)
    assert chunker.add(t[:10], v[:10]) == [] and chunker.complete(0.049) == []
    assert len(chunker.complete(0.05)) == 1 and chunker.flush() == []
