"""The live Rerun blueprint keeps a bounded set of vehicles (vbi_ros.viz.blueprint)."""

from __future__ import annotations

from vbi_ros.viz.blueprint import LIVE_VEHICLES, vehicles_in_view


def test_a_scheduled_event_keeps_every_vehicle_in_view() -> None:
    assert vehicles_in_view([("car", False), ("truck", False)]) == ["car", "truck"]
    assert vehicles_in_view([("car", True), ("truck", True)]) == ["car", "truck"]  # both gone: still shown
    assert vehicles_in_view([]) == []


def test_random_traffic_shows_the_vehicles_on_the_bridge_and_the_latest_gone() -> None:
    gone = [(f"v{i}", True) for i in range(100)]
    assert vehicles_in_view(gone) == [f"v{i}" for i in range(100 - LIVE_VEHICLES, 100)]
    on = [(f"w{i}", False) for i in range(3)]
    assert vehicles_in_view(gone + on) == [f"v{i}" for i in range(100 - LIVE_VEHICLES + 3, 100)] + ["w0", "w1", "w2"]
    crowd = [(f"w{i}", False) for i in range(LIVE_VEHICLES + 4)]
    assert vehicles_in_view(gone + crowd) == [v for v, _ in crowd]  # all on the bridge, none gone
    mixed = [("a", True), ("b", False), ("c", True), ("d", False)]
    assert vehicles_in_view(mixed, limit=3) == ["b", "c", "d"]  # the latest gone one, in arrival order
    assert vehicles_in_view(mixed, limit=0) == ["b", "d"]
