"""vbi-ros launch: graph description, supervisor, single-process mode, ament packaging files.

The nodes are the dummy modules of tests/launch_fixtures (the real bridge_solver and traffic
nodes are not needed). Every test that starts a node checks that no process is left behind.
"""

from __future__ import annotations

import ast
import configparser
import io
import json
import os
import re
import runpy
import signal
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest
import yaml

from vbi_ros.cli.main import main as cli_main
from vbi_ros.errors import VbiError
from vbi_ros.launch.graph import (
    NODE_MODULES,
    Execution,
    GraphSpec,
    NodeSpec,
    RerunMode,
    RerunTarget,
    graph_for_scenario,
    parse_override,
)
from vbi_ros.launch.params import (
    ParameterPassing,
    parameter_rule,
    params_document,
    ros_arguments,
)
from vbi_ros.launch.result import ExitStatus, LaunchResult, StopReason
from vbi_ros.launch.supervisor import Supervisor, SupervisorOptions

TESTS = Path(__file__).resolve().parents[1]  # tests/, where launch_fixtures is
REPO = TESTS.parent
E01 = REPO / "scenarios" / "e01_example.yaml"
FIXTURES = "launch_fixtures"
NODE_SCRIPTS = {"bridge_solver", "traffic", "recorder", "player", "rerun_bridge", "algorithm_runner",
                "campaign_solver"}


# -- helpers -----------------------------------------------------------------------------------
def _pythonpath() -> str:
    return os.pathsep.join([str(TESTS), *filter(None, [os.environ.get("PYTHONPATH")])])


def _graph(*nodes: NodeSpec, primary: str | None = None,
           execution: Execution = Execution.PROCESSES) -> GraphSpec:
    return GraphSpec(nodes, primary=primary, execution=execution,
                     env={"PYTHONPATH": _pythonpath()})


def _fixture(name: str, module: str | None = None, parameters: Mapping[str, Any] | None = None,
             env: Mapping[str, str] | None = None) -> NodeSpec:
    return NodeSpec(name=name, module=f"{FIXTURES}.{module or name}",
                    parameters=dict(parameters or {}), env=dict(env or {}))


def _alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (psutil-free, via /proc)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    state = stat.rsplit(")", 1)[1].split()[0]
    return state != "Z"


def _assert_gone(pids: Iterable[int], within: float = 5.0) -> None:
    deadline = time.monotonic() + within
    left = [p for p in pids if _alive(p)]
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = [p for p in left if _alive(p)]
    for pid in left:  # never leave them behind, even when failing
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f"processes still alive: {left}"


def _supervise(graph: GraphSpec, **options: Any) -> tuple[LaunchResult, str, str, dict[str, int]]:
    out, err = io.StringIO(), io.StringIO()
    options.setdefault("grace_s", 3.0)
    options.setdefault("terminate_grace_s", 1.0)
    supervisor = Supervisor(graph, SupervisorOptions(**options), stdout=out, stderr=err)
    result = supervisor.run()
    pids = supervisor.pids()
    _assert_gone(pids.values())
    return result, out.getvalue(), err.getvalue(), pids


class _Driver:
    """``python -m launch_fixtures.run_graph`` in a subprocess, output in files."""

    def __init__(self, tmp: Path, graph: Mapping[str, Any]) -> None:
        spec = tmp / "graph.json"
        spec.write_text(json.dumps(graph), encoding="utf-8")
        self.out_path, self.err_path = tmp / "out.txt", tmp / "err.txt"
        env = dict(os.environ, PYTHONPATH=_pythonpath())
        with open(self.out_path, "wb") as out, open(self.err_path, "wb") as err:
            self.proc = subprocess.Popen([sys.executable, "-m", f"{FIXTURES}.run_graph",
                                          str(spec)], stdout=out, stderr=err, env=env)

    def text(self) -> str:
        return self.out_path.read_text(errors="replace") + self.err_path.read_text(errors="replace")

    def wait_for(self, *patterns: str, timeout: float = 15.0) -> list[re.Match[str]]:
        deadline = time.monotonic() + timeout
        while True:
            text = self.text()
            found = [re.search(p, text) for p in patterns]
            if all(found):
                return [m for m in found if m is not None]
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.kill()
                raise AssertionError(f"did not see {patterns} in:\n{text}")
            time.sleep(0.05)

    def started_pids(self) -> dict[str, int]:
        return {m[1]: int(m[2]) for m in re.finditer(r"\[launch\] started (\w+) \(pid (\d+)\)",
                                                     self.text())}

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


