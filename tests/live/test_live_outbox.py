"""A live event's messages queued at their release times (vbi_ros.live.outbox), in-process:
the engine filled step by step as the bridge_solver node does, no DDS."""

from __future__ import annotations

import json
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest

from vbi_ros.errors import ScenarioError
from vbi_ros.live.event import LiveEvent
from vbi_ros.live.liftoff import LiftoffEvent, LiftoffKind, LiftoffTally
from vbi_ros.live.outbox import Outbox, group_topics, shared_topics, vehicle_topics
from vbi_ros.live.release import Outgoing, ReleaseQueue
from vbi_ros.live.step_plan import Join, Leave, Tallied
from vbi_ros.scenario import build_config, load_scenario
from vbi_ros.sensors.catalogue import Catalogue, load_catalogue
from vbi_ros.sensors.vehicle_streams import message_vehicle
from vbi_ros.simtime import to_ns

from conftest import REPO_ROOT, SCENARIOS

E01 = SCENARIOS / "e01_example.yaml"
LIFTOFF = SCENARIOS / "liftoff_quarter_car.yaml"


def text(data: str) -> tuple[str, str]:
    return ("text", data)


def stream(scenario: Any, duration: float, steps_per_batch: int = 200, check_released: bool = False,
           catalogue: Catalogue | None = None) -> tuple[list[Outgoing[Any]], Outbox]:
    """Everything the outbox queues through ``duration``, popped step by step."""
    cat = catalogue or load_catalogue(None)
    config = build_config(load_scenario(scenario))
    event = LiveEvent(config, cat, noise=False)
    queue: ReleaseQueue[Any] = ReleaseQueue(to_ns(cat.clock.period))
    joined: list[str] = []
    outbox = Outbox(event, cat, queue, group_topics(cat), epoch_ns=0, period_ns=to_ns(cat.publish_period),
                    steps_per_batch=steps_per_batch, text=text, duration_s=duration, on_join=joined.append)
    for entry in config.vehicles:
        outbox.add_vehicle(entry.name)
    event.stop_at(duration)
    outbox.start()
    out: list[Outgoing[Any]] = []
    last = queue.step_of(to_ns(duration))
    for k in range(last + 1):
        outbox.fill(queue.time_of(k))
        if check_released:  # nothing is queued into a step that has gone out
            assert all(not queue.counts(j) for j in range(k))
        out += queue.pop(k)
    assert len(queue) == 0 and joined == [e.name for e in config.vehicles]
    return out, outbox


def test_group_topics_of_the_default_catalogue_in_publisher_order() -> None:
    cat = load_catalogue(None)
    topics = group_topics(cat)
    assert list(topics) == ["accelerometers/acc_l4", "accelerometers/acc_l2", "accelerometers/acc_3l4",
                            "strain_gauges", "displacements", "bridge_shape", "markers", "vehicle_list",
                            "axle_detectors", "axle_truth", "wheel_liftoff"]
    assert topics["accelerometers/acc_l2"] == "/bridge/accelerometers/acc_l2/imu"
    assert vehicle_topics(cat, "car") == {"imu": "/vehicles/car/imu",
                                          "axle_accelerometers": "/vehicles/car/axle_acceleration",
                                          "vehicle_state": "/ground_truth/vehicles/car",
                                          "odometry": "/vehicles/car/odometry"}


