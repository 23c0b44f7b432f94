"""The plan of a release step (vbi_ros.live.step_plan) and the parameter changes a running
stream accepts (vbi_ros.live.parameters), no DDS."""

from __future__ import annotations

import pytest

from vbi_ros.live.flow import ConsumerKind, ConsumerWindows
from vbi_ros.live.parameters import FIXED_WHILE_RUNNING, refusal
from vbi_ros.live.release import ReleaseQueue
from vbi_ros.live.step_plan import Join, Leave, StepPlanner, Tallied, part_length

STEP_NS = 10_000_000


def test_a_step_plan_counts_messages_per_topic_with_its_clock_tick_and_lists_the_joins() -> None:
    queue: ReleaseQueue[object] = ReleaseQueue(STEP_NS)
    queue.push("", 5_000_000, Join("v1"))
    queue.push("/imu", 5_000_000, b"a")
    queue.push("/imu", 9_000_000, b"b")
    queue.push("/vehicles", 5_000_000, "list")
    queue.push("/liftoff", 7_000_000, Tallied("lift", 1, 1))
    queue.push("", 10_000_000, Leave("v0"))
    queue.push("/imu", 15_000_000, b"next step")
    planner = StepPlanner("/clock")
    plan = planner.plan(queue, 1)
    assert plan.step == 1 and plan.joins == ["v1"]
    assert plan.counts == {"/imu": 2, "/vehicles": 1, "/liftoff": 1, "/clock": 1}  # markers have no topic
    assert [i.payload for i in plan.items][:2] == [Join("v1"), b"a"]  # release order, ties as queued
    assert isinstance(plan.items[-1].payload, Leave)
    queue.push("/imu", 6_000_000, b"late")  # a retried step keeps its plan until it goes out
    assert planner.plan(queue, 1) is plan
    planner.released()
    assert planner.plan(queue, 1).counts["/imu"] == 3
    assert planner.plan(queue, 2).counts == {"/imu": 1, "/clock": 1}
    assert planner.plan(queue, 7) == (7, [], {"/clock": 1}, [], True, True)


def _busy_step() -> ReleaseQueue[object]:
    """One step of a shared vehicle topic with six vehicles: 12 Imu messages, interleaved
    with a bridge topic, a join and a leave marker."""
    queue: ReleaseQueue[object] = ReleaseQueue(STEP_NS)
    queue.push("", 1_000_000, Join("car_5"))
    for k in range(2):
        t = 1_000_000 + k * 5_000_000
        queue.push_many("/vehicles/imu", [t] * 6, [f"imu {k} car_{i}" for i in range(6)])
        queue.push("/bridge/acc", t, f"acc {k}")
    queue.push("", 9_000_000, Leave("car_0"))
    return queue