# -- graph -------------------------------------------------------------------------------------
def test_default_graph_of_a_scenario() -> None:
    graph = graph_for_scenario(E01)
    assert graph.names == ("traffic", "bridge_solver")
    assert graph.primary == "bridge_solver" and graph.execution is Execution.PROCESSES
    solver = graph.node("bridge_solver")
    assert solver.module == "vbi_ros.nodes.bridge_solver"
    epoch = "2026-01-01T00:00:00.000Z"  # the documented default clock.epoch
    params = dict(solver.parameters)
    token = params.pop("run_token")
    assert params == {"scenario": str(E01), "rtf": 1.0, "scenario_vehicles": False,
                      "wait_for_vehicles": 2, "clock_epoch": epoch}
    assert graph.node("traffic").parameters == {"scenario": str(E01), "clock_epoch": epoch,
                                                "use_sim_time": True, "run_token": token}
    assert len(str(token)) == 12 and graph_for_scenario(E01).node("traffic").parameters["run_token"] != token
    assert graph.node("traffic").module == "vbi_ros.nodes.traffic"


def test_graph_waits_for_its_consumers_and_named_nodes(tmp_path: Path) -> None:
    """--record/--rerun/--algorithm nodes and every --wait-for node hold t = 0; every node that
    follows time runs on sim time; one explicit clock epoch for all (``now`` resolved once)."""
    graph = graph_for_scenario(E01, record_bag=tmp_path / "bag", rerun="spawn",
                               algorithm="driveby:window=2.5,name=x", algorithm_output=tmp_path / "r.json",
                               wait_for=["my_bwim", "/ns/other"], clock_epoch="2030-06-01T12:00:00+02:00")
    assert graph.names == ("recorder", "rerun_bridge", "algorithm_runner", "traffic", "bridge_solver")
    solver = graph.node("bridge_solver").parameters
    assert solver["wait_for_nodes"] == ["recorder", "rerun_bridge", "algorithm_runner", "my_bwim", "/ns/other"]
    assert {n.name for n in graph.nodes if n.parameters.get("use_sim_time")} == {
        "recorder", "rerun_bridge", "algorithm_runner", "traffic"}
    assert "use_sim_time" not in solver  # the solver is the clock
    assert {n.parameters["clock_epoch"] for n in graph.nodes} == {"2030-06-01T10:00:00.000Z"}
    runner = graph.node("algorithm_runner").parameters
    assert runner["algorithm"] == "driveby" and json.loads(str(runner["params"])) == {"window": 2.5, "name": "x"}
    assert runner["output"] == str(tmp_path / "r.json")
    now = graph_for_scenario(E01, clock_epoch="now").node("traffic").parameters["clock_epoch"]
    assert abs(datetime.fromisoformat(str(now).replace("Z", "+00:00")).timestamp() - time.time()) < 60
    with pytest.raises(VbiError, match="--wait-for"):
        graph_for_scenario(E01, wait_for=["bad name"])
    with pytest.raises(VbiError, match="clock-epoch"):
        graph_for_scenario(E01, clock_epoch="yesterday")
    with pytest.raises(VbiError, match="needs --algorithm"):
        graph_for_scenario(E01, algorithm_output="r.json")