def test_each_message_goes_out_at_its_last_samples_time_and_never_after_the_end() -> None:
    duration = 3.0
    out, _ = stream(E01, duration, check_released=True)
    end_ns = to_ns(duration)
    period_ns = to_ns(load_catalogue(None).publish_period)
    by_topic: dict[str, list[int]] = defaultdict(list)
    for item in out:
        assert 0 <= item.release_ns <= end_ns
        by_topic[item.topic].append(item.release_ns)
    imu = by_topic["/bridge/accelerometers/acc_l2/imu"]
    assert len(imu) == 601 and imu == sorted(set(imu))  # 200 Hz, one message per sample, 0 ... 3 s
    for topic in ("/bridge/strain", "/bridge/displacement", "/ground_truth/bridge/deflection"):
        assert all(r % period_ns == 0 for r in by_topic[topic])  # one message per window, at its end
        assert by_topic[topic][-1] == end_ns
    joins = [(i.release_ns, i.payload.name) for i in out if isinstance(i.payload, Join)]
    assert joins == [(0, "two_axle_car"), (0, "truck_2a3")]
    listed = [json.loads(i.payload[1])["name"] for i in out if i.topic == "/ground_truth/vehicle_list"]
    assert listed == ["two_axle_car", "truck_2a3"]
    for leave in (i for i in out if isinstance(i.payload, Leave)):  # after the vehicle's last message
        own = set(vehicle_topics(load_catalogue(None), leave.payload.name).values())
        assert leave.release_ns >= max(i.release_ns for i in out if i.topic in own)
        assert out.index(leave) > max(n for n, i in enumerate(out) if i.topic in own)


def per_topic(items: list[Outgoing[Any]]) -> dict[str, list[tuple[int, Any]]]:
    out: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    for i in items:
        out[i.topic].append((i.release_ns, i.payload))
    return dict(out)


def test_what_each_topic_gets_does_not_depend_on_the_engine_batch() -> None:
    # Only the order of different topics' messages at one release time follows the batching.
    big = per_topic(stream(E01, 1.0, steps_per_batch=200)[0])
    small = per_topic(stream(E01, 1.0, steps_per_batch=7)[0])
    assert small.keys() == big.keys()
    for topic, items in big.items():
        assert [r for r, _ in small[topic]] == [r for r, _ in items], topic
        assert [p for _, p in small[topic]] == [p for _, p in items], topic


def test_a_shorter_duration_releases_the_last_windows_at_the_end() -> None:
    out, _ = stream(E01, 0.123)
    strain = [i.release_ns for i in out if i.topic == "/bridge/strain"]
    assert strain == [50_000_000, 100_000_000, 123_000_000]


def test_lift_off_events_are_tallied_when_published_and_summed_up_for_the_log() -> None:
    out, outbox = stream(LIFTOFF, 2.0)
    events = [i.payload for i in out if isinstance(i.payload, Tallied)]
    kinds = [json.loads(p.message[1])["event"] for p in events]
    assert kinds == ["lift", "land", "summary"]
    assert [(p.lifts, p.vehicles) for p in events] == [(1, 1), (0, 0), (0, 0)]
    assert (outbox.liftoff.lifts, outbox.liftoff.vehicles) == (0, 0)  # nothing published yet
    for p in events:
        outbox.liftoff.published(p.lifts, p.vehicles)
    assert (outbox.liftoff.lifts, outbox.liftoff.vehicles) == (1, 1)
    assert outbox.liftoff_log.lines()[0].startswith("lift-off: 1 interval(s) on 1 wheel(s) of 1 of 1 vehicle(s)")


def test_a_vehicle_removed_is_forgotten_and_can_come_back() -> None:
    cat = load_catalogue(None)
    config = build_config(load_scenario(E01))
    event = LiveEvent(config, cat, noise=False)
    outbox = Outbox(event, cat, ReleaseQueue(to_ns(cat.clock.period)), group_topics(cat), epoch_ns=0,
                    period_ns=to_ns(cat.publish_period), steps_per_batch=10, text=text)
    topics = outbox.add_vehicle("v9")
    assert outbox.vehicle_topics["v9"] == topics == vehicle_topics(cat, "v9")
    assert outbox.remove_vehicle("v9") == topics and "v9" not in outbox.vehicle_topics
    assert outbox.remove_vehicle("v9") == {}
    assert outbox.add_vehicle("v9") == topics


def test_a_vehicle_that_left_leaves_no_state_behind() -> None:
    """An endless stream keeps flat memory: once a vehicle has left and the node forgot it (on
    its Leave), the outbox holds nothing for its topics (encoders, windows, frames)."""
    cat = load_catalogue(None)
    out, outbox = stream(E01, 3.0)
    left = [i.payload.name for i in out if isinstance(i.payload, Leave)]
    assert left  # E01's vehicles cross the 25 m bridge within 3 s
    for name in left:
        own = set(outbox.remove_vehicle(name).values())
        assert own == set(vehicle_topics(cat, name).values())
        assert not {s for s in outbox.held_streams() if s[1] == name}
        assert not own & {topic for topic, _ in outbox.held_streams()}
    assert ("/bridge/strain", "") in outbox.held_streams()  # the bridge's windows are still held


