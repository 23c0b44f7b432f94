"""Errors a caller or a message can cause are VbiError subclasses that name the field, its value
and what is allowed (issue 17); the ones that were ValueErrors are ValueErrors still."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from vbi_ros.core.liftoff import detect_liftoff
from vbi_ros.core.motion import Direction, constant_speed
from vbi_ros.errors import ArgumentError, MessageDecodingError, VbiError
from vbi_ros.plots import FIGURE_NAMES, figures
from vbi_ros.sensors.axle_detectors import AxleDetection, AxleEvent
from vbi_ros.viz import ros_decode, scene


@pytest.mark.parametrize("cls", [ArgumentError, MessageDecodingError])
def test_new_classes_are_vbi_errors_and_value_errors(cls: type[Exception]) -> None:
    assert issubclass(cls, VbiError) and issubclass(cls, ValueError)
    assert cls.__doc__


def test_detect_liftoff_shapes() -> None:
    t = np.linspace(0.0, 1.0, 10)
    with pytest.raises(ArgumentError, match=r"force has shape \(5, 2\): must be \(10, n_wheels\)"):
        detect_liftoff(t, np.zeros((5, 2)))
    with pytest.raises(ArgumentError, match=r"airborne has shape \(10, 3\): must be \(10, 2\)"):
        detect_liftoff(t, np.zeros((10, 2)), np.zeros((10, 3), dtype=bool))


def test_time_at_position_behind_the_start() -> None:
    m = constant_speed(-10.0, Direction.LEFT_TO_RIGHT, 20.0)
    assert m.time_at_position(10.0) == pytest.approx(1.0)
    with pytest.raises(ArgumentError, match=r"^x = -20\.0: is behind the start position start_x = -10\.0 m"):
        m.time_at_position(-20.0)


def test_unknown_figure_name() -> None:
    result: Any = None  # not looked at before the names are checked
    with pytest.raises(ArgumentError, match=r"^figure names = \['nope'\]: unknown; choose from ") as info:
        next(figures.planned_figures(result, ["nope", FIGURE_NAMES[0]]))
    assert FIGURE_NAMES[-1] in str(info.value)


@pytest.mark.parametrize("fps", [0.0, -1.0, float("nan"), float("inf")])
def test_frame_rate_must_be_positive(fps: float) -> None:
    with pytest.raises(ArgumentError, match=r"^fps = .*: must be a positive number"):
        scene.frame_indices(np.linspace(0.0, 1.0, 11), fps)


GOOD_DETECTION = {"detector": "l_a", "t": 1.5, "x": 1.0}
GOOD_EVENT = {"detector": "l_a", "vehicle": "truck", "wheel": 0, "t": 1.5, "x": 1.0, "kind": "detected",
              "t_true": 1.49}


@pytest.mark.parametrize(("text", "message"), [
    ("{not json", r"^axle detection: not JSON \("),
    ("[1, 2]", r"^axle detection = \[1, 2\]: must be a JSON object$"),
    ('{"detector": "a", "t": 1}', r"^axle detection: missing field 'x'$"),
    (json.dumps({**GOOD_DETECTION, "t": "soon"}), r"^axle detection\.t = 'soon': must be a number$"),
    (json.dumps({**GOOD_DETECTION, "x": None}), r"^axle detection\.x = None: must be a number$"),
    ('{"detector": "a", "t": 1, "x": ' + "9" * 5000 + "}", r"^axle detection: not JSON \("),
])
def test_axle_detection_payload_errors(text: str, message: str) -> None:
    with pytest.raises(MessageDecodingError, match=message):
        AxleDetection.from_json(text)


def test_axle_payloads_that_parse() -> None:
    assert AxleDetection.from_json(json.dumps(GOOD_DETECTION)) == AxleDetection("l_a", 1.5, 1.0)
    assert AxleDetection.from_json(json.dumps({**GOOD_DETECTION, "t": "2.5"})).t == 2.5  # as before
    event = AxleEvent.from_json(json.dumps(GOOD_EVENT))
    assert (event.vehicle, event.wheel, event.t_true) == ("truck", 0, 1.49)
    assert np.isnan(AxleEvent.from_json(json.dumps({**GOOD_EVENT, "t_true": None})).t_true)


@pytest.mark.parametrize(("change", "message"), [
    ({"kind": "seen"}, r"^axle ground truth\.kind = 'seen': must be one of detected, missed, merged, false$"),
    ({"wheel": "front"}, r"^axle ground truth\.wheel = 'front': must be an integer$"),
    ({"wheel": float("inf")}, r"^axle ground truth\.wheel = inf: must be an integer$"),
    ({"t_true": [1]}, r"^axle ground truth\.t_true = \[1\]: must be a number$"),
])
def test_axle_ground_truth_payload_errors(change: dict[str, object], message: str) -> None:
    with pytest.raises(MessageDecodingError, match=message):
        AxleEvent.from_dict({**GOOD_EVENT, **change})


def test_vehicle_list_entry_errors() -> None:
    good = {"name": "truck", "axle_spacing": [0.0, 4.0], "static_axle_loads": [5e4, 7e4]}
    assert ros_decode.vehicle_info(json.dumps(good)).name == "truck"
    with pytest.raises(MessageDecodingError, match=r"vehicle list entry .*: missing field 'name'$"):
        ros_decode.vehicle_info(json.dumps({k: v for k, v in good.items() if k != "name"}))
    with pytest.raises(MessageDecodingError, match="non-empty and of equal length"):
        ros_decode.vehicle_info(json.dumps({**good, "static_axle_loads": [1.0]}))
    with pytest.raises(VbiError, match="vehicle list entry"):  # what the viewers catch
        ros_decode.vehicle_info("{")


def test_field_errors_carry_the_field_the_value_and_what_is_allowed(tmp_path: Any) -> None:
    from vbi_ros.errors import ScenarioError, field_error
    from vbi_ros.scenario.load import parse_scenario

    error = field_error(ScenarioError, "bridge.length", -3.0, "must be > 0 m")
    assert (error.field, error.value, error.allowed) == ("bridge.length", -3.0, "must be > 0 m")
    assert str(error) == "bridge.length = -3.0: must be > 0 m"
    from conftest import SCENARIOS

    text = (SCENARIOS / "e01_example.yaml").read_text().replace("elements: ", "elements: -", 1)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, SCENARIOS, "e01")
    assert info.value.field is not None and info.value.field.endswith("elements")
    assert isinstance(info.value.value, int) and info.value.value < 0
    assert f"{info.value.field} = {info.value.value}" in str(info.value)
    assert info.value.allowed and str(info.value).endswith(info.value.allowed)


def test_a_prefixed_error_keeps_its_fields() -> None:
    from vbi_ros.errors import ScenarioError, SolverError, field_error, prefixed

    inner = field_error(ScenarioError, "solver.dt", 0.0, "must be > 0 s")
    outer = prefixed(inner, "runs[3]")
    assert type(outer) is ScenarioError and str(outer) == "runs[3]: solver.dt = 0.0: must be > 0 s"
    assert (outer.field, outer.value, outer.allowed) == ("solver.dt", 0.0, "must be > 0 s")
    solver = prefixed(SolverError("diverged", step=7, t=0.07, iteration=3, residual=2.5), "e01")
    assert isinstance(solver, SolverError)
    assert (solver.step, solver.t, solver.iteration, solver.residual) == (7, 0.07, 3, 2.5)