def test_graph_with_recorder_rerun_and_overrides(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    graph = graph_for_scenario(
        os.path.relpath(E01, tmp_path), rtf=2, duration=12.5, record_bag="bag", rerun="out.rrd",
        single_process=True,
        extra=["bridge_solver.rtf=4", "traffic.seed=7", "traffic.names=[a, b]",
               "bridge_solver.sensors.rate=200"],
    )
    assert graph.names == ("recorder", "rerun_bridge", "traffic", "bridge_solver")
    assert graph.execution is Execution.SINGLE_PROCESS
    epoch = {"clock_epoch": "2026-01-01T00:00:00.000Z", "use_sim_time": True}
    assert graph.node("recorder").parameters == {
        "output": str(tmp_path / "bag"), "scenario": str(E01), "time_source": "sim", **epoch}
    assert graph.node("rerun_bridge").parameters == {
        "mode": "file", "output": str(tmp_path / "out.rrd"), **epoch}
    solver = graph.node("bridge_solver").parameters
    assert solver["rtf"] == 4.0 and isinstance(solver["rtf"], float)  # stays a double
    assert solver["duration"] == 12.5 and solver["sensors.rate"] == 200
    assert graph.node("traffic").parameters["seed"] == 7
    assert graph.node("traffic").parameters["names"] == ["a", "b"]
    assert RerunTarget.parse("serve") == RerunTarget(RerunMode.SERVE)
    assert graph_for_scenario(E01, rerun="spawn").node("rerun_bridge").parameters == {
        "mode": "spawn", **epoch}


def test_sensors_reach_every_node_that_reads_a_catalogue(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    traffic = REPO / "msgs_config" / "sensors_traffic.yaml"
    graph = graph_for_scenario(E01, record_bag=tmp_path / "bag", rerun="out.rrd", algorithm="driveby",
                               sensors=os.path.relpath(traffic))
    got = {name: graph.node(name).parameters.get("sensors") for name in graph.names}
    assert got == {"recorder": None, "rerun_bridge": str(traffic), "algorithm_runner": str(traffic),
                   "traffic": str(traffic), "bridge_solver": str(traffic)}
    assert "sensors" not in graph_for_scenario(E01).node("bridge_solver").parameters  # each node's default
    bad = tmp_path / "bad.yaml"
    bad.write_text(traffic.read_text().replace("topic: /vehicles/imu ", "topic: /vehicles/{id}/imu "))
    for path, message in ((tmp_path / "none.yaml", "no such sensor catalogue"), (bad, "only placeholder")):
        assert cli_main(["launch", str(E01), "--sensors", str(path), "--dry-run"]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.slow
def test_random_traffic_waits_for_the_vehicles_sent_before_t0() -> None:
    """Random traffic: the solver waits for the vehicles the traffic node sends at t = 0 (those
    starting within its lookahead), not for the scenario's vehicle count."""
    from vbi_ros.traffic.catalogue import load_catalogue
    from vbi_ros.traffic.defaults import default_spec, injection
    from vbi_ros.traffic.random_traffic import generate

    assert graph_for_scenario(E01).node("bridge_solver").parameters["wait_for_vehicles"] == 2
    for seed, lookahead in ((0, 30.0), (3, 60.0), (3, 0.5)):
        graph = graph_for_scenario(E01, extra=["traffic.mode=random", f"traffic.seed={seed}",
                                               f"traffic.lookahead={lookahead}"])
        starts = [injection(tv)[0] for tv in generate(
            default_spec(25.0, {"left_to_right": 600.0, "right_to_left": 600.0}, 600.0, seed),
            load_catalogue())]
        want = sum(1 for t in starts if t <= lookahead)
        assert graph.node("bridge_solver").parameters["wait_for_vehicles"] == want
        assert want < len(starts)
    chosen = graph_for_scenario(E01, extra=["traffic.mode=random", "bridge_solver.wait_for_vehicles=3"])
    assert chosen.node("bridge_solver").parameters["wait_for_vehicles"] == 3
    # With --duration, the arrivals end with the run (the solver refuses later starts), unless set.
    assert graph_for_scenario(E01, duration=40.0, extra=["traffic.mode=random"]).node(
        "traffic").parameters["traffic_duration"] == 40.0
    assert graph_for_scenario(E01, duration=40.0, extra=["traffic.mode=random", "traffic.traffic_duration=20"]).node(
        "traffic").parameters["traffic_duration"] == 20
    assert "traffic_duration" not in graph_for_scenario(E01, duration=40.0).node("traffic").parameters


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"scenario_path": "no/such.yaml"}, "no such file"),
    ({"rtf": -1.0}, "rtf"),
    ({"duration": -1.0}, "duration"),
    ({"rerun": "viewer"}, "--rerun"),
    ({"extra": ["nosuch.x=1"]}, "not in the graph"),
    ({"extra": ["traffic=1"]}, "NODE.PARAM=VALUE"),
    ({"extra": ["traffic.x=[]"]}, "empty list"),
    ({"extra": ["traffic.x=[1, a]"]}, "one type"),
])
def test_graph_errors_are_one_line(kwargs: dict[str, Any], message: str) -> None:
    kwargs.setdefault("scenario_path", E01)
    with pytest.raises(VbiError, match=re.escape(message)) as info:
        graph_for_scenario(**kwargs)
    assert "\n" not in str(info.value)