@pytest.mark.parametrize("duration", [0.5])
def test_the_end_summaries_are_queued_once_at_the_end_of_the_streams(duration: float) -> None:
    out, _ = stream(E01, duration)  # both vehicles still on the way at 0.5 s
    summaries = [json.loads(i.payload.message[1]) for i in out if isinstance(i.payload, Tallied)]
    assert [(s["event"], s["vehicle"], s["left"]) for s in summaries] == [
        ("summary", "two_axle_car", False), ("summary", "truck_2a3", False)]


def test_the_lift_off_tally_counts_a_vehicle_once_until_its_summary() -> None:
    tally = LiftoffTally()

    def ev(kind: LiftoffKind, vehicle: str) -> LiftoffEvent:
        return LiftoffEvent(kind, vehicle, 0, 1.0, wheel=1)

    assert tally.queued(ev(LiftoffKind.LIFT, "a")) == (1, 1)
    assert tally.queued(ev(LiftoffKind.LAND, "a")) == (0, 0)
    assert tally.queued(ev(LiftoffKind.LIFT, "a")) == (1, 0)
    assert tally.queued(ev(LiftoffKind.LIFT, "b")) == (1, 1)
    assert tally.queued(ev(LiftoffKind.SUMMARY, "a")) == (0, 0)
    assert tally.queued(ev(LiftoffKind.LIFT, "a")) == (1, 1)  # the name came back: a new vehicle
    assert (tally.lifts, tally.vehicles) == (0, 0)
    tally.published(1, 1)
    tally.published(1, 0)
    assert (tally.lifts, tally.vehicles) == (2, 1)


TRAFFIC = REPO_ROOT / "msgs_config" / "sensors_traffic.yaml"
ROS_TYPES = {"imu": "sensor_msgs/msg/Imu", "axle_accelerometers": "trajectory_msgs/msg/JointTrajectory",
             "vehicle_state": "trajectory_msgs/msg/JointTrajectory", "odometry": "nav_msgs/msg/Odometry"}