def test_a_step_goes_out_in_parts_within_the_limits_and_in_release_order() -> None:
    whole = StepPlanner("/clock").plan(_busy_step(), 1)
    assert whole.counts == {"/vehicles/imu": 12, "/bridge/acc": 2, "/clock": 1} and whole.first and whole.last
    for cap in (1, 4, 5, 11):
        queue = _busy_step()
        planner = StepPlanner("/clock")
        parts = []
        while True:
            part = planner.plan(queue, 1, {"/vehicles/imu": cap})
            assert part.counts.get("/vehicles/imu", 0) <= cap and part.items
            assert part.first == (not parts) and ("/clock" in part.counts) == part.first
            assert planner.plan(queue, 1, {"/vehicles/imu": cap}) == part  # a held part is planned alike
            parts.append(part)
            planner.released(part)
            if part.last:
                break
        assert len(parts) == -(-12 // cap)
        assert [i for p in parts for i in p.items] == whole.items  # nothing lost, nothing reordered
        assert [n for p in parts for n in p.joins] == ["car_5"] and parts[0].joins == ["car_5"]
        assert isinstance(parts[-1].items[-1].payload, Leave)  # the leave after the vehicle's last sample
        total: dict[str, int] = {}
        for p in parts:
            for topic, n in p.counts.items():
                total[topic] = total.get(topic, 0) + n
        assert total == whole.counts
        assert planner.plan(queue, 2).step == 2  # the step is done


def test_a_part_waits_when_a_limited_topic_has_no_room() -> None:
    queue = _busy_step()
    planner = StepPlanner("/clock")
    first = planner.plan(queue, 1, {"/vehicles/imu": 0})
    assert first.items[0].payload == Join("car_5") and len(first.items) == 1 and not first.last  # the join marker only
    planner.released(first)
    stuck = planner.plan(queue, 1, {"/vehicles/imu": 0})
    assert stuck.items == [] and not stuck.first and not stuck.last and stuck.counts == {}
    rest = planner.plan(queue, 1, {})
    assert rest.last and not rest.first and rest.counts == {"/vehicles/imu": 12, "/bridge/acc": 2}
    # the second bridge message is the 15th item (join, 6 Imu, acc, 6 Imu, acc, leave)
    assert part_length([], {"/x": 0}) == 0 and part_length(queue.peek(1), {"/bridge/acc": 1}) == 14
    assert part_length(queue.peek(1), {"/bridge/acc": 1}, 8) == 8  # from the 9th item on, one acc: all of it
    assert part_length(queue.peek(1), {"/vehicles/imu": 2}, 8) == 2


def test_room_is_what_every_probed_reader_of_a_topic_can_still_take() -> None:
    windows = ConsumerWindows(window=4)
    windows.update({"a": ["/vehicles/imu", "/clock"], "b": ["/vehicles/imu"], "rec": ["/vehicles/imu"],
                    "c": ["/bridge/acc"]}, {"rec": ConsumerKind.ACKED})
    assert windows.room(["/vehicles/imu", "/vehicles/odometry"]) == {"/vehicles/imu": 4}
    windows.sent({"/vehicles/imu": 3})
    windows.answered("b")
    assert windows.room(["/vehicles/imu"]) == {"/vehicles/imu": 1}  # a has 3 unconfirmed, b 2
    assert windows.blocking({"/vehicles/imu": 1}) == []  # room left: nobody held for one more
    windows.sent({"/vehicles/imu": 4})  # a step larger than the room of a reader
    assert windows.room(["/vehicles/imu"]) == {"/vehicles/imu": 0}
    # no room is what one more message there blocks on (bridge_solver names them as held)
    assert windows.blocking({"/vehicles/imu": 1}) == ["a", "b"] and windows.blocking({"/clock": 1}) == []
    windows.set_kind("a", ConsumerKind.BEST_EFFORT)
    windows.set_kind("b", ConsumerKind.ACKED)
    assert windows.room(["/vehicles/imu"]) == {}  # no probed reader left: no limit


@pytest.mark.parametrize(("name", "value", "started", "released_s", "reason"), [
    ("rtf", 2.0, True, 5.0, None),
    ("rtf", 0, True, 5.0, None),
    ("rtf", -1.0, False, 0.0, "rtf = -1.0: must be a number >= 0"),
    ("rtf", 1e9, False, 0.0, "rtf = 1000000000.0: must be a number >= 0"),
    ("rtf", True, False, 0.0, "rtf = True: must be a number >= 0"),
    ("rtf", "fast", False, 0.0, "rtf = 'fast': must be a number >= 0"),
    ("duration", 0.0, True, 5.0, None),  # until stopped
    ("duration", 6.0, True, 5.0, None),
    ("duration", 4.0, False, 5.0, None),
    ("duration", 4.0, True, 5.0, "duration = 4.0: sim time is already past it"),
    ("duration", -2, True, 0.0, "duration = -2: must be a number >= 0 s"),
    ("duration", False, True, 0.0, "duration = False: must be a number >= 0 s"),
    ("seed", 3, False, 0.0, None),
    ("seed", 3, True, 1.0, "seed cannot change while running"),
    ("wait_for_nodes", ["/x"], True, 1.0, None),
])
def test_parameter_changes(name: str, value: object, started: bool, released_s: float, reason: str | None) -> None:
    assert refusal(name, value, started, released_s) == reason


def test_every_run_shaping_parameter_is_fixed_once_running() -> None:
    for name in FIXED_WHILE_RUNNING:
        assert refusal(name, "x", False, 0.0) is None
        assert refusal(name, "x", True, 0.0) == f"{name} cannot change while running"