def test_wait_for_vehicles_counts_the_yaml_list(tmp_path: Path) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: x\nvehicles: [{name: a}, {name: b}, {name: c}]\n")
    assert graph_for_scenario(scenario).node("bridge_solver").parameters["wait_for_vehicles"] == 3
    scenario.write_text("name: x\n")
    assert graph_for_scenario(scenario).node("bridge_solver").parameters["wait_for_vehicles"] == 0
    scenario.write_text("vehicles: 3\n")
    with pytest.raises(VbiError, match="must be a list"):
        graph_for_scenario(scenario)


def test_graph_spec_validation() -> None:
    node = NodeSpec("a", "m.a")
    with pytest.raises(VbiError, match="unique"):
        GraphSpec((node, node))
    with pytest.raises(VbiError, match="primary"):
        GraphSpec((node,), primary="b")
    with pytest.raises(VbiError, match="node name"):
        NodeSpec("1bad", "m")
    with pytest.raises(VbiError, match="module"):
        NodeSpec("ok", "not a module")
    assert parse_override("a.b.c=yes") == ("a", "b.c", True)
    assert parse_override("a.b='1.0'") == ("a", "b", "1.0")


def test_params_document_and_rules_keep_types() -> None:
    params: dict[str, Any] = {"s": "1.0", "f": 2.0, "i": 3, "b": True, "l": ["x", "y z"],
                              "d": [1.0, 2.5], "odd": "a: #b"}
    doc = yaml.safe_load(params_document(params))
    assert doc == {"/**": {"ros__parameters": params}}
    for name, value in params.items():
        rule = parameter_rule(name, value)
        key, _, text = rule.partition(":=")
        assert key == name and "\n" not in text and yaml.safe_load(text) == value
    args = ros_arguments(NodeSpec("n", "m", ros_args=("--ros-args", "--log-level", "debug")),
                         Path("/tmp/n.yaml"))
    assert args == ["--ros-args", "-r", "__node:=n", "--params-file", "/tmp/n.yaml",
                    "--log-level", "debug"]


# -- supervisor --------------------------------------------------------------------------------
def test_primary_exit_stops_the_others_and_prefixes_logs(ros_domain_id: int) -> None:
    graph = _graph(_fixture("listener"),
                   _fixture("talker", parameters={"count": 3, "period": 0.1}),
                   primary="talker")
    result, out, err, pids = _supervise(graph)
    assert result.status == 0 and result.reason is StopReason.PRIMARY_DONE, (result, err)
    assert result.exit_codes == {"listener": 0, "talker": 0}
    assert "[talker] sent 3" in out
    assert re.search(r"^\[listener\] listener finished after \d+ messages$", out, re.M)
    assert f"[launch] started listener (pid {pids['listener']})" in err
    assert "[launch] stopping listener" in err
    assert all(line.startswith(("[talker] ", "[listener] ")) for line in out.splitlines())


def test_crashing_node_stops_the_rest_and_is_named(ros_domain_id: int) -> None:
    graph = _graph(_fixture("listener"), _fixture("crasher", parameters={"delay": 1.0}),
                   _fixture("talker", parameters={"count": 1000}), primary="talker")
    result, out, err, _ = _supervise(graph)
    assert result.status == int(ExitStatus.NODE_FAILED) == 1
    assert result.reason is StopReason.NODE_FAILED
    assert result.message == "node 'crasher' failed: exit code 3"
    assert result.exit_codes["crasher"] == 3
    assert result.exit_codes["listener"] == 0 and result.exit_codes["talker"] == 0
    assert "[crasher] crasher failing with 3" in err  # stderr is forwarded with the prefix too


def test_escalation_sigterm_then_sigkill(ros_domain_id: int) -> None:
    graph = _graph(_fixture("stubborn", env={"STUBBORN_IGNORE": "INT,TERM"}),
                   _fixture("talker", parameters={"count": 5}), primary="talker")
    result, _, err, pids = _supervise(graph, grace_s=0.5, terminate_grace_s=0.5)
    assert "stubborn still running after SIGINT + 0.5 s; sending SIGTERM" in err
    assert "stubborn still running after SIGTERM + 0.5 s; sending SIGKILL" in err
    assert result.status == 1 and "did not stop cleanly" in result.message
    assert "'stubborn'" in result.message and "SIGKILL" in result.message
    assert result.exit_codes["stubborn"] == -signal.SIGKILL
    assert not _alive(pids["stubborn"])