def test_shared_vehicle_topics_carry_each_vehicles_own_messages_told_apart_by_frame_id() -> None:
    """The traffic catalogue puts every vehicle on the same four topics. Read with rosbags'
    CDR decoder, each message names its vehicle in its frame id, and per vehicle the stream is
    byte for byte what the default catalogue publishes on that vehicle's own topic."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    own_cat, shared_cat = load_catalogue(None), load_catalogue(TRAFFIC)
    assert shared_topics(own_cat) == set()
    shared = vehicle_topics(shared_cat, "anything")
    assert shared_topics(shared_cat) == set(shared.values()) and len(shared) == 4
    own_out, own_box = stream(E01, 3.0, catalogue=own_cat)
    shared_out, shared_box = stream(E01, 3.0, catalogue=shared_cat)
    for name in ("two_axle_car", "truck_2a3"):
        for kind, topic in vehicle_topics(own_cat, name).items():
            expected = [(i.release_ns, bytes(i.payload)) for i in own_out if i.topic == topic]
            got = []
            for i in shared_out:
                if i.topic != shared[kind]:
                    continue
                msg = store.deserialize_cdr(bytes(i.payload), ROS_TYPES[kind])
                frame = msg.child_frame_id if kind == "odometry" else msg.header.frame_id
                assert frame.split("/")[1] in {"imu", "axle_accelerometers", "vehicle_state", "front_axle"}
                if message_vehicle(msg) == name:
                    got.append((i.release_ns, bytes(i.payload)))
            assert expected and got == expected, (name, kind, len(expected), len(got))
    # The bridge's streams do not change, and a vehicle that left leaves no state behind.
    bridge = [(i.topic, i.release_ns) for i in own_out if i.topic.startswith("/bridge/")]
    assert bridge == [(i.topic, i.release_ns) for i in shared_out if i.topic.startswith("/bridge/")]
    for name in ("two_axle_car", "truck_2a3"):
        shared_box.remove_vehicle(name)
    assert {v for _, v in shared_box.held_streams()} == {""}


def test_a_vehicle_topic_template_takes_name_once_or_not_at_all(tmp_path: Path) -> None:
    text = TRAFFIC.read_text(encoding="utf-8")
    for bad, why in (("/vehicles/{name}/{name}/imu", "may appear once"), ("/vehicles/{id}/imu", "only placeholder")):
        path = tmp_path / "cat.yaml"
        path.write_text(text.replace("topic: /vehicles/imu ", f"topic: {bad} "), encoding="utf-8")
        with pytest.raises(ScenarioError, match=re.escape(why)):
            load_catalogue(path)


def test_the_offline_bag_writer_names_each_vehicle_on_shared_topics(tmp_path: Path) -> None:
    """The offline writer (StreamBagSink) with the traffic catalogue: read back with rosbags,
    each vehicle's Imu and Odometry messages carry its own frame ids, and its samples are those
    the default catalogue writes on its own topics."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from vbi_ros.algorithms.bagio import StreamBagSink
    from vbi_ros.algorithms.runner import stream_event

    config = build_config(load_scenario(E01))
    read: dict[str, dict[tuple[str, str], list[Any]]] = {}
    for label, cat in (("own", load_catalogue(None)), ("shared", load_catalogue(TRAFFIC))):
        sink = StreamBagSink(tmp_path / label, cat)
        stream_event(LiveEvent(config, cat, noise=True, seed=3), [sink], 3.0)
        sink.close()
        out: dict[tuple[str, str], list[Any]] = defaultdict(list)
        with AnyReader([tmp_path / label], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            conns = [c for c in reader.connections if c.topic.startswith("/vehicles/")]
            for conn, _, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                kind = conn.msgtype.rsplit("/", 1)[-1]
                if kind == "Imu":
                    value = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.linear_acceleration.z)
                elif kind == "Odometry":
                    value = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.pose.pose.position.x)
                else:
                    value = (msg.header.stamp.sec, msg.header.stamp.nanosec, len(msg.points))
                out[(message_vehicle(msg), kind)].append(value)
        read[label] = dict(out)
    assert {v for v, _ in read["own"]} == {"two_axle_car", "truck_2a3"}
    assert {k for _, k in read["own"]} == {"Imu", "Odometry", "JointTrajectory"}
    assert read["shared"] == read["own"]


@pytest.mark.parametrize(("frame", "child", "vehicle"), [
    ("car_1/imu", None, "car_1"), ("truck/vehicle_state", None, "truck"), ("road", "car_2/front_axle", "car_2"),
    ("", None, ""), ("base_link", None, ""), ("car_1/camera", None, ""), ("/imu", None, ""), ("road", "", "")])
def test_a_frame_id_names_a_vehicle_only_in_the_vehicle_streams_form(frame: str, child: str | None,
                                                                    vehicle: str) -> None:
    from types import SimpleNamespace

    msg = SimpleNamespace(header=SimpleNamespace(frame_id=frame))
    if child is not None:
        msg.child_frame_id = child
    assert message_vehicle(msg) == vehicle


def test_a_shared_vehicle_topic_must_be_a_topic_of_its_own(tmp_path: Path) -> None:
    text = TRAFFIC.read_text(encoding="utf-8")
    cases = (("topic: /vehicles/odometry ", "topic: /vehicles/imu ", "also vehicles.imu's"),
             ("topic: /vehicles/imu ", "topic: /bridge/strain ", "another topic of the catalogue"),
             ("topic: /vehicles/axle_acceleration ", "topic: /vehicles/{name} ", "looks like a vehicle's topic"))
    for old, new, why in cases:
        path = tmp_path / "cat.yaml"
        path.write_text(text.replace(old, new, 1), encoding="utf-8")
        with pytest.raises(ScenarioError, match=re.escape(why)) as info:
            load_catalogue(path)
        assert "\n" not in str(info.value)