def test_wall_time_limit(ros_domain_id: int) -> None:
    result, _, _, _ = _supervise(_graph(_fixture("listener")), timeout_s=1.0)
    assert result.status == int(ExitStatus.TIMEOUT) == 124 and result.reason is StopReason.TIMEOUT
    # SIGINT stops a running listener with 0; on a busy machine it may still be importing
    # after 1 s, and a node stopped while it starts exits 128 + SIGINT.
    assert result.exit_codes in ({"listener": 0}, {"listener": 128 + int(signal.SIGINT)})


@pytest.mark.parametrize("passing", list(ParameterPassing))
def test_parameters_reach_rclpy(ros_domain_id: int, passing: ParameterPassing) -> None:
    params = {"text": "hello world: #1", "number": 2.5, "count": 7, "flag": True,
              "names": ["x", "y z"], "values": [1.0, 2.5], "numeric_text": "1.0",
              "nested.rate": 3.0,
              # run tokens are hex: rcl would read these two as a double and an integer
              "exponent_text": "272228872e45", "digit_text": "123456789012", "text_list": ["1e5", "7"]}
    graph = _graph(_fixture("echo2", "param_echo", parameters=params))
    result, out, err, _ = _supervise(graph, parameter_passing=passing)
    assert result.status == 0 and result.reason is StopReason.ALL_DONE, err
    for name, value in params.items():
        assert f"[echo2] PARAM {name}={value!r}" in out, out
    assert "[echo2] NAME /echo2" in out


def _driver_graph(nodes: list[NodeSpec], **extra: Any) -> dict[str, Any]:
    return {"nodes": [{"name": n.name, "module": n.module, "parameters": dict(n.parameters),
                       "env": dict(n.env)} for n in nodes], **extra}


def test_sigint_to_the_launcher_stops_everything(ros_domain_id: int, tmp_path: Path) -> None:
    nodes = [_fixture("listener"), _fixture("stubborn"), _fixture("spawner")]
    driver = _Driver(tmp_path, _driver_graph(nodes, primary=None, grace=1.0,
                                             terminate_grace=1.0))
    try:
        grand = driver.wait_for(r"\[listener\] listener pid=", r"\[stubborn\] stubborn ready",
                                r"grandchild pid=(\d+)")[2]
        pids = [*driver.started_pids().values(), int(grand[1])]
        assert len(pids) == 4 and all(_alive(p) for p in pids)
        driver.proc.send_signal(signal.SIGINT)
        assert driver.proc.wait(timeout=15) == 130
    finally:
        driver.kill()
    text = driver.text()
    assert "stubborn still running after SIGINT + 1 s; sending SIGTERM" in text  # escalation
    assert "spawner left processes behind" in text                                # process group
    assert "[listener] listener finished" in text                                # clean stop
    assert "RESULT 130 interrupted interrupted by SIGINT" in text
    _assert_gone(pids, within=1.0)


def test_sigterm_to_the_launcher(ros_domain_id: int, tmp_path: Path) -> None:
    driver = _Driver(tmp_path, _driver_graph([_fixture("listener")]))
    try:
        driver.wait_for(r"\[listener\] listener pid=")
        pids = list(driver.started_pids().values())
        driver.proc.send_signal(signal.SIGTERM)
        assert driver.proc.wait(timeout=15) == 143
    finally:
        driver.kill()
    _assert_gone(pids, within=1.0)


def test_nodes_do_not_outlive_a_killed_launcher(ros_domain_id: int, tmp_path: Path) -> None:
    driver = _Driver(tmp_path, _driver_graph([_fixture("listener"), _fixture("stubborn")]))
    try:
        driver.wait_for(r"\[listener\] listener pid=", r"\[stubborn\] stubborn ready")
        pids = list(driver.started_pids().values())
        driver.proc.kill()  # SIGKILL: no clean-up code runs in the launcher
        driver.proc.wait(timeout=5)
    finally:
        driver.kill()
    _assert_gone(pids, within=5.0)  # PR_SET_PDEATHSIG delivered SIGHUP to each node


# -- single process ----------------------------------------------------------------------------
def test_single_process_runs_nodes_in_one_executor(ros_domain_id: int,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from vbi_ros.launch.single_process import run_single_process

    graph = _graph(_fixture("listener"), _fixture("talker", parameters={"count": 6,
                                                                        "period": 0.05}),
                   primary="talker", execution=Execution.SINGLE_PROCESS)
    result = run_single_process(graph)
    out = capsys.readouterr().out
    assert result.status == 0 and result.reason is StopReason.PRIMARY_DONE, result
    assert f"talker pid={os.getpid()}" in out and f"listener pid={os.getpid()}" in out
    assert "sent 6" in out and "heard hello" in out
    assert "listener finished after" in out  # finish() called on the way out


def test_single_process_node_local_parameters(ros_domain_id: int,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from vbi_ros.launch.single_process import run_single_process

    graph = _graph(_fixture("echo_a", "param_echo", parameters={"count": 11}),
                   _fixture("echo_b", "param_echo", parameters={"text": "bee"}),
                   execution=Execution.SINGLE_PROCESS)
    result = run_single_process(graph)
    out = capsys.readouterr().out
    assert result.status == 0 and result.reason is StopReason.ALL_DONE
    blocks = out.split("NAME ")
    assert "/echo_a" in blocks[1] and "/echo_b" in blocks[2]
    assert "PARAM count=11" in blocks[0] and "PARAM text='default'" in blocks[0]
    assert "PARAM count=1" in blocks[1] and "PARAM text='bee'" in blocks[1]


def test_single_process_failure_and_convention(ros_domain_id: int) -> None:
    from vbi_ros.launch.single_process import run_single_process

    graph = _graph(_fixture("listener"), _fixture("crasher", parameters={"delay": 0.3}),
                   execution=Execution.SINGLE_PROCESS)
    result = run_single_process(graph, stderr=io.StringIO())
    assert result.status == 1 and result.message == "node 'crasher' failed: exit code 3"
    with pytest.raises(VbiError, match="has no make_node"):
        run_single_process(_graph(_fixture("no_factory")))
    with pytest.raises(VbiError, match="not found"):
        run_single_process(_graph(NodeSpec("x", "launch_fixtures.nonexistent")))


# -- CLI ---------------------------------------------------------------------------------------
def test_cli_missing_scenario_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["launch", "no_such_scenario.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such scenario file" in err


def test_cli_bad_override_and_rerun(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["launch", str(E01), "--set", "nosuch.x=1"]) == 2
    assert cli_main(["launch", str(E01), "--rerun", "viewer"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "nosuch" in err[0] and "--rerun" in err[1]


def test_cli_dry_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["launch", str(E01), "--dry-run", "--rtf", "2", "--record",
                     str(tmp_path / "bag"), "--set", "traffic.seed=3"]) == 0
    out = capsys.readouterr().out
    assert "-m vbi_ros.nodes.bridge_solver --ros-args -r __node:=bridge_solver" in out
    assert "wait_for_vehicles: 2" in out and "rtf: 2.0" in out and "seed: 3" in out
    assert "# bridge_solver (primary)" in out and "-m vbi_ros.nodes.recorder" in out


def test_cli_checks_node_modules() -> None:
    from vbi_ros.cli.cmd_launch import _check_modules

    _check_modules(["vbi_ros.nodes.recorder"])
    with pytest.raises(VbiError, match="not installed"):
        _check_modules(["vbi_ros.nodes.no_such_node"])


# -- ament_python packaging --------------------------------------------------------------------
def _setup_kwargs(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    import setuptools

    captured: dict[str, Any] = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: captured.update(kw))
    monkeypatch.chdir(REPO)
    runpy.run_path(str(REPO / "setup.py"), run_name="__main__")
    return captured


def _console_scripts(kwargs: Mapping[str, Any]) -> dict[str, str]:
    entries = kwargs["entry_points"]["console_scripts"]
    return {name.strip(): target.strip() for name, _, target in
            (entry.partition("=") for entry in entries)}


def test_package_xml_format_3() -> None:
    root = ET.parse(REPO / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    tags = [child.tag for child in root]
    # format-3 schema: name, version, description, maintainer+, license+ come first, in order
    head = [t for t in tags if t in ("name", "version", "description", "maintainer", "license")]
    assert head[:3] == ["name", "version", "description"]
    assert head[3:] == sorted(head[3:], key=lambda t: t != "maintainer") and "license" in head
    assert tags.index("license") < min(tags.index(t) for t in tags if t.endswith("depend"))
    assert root.findtext("name") == "vbi_ros"
    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    assert root.findtext("version") == version
    for maintainer in root.findall("maintainer"):
        assert re.fullmatch(r"[^@\s]+@[^@\s]+\.[a-z]{2,}", maintainer.get("email", ""))
        assert (maintainer.text or "").strip()
    depends = {e.text for e in root.findall("exec_depend")}
    assert depends >= {"rclpy", "sensor_msgs", "std_msgs", "geometry_msgs",
                       "visualization_msgs", "diagnostic_msgs", "rosgraph_msgs",
                       "trajectory_msgs", "python3-numpy", "python3-scipy", "python3-yaml"}
    assert root.findtext("export/build_type") == "ament_python"


def test_setup_cfg_and_resource_marker() -> None:
    config = configparser.ConfigParser(interpolation=None)
    config.read(REPO / "setup.cfg")
    assert config["develop"]["script_dir"] == "$base/lib/vbi_ros"
    assert config["install"]["install_scripts"] == "$base/lib/vbi_ros"
    marker = REPO / "resource" / "vbi_ros"
    assert marker.is_file() and marker.stat().st_size == 0


def test_setup_py_data_files_and_console_scripts(monkeypatch: pytest.MonkeyPatch) -> None:
    kwargs = _setup_kwargs(monkeypatch)
    data = dict(kwargs["data_files"])
    assert data["share/ament_index/resource_index/packages"] == ["resource/vbi_ros"]
    assert data["share/vbi_ros"] == ["package.xml"]
    assert "launch/vbi_ros.launch.py" in data["share/vbi_ros/launch"]
    assert "scenarios/e01_example.yaml" in data["share/vbi_ros/scenarios"]
    assert "scenarios/profiles/e01_profile.npz" in data["share/vbi_ros/scenarios/profiles"]
    for target, files in kwargs["data_files"]:
        assert files, target
        for path in files:
            assert (REPO / path).is_file() and not Path(path).is_absolute()
            if target.startswith("share/vbi_ros/") and not target.endswith("/launch"):
                assert target == "share/vbi_ros/" + path.rsplit("/", 1)[0]
    scripts = _console_scripts(kwargs)
    assert set(scripts) == NODE_SCRIPTS
    for name, target in scripts.items():
        assert target == f"vbi_ros.nodes.{name}:main"
    for name, module in NODE_MODULES.items():  # the launcher runs the same modules
        assert scripts[name] == f"{module}:main"


def test_launch_file_statically(monkeypatch: pytest.MonkeyPatch) -> None:
    tree = ast.parse((REPO / "launch" / "vbi_ros.launch.py").read_text())
    functions = {f.name for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                for a in n.names}
    assert {"LaunchDescription", "DeclareLaunchArgument", "Node"} <= imported

    def calls(name: str) -> list[ast.Call]:
        return [c for c in ast.walk(tree) if isinstance(c, ast.Call)
                and isinstance(c.func, ast.Name) and c.func.id == name]

    arguments = {c.args[0].value for c in calls("DeclareLaunchArgument")
                 if c.args and isinstance(c.args[0], ast.Constant)}
    assert {"scenario", "rtf", "duration", "record"} <= arguments
    executables = set()
    for call in calls("Node"):
        keywords = {k.arg: k.value for k in call.keywords}
        exe = keywords["executable"]
        assert isinstance(exe, ast.Constant)
        executables.add(exe.value)
        name = keywords["name"]
        assert isinstance(name, ast.Constant) and name.value == exe.value
        assert isinstance(keywords["package"], (ast.Name, ast.Constant))
    assert {"bridge_solver", "traffic"} <= executables
    assert executables <= set(_console_scripts(_setup_kwargs(monkeypatch)))
    assert executables <= set(NODE_MODULES)


def test_pyproject_lists_the_node_scripts() -> None:
    # setuptools ignores setup.py's entry_points when pyproject has [project.scripts]
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert {name: scripts.get(name) for name in NODE_SCRIPTS} == {
        name: f"vbi_ros.nodes.{name}:main" for name in NODE_SCRIPTS}


class _Recorded:
    """Stand-in for a launch / launch_ros class: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


def test_launch_file_builds_the_graph_with_stub_launch_modules(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import types

    class LaunchConfiguration:
        def __init__(self, name: str) -> None:
            self.name = name

        def perform(self, context: Any) -> str:
            return str(context.values[self.name])

    names = {"launch": ["LaunchDescription"], "launch.actions":
             ["DeclareLaunchArgument", "OpaqueFunction", "Shutdown"],
             "launch.launch_context": ["LaunchContext"], "launch.substitutions": [],
             "launch_ros": [], "launch_ros.actions": ["Node"]}
    for module_name, classes in names.items():
        module = types.ModuleType(module_name)
        for cls in classes:
            setattr(module, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module_name, module)
    sys.modules["launch.substitutions"].LaunchConfiguration = LaunchConfiguration  # type: ignore[attr-defined]
    namespace = runpy.run_path(str(REPO / "launch" / "vbi_ros.launch.py"))
    description = namespace["generate_launch_description"]()
    entities = description.args[0]
    defaults = {e.args[0]: e.kwargs.get("default_value", "") for e in entities
                if type(e).__name__ == "DeclareLaunchArgument"}
    opaque = next(e for e in entities if type(e).__name__ == "OpaqueFunction")

    def nodes(**values: str) -> dict[str, dict[str, Any]]:
        context = types.SimpleNamespace(values={**defaults, **values})
        return {n.kwargs["name"]: n.kwargs for n in opaque.kwargs["function"](context)}

    basic = nodes(scenario=str(E01))
    assert list(basic) == ["traffic", "bridge_solver"]
    def without_token(params: Mapping[str, Any]) -> dict[str, Any]:
        return {k: v for k, v in params.items() if k != "run_token"}  # one fresh token per launch

    assert [without_token(p) for p in basic["bridge_solver"]["parameters"]] == [
        without_token(graph_for_scenario(E01).node("bridge_solver").parameters)]
    assert type(basic["bridge_solver"]["on_exit"][0]).__name__ == "Shutdown"
    full = nodes(scenario=str(E01), rtf="2", duration="3", record=str(tmp_path / "bag"))
    assert list(full) == ["recorder", "traffic", "bridge_solver"]
    assert full["bridge_solver"]["parameters"][0]["duration"] == 3.0
    assert full["recorder"]["parameters"][0]["output"] == str(tmp_path / "bag")


def test_single_process_launch_with_a_recorder_writes_the_whole_bag(ros_domain_id: int, tmp_path: Path) -> None:
    """``--single-process --record``: every node module has a make_node, the recorder included;
    the bag (read with rosbags) holds what bridge_solver says it published."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "bag"
    out = subprocess.run([sys.executable, "-m", "vbi_ros.cli.main", "launch", str(E01), "--duration", "1",
                          "--rtf", "0", "--record", str(bag), "--single-process"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    published = int(re.search(r"(\d+) messages published", out.stdout + out.stderr).group(1))  # type: ignore[union-attr]
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        solver_topics = [c for c in reader.connections if c.topic.startswith(("/clock", "/bridge/", "/vehicles/",
                                                                               "/ground_truth/"))]
        assert sum(c.msgcount for c in solver_topics) == published


@pytest.mark.slow
def test_long_random_traffic_with_a_topic_per_vehicle_gets_one_note(capsys: pytest.CaptureFixture[str]) -> None:
    from vbi_ros.cli.cmd_launch import _note_topic_growth

    traffic = str(REPO / "msgs_config" / "sensors_traffic.yaml")
    cases = ((["traffic.mode=random"], None, None, True), (["traffic.mode=random"], 3600.0, None, True),
             (["traffic.mode=random"], 600.0, None, False), (["traffic.mode=random"], None, traffic, False),
             ([], None, None, False))
    for extra, duration, sensors, noted in cases:
        graph = graph_for_scenario(E01, duration=duration, extra=extra, sensors=sensors)
        _note_topic_growth(graph, duration)
        err = capsys.readouterr().err
        assert (err.count("sensors_traffic.yaml") == 1) is noted, (extra, duration, sensors, err)
