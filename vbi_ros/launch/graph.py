"""A pure description of a vbi_ros node graph: which nodes run, from which module, with what.

Nothing here starts a process or imports rclpy; :mod:`vbi_ros.launch.supervisor` (one process
per node) and :mod:`vbi_ros.launch.single_process` (one executor) run a :class:`GraphSpec`, and
``launch/vbi_ros.launch.py`` turns the same description into launch_ros actions.

The default graph of a scenario (:func:`graph_for_scenario`) is data-driven: node names and
modules are in :data:`NODE_MODULES`, the start order in :data:`START_ORDER`, and each node's
parameters are built in one small function, so adapting to the nodes' final parameter names is
a one-line change. Nodes are started in :data:`START_ORDER` - consumers (recorder, Rerun bridge)
first so they are subscribed before the simulation starts, the primary node last.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path

import yaml

from vbi_ros.errors import ScenarioError, VbiError

#: A ROS parameter value: a scalar or a homogeneous list of scalars (``[]`` cannot be typed).
Scalar = bool | int | float | str
ParamValue = Scalar | Sequence[bool] | Sequence[int] | Sequence[float] | Sequence[str]

BRIDGE_SOLVER = "bridge_solver"
TRAFFIC = "traffic"
RECORDER = "recorder"
RERUN_BRIDGE = "rerun_bridge"
ALGORITHM_RUNNER = "algorithm_runner"

#: Node name -> Python module run with ``python -m`` (and imported in single-process mode).
NODE_MODULES: Mapping[str, str] = {
    BRIDGE_SOLVER: "vbi_ros.nodes.bridge_solver",
    TRAFFIC: "vbi_ros.nodes.traffic",
    RECORDER: "vbi_ros.nodes.recorder",
    RERUN_BRIDGE: "vbi_ros.nodes.rerun_bridge",
    ALGORITHM_RUNNER: "vbi_ros.nodes.algorithm_runner",
}

#: The module of ``bridge_solver`` in a campaign's graph (:func:`graph_for_campaign`).
CAMPAIGN_SOLVER_MODULE = "vbi_ros.nodes.campaign_solver"

#: Top-level fields of a campaign file that no scenario has (scenarios forbid unknown fields).
CAMPAIGN_FIELDS = frozenset({"start", "days", "segment"})

#: Start order of the default graph (nodes not in the graph are skipped).
START_ORDER: tuple[str, ...] = (RECORDER, RERUN_BRIDGE, ALGORITHM_RUNNER, TRAFFIC, BRIDGE_SOLVER)

#: Nodes that follow sim time (``use_sim_time: true``); the bridge solver is the clock.
SIM_TIME_NODES: frozenset[str] = frozenset({TRAFFIC, RECORDER, RERUN_BRIDGE, ALGORITHM_RUNNER})
CATALOGUE_NODES: tuple[str, ...] = (BRIDGE_SOLVER, TRAFFIC, RERUN_BRIDGE, ALGORITHM_RUNNER)
"""The nodes that read the topic/sensor catalogue (their ``sensors`` parameter)."""

#: The node whose successful exit (status 0) ends the whole launch.
PRIMARY_NODE = BRIDGE_SOLVER

_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_PARAM_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*\Z")


class Execution(Enum):
    """How the graph runs."""

    PROCESSES = "processes"            #: one process per node (the default)
    SINGLE_PROCESS = "single_process"  #: all nodes in one process, one SingleThreadedExecutor


class RerunMode(Enum):
    """What the Rerun bridge does with the stream (``--rerun spawn|serve|FILE.rrd``)."""

    SPAWN = "spawn"  #: start a native viewer
    SERVE = "serve"  #: serve the web viewer on localhost
    FILE = "file"    #: write a .rrd recording


@dataclass(frozen=True)
class RerunTarget:
    """A parsed ``--rerun`` value."""

    mode: RerunMode
    path: Path | None = None  #: the .rrd file, for :attr:`RerunMode.FILE`

    @staticmethod
    def parse(text: str) -> RerunTarget:
        """``spawn``, ``serve`` or a path ending in ``.rrd``; raises :class:`VbiError`."""
        value = text.strip()
        if value in (RerunMode.SPAWN.value, RerunMode.SERVE.value):
            return RerunTarget(RerunMode(value))
        if value.lower().endswith(".rrd") and len(value) > 4:
            return RerunTarget(RerunMode.FILE, Path(value).expanduser().resolve())
        raise VbiError(f"--rerun = {text!r}: one of spawn, serve or a FILE.rrd path")


@dataclass(frozen=True)
class NodeSpec:
    """One node: its ROS name, the module that implements it, and how it is configured.

    ``ros_args`` are extra ROS arguments (remaps, ``--log-level``...), appended after the
    launcher's own; ``parameters`` become the node's ``ros__parameters``; ``env`` is added to
    the node's environment (multi-process mode).
    """

    name: str
    module: str
    ros_args: tuple[str, ...] = ()
    parameters: Mapping[str, ParamValue] = field(default_factory=dict)
    env: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not _NODE_NAME.match(self.name):
            raise VbiError(f"node name = {self.name!r}: letters, digits and _, not starting "
                           "with a digit")
        if not self.module or any(not part.isidentifier() for part in self.module.split(".")):
            raise VbiError(f"node {self.name}: module = {self.module!r}: a dotted module name")
        for key, value in self.parameters.items():
            check_parameter(self.name, key, value)

    def with_parameter(self, key: str, value: ParamValue) -> NodeSpec:
        """A copy with ``key`` set (an int given for a float parameter stays a float)."""
        old = self.parameters.get(key)
        if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        return replace(self, parameters={**self.parameters, key: value})


@dataclass(frozen=True)
class GraphSpec:
    """The nodes to run (in start order), the primary node and the execution mode.

    When the node named :attr:`primary` exits with status 0 the launch is over: the others are
    stopped and the launcher exits 0. With no primary, the launch ends when every node has
    exited (0 if all exited 0).
    """

    nodes: tuple[NodeSpec, ...]
    primary: str | None = None
    execution: Execution = Execution.PROCESSES
    env: Mapping[str, str] = field(default_factory=dict)  #: added to every node's environment

    def __post_init__(self) -> None:
        if not self.nodes:
            raise VbiError("the graph has no nodes")
        names = [n.name for n in self.nodes]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise VbiError(f"node names must be unique; repeated: {', '.join(duplicates)}")
        if self.primary is not None and self.primary not in names:
            raise VbiError(f"primary = {self.primary!r}: not a node of the graph "
                           f"({', '.join(names)})")

    @property
    def names(self) -> tuple[str, ...]:
        """Node names in start order."""
        return tuple(n.name for n in self.nodes)

    def node(self, name: str) -> NodeSpec:
        """The node called ``name``; raises :class:`VbiError`."""
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise VbiError(f"node {name!r}: not in the graph; nodes: {', '.join(self.names)}")

    def with_parameter(self, node: str, key: str, value: ParamValue) -> GraphSpec:
        """A copy with one parameter of one node set."""
        target = self.node(node).with_parameter(key, value)
        return replace(self, nodes=tuple(target if n.name == node else n for n in self.nodes))

    def with_overrides(self, overrides: Iterable[str]) -> GraphSpec:
        """Apply ``NODE.PARAM=VALUE`` texts in order (see :func:`parse_override`)."""
        graph = self
        for text in overrides:
            node, key, value = parse_override(text)
            graph.node(node)  # a clear error for an unknown node
            graph = graph.with_parameter(node, key, value)
        return graph


def check_parameter(node: str, key: str, value: object) -> None:
    """Raise :class:`VbiError` unless ``value`` can be a ROS parameter called ``key``."""
    if not _PARAM_NAME.match(key):
        raise VbiError(f"node {node}: parameter name = {key!r}: letters, digits, _ and dots")
    if isinstance(value, (bool, int, float, str)):
        return
    if isinstance(value, (list, tuple)):
        if not value:
            raise VbiError(f"node {node}: parameter {key} = []: an empty list has no ROS type; "
                           "leave the parameter out instead")
        kinds = {bool if isinstance(v, bool) else type(v) for v in value}
        if len(kinds) == 1 and kinds <= {bool, int, float, str}:
            return
        raise VbiError(f"node {node}: parameter {key} = {value!r}: a list must hold one type "
                       "(bool, int, float or str)")
    raise VbiError(f"node {node}: parameter {key} = {value!r}: a bool, int, float, str or a "
                   "list of one of these")


def parse_override(text: str) -> tuple[str, str, ParamValue]:
    """``NODE.PARAM=VALUE`` -> (node, param, value); VALUE is YAML like ROS's ``-p`` rules.

    The node name is everything before the first dot, so parameter names may be nested
    (``bridge_solver.sensors.rate=200``). ``x=1.0`` is a float, ``x=on`` a bool, ``x='1'`` a str.
    """
    target, sep, raw = text.partition("=")
    node, dot, key = target.strip().partition(".")
    if not sep or not dot or not node or not key:
        raise VbiError(f"--set {text!r}: expected NODE.PARAM=VALUE, e.g. bridge_solver.rtf=2.0")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise VbiError(f"--set {text!r}: VALUE is not valid YAML ({exc.__class__.__name__})") from None
    if isinstance(value, list):
        value = list(value)
    check_parameter(node, key, value)
    return node, key, value


def _scenario_yaml(scenario_path: Path) -> dict[str, object]:
    """The scenario file as a mapping (no schema check: the nodes validate it)."""
    try:
        data = yaml.safe_load(scenario_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"scenario = {str(scenario_path)!r}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"scenario = {str(scenario_path)!r}: cannot read: {exc}") from None
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"scenario = {str(scenario_path)!r}: invalid YAML: {first}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario = {str(scenario_path)!r}: must be a YAML mapping")
    return data


def count_vehicles(scenario_path: Path) -> int:
    """Length of the scenario file's ``vehicles:`` list (0 if absent); no other processing."""
    vehicles = _scenario_yaml(scenario_path).get("vehicles", [])
    if vehicles is None:
        return 0
    if not isinstance(vehicles, list):
        raise ScenarioError(f"vehicles = {vehicles!r}: must be a list")
    return len(vehicles)


def resolve_epoch(scenario_path: Path, override: str | None = None) -> str:
    """The clock epoch of a launch, as an explicit ISO 8601 date-time every node gets:
    ``override`` (``--clock-epoch``), else the scenario's ``clock.epoch``, else the default;
    ``now`` is resolved here, once, so that all nodes agree."""
    from vbi_ros.simtime import DEFAULT_EPOCH, format_epoch, parse_epoch

    if override is not None and override.strip():
        text, field = override, "--clock-epoch"
    else:
        clock = _scenario_yaml(scenario_path).get("clock") or {}
        text = str(clock.get("epoch", DEFAULT_EPOCH)) if isinstance(clock, dict) else DEFAULT_EPOCH
        field = "clock.epoch"
    return format_epoch(parse_epoch(text, field))


# -- the default graph: one small function per node ----------------------------------------
def _bridge_solver(scenario: Path, rtf: float, duration: float | None, vehicles: int
                   ) -> dict[str, ParamValue]:
    # traffic (schedule mode) injects the scenario's vehicles, so the solver must not add them
    # itself and waits for that many injections before t = 0.
    params: dict[str, ParamValue] = {
        "scenario": str(scenario),
        "rtf": float(rtf),
        "scenario_vehicles": False,
        "wait_for_vehicles": int(vehicles),
    }
    if duration is not None:  # absent: the node's own default (run until stopped)
        params["duration"] = float(duration)
    return params


def _traffic(scenario: Path) -> dict[str, ParamValue]:
    return {"scenario": str(scenario)}


def _recorder(scenario: Path, bag: Path) -> dict[str, ParamValue]:
    # Names from vbi_ros/nodes/recorder.py: output (bag folder), scenario (stored in the bag),
    # time_source (the bridge solver publishes /clock, so record on sim time).
    return {"output": str(bag), "scenario": str(scenario), "time_source": "sim"}


def _rerun_bridge(target: RerunTarget) -> dict[str, ParamValue]:
    params: dict[str, ParamValue] = {"mode": target.mode.value}
    if target.path is not None:
        params["output"] = str(target.path)
    return params


@dataclass(frozen=True)
class AlgorithmSpec:
    """A parsed ``--algorithm NAME[:PARAM=VALUE,...]``: the algorithm (``bwim``, ``driveby``,
    ``module:Class``, ``file.py:Class``) and its parameters (values are YAML scalars)."""

    name: str
    params: Mapping[str, object] = field(default_factory=dict)

    @staticmethod
    def parse(text: str) -> AlgorithmSpec:
        """``bwim``, ``driveby:window=2.0,band=0.5``, ``pkg.mod:Class:k=1``. The parameters
        follow the last ``:`` when that part holds ``=``. Raises :class:`VbiError`."""
        value = text.strip()
        head, sep, tail = value.rpartition(":")
        params: dict[str, object] = {}
        if sep and "=" in tail:
            for item in tail.split(","):
                key, eq, raw = item.partition("=")
                if not eq or not key.strip() or not _PARAM_NAME.match(key.strip()):
                    raise VbiError(f"--algorithm {text!r}: parameter {item!r} is not KEY=VALUE")
                try:
                    params[key.strip()] = yaml.safe_load(raw) if raw.strip() else ""
                except yaml.YAMLError:
                    raise VbiError(f"--algorithm {text!r}: value of {key.strip()} is not valid YAML") from None
            value = head
        if not value:
            raise VbiError(f"--algorithm {text!r}: expected NAME[:PARAM=VALUE,...], e.g. bwim")
        return AlgorithmSpec(value, params)


def _algorithm_runner(scenario: Path, spec: AlgorithmSpec, output: Path | None,
                      model: Path | None = None) -> dict[str, ParamValue]:
    import json

    params: dict[str, ParamValue] = {"algorithm": spec.name, "scenario": str(scenario)}
    if model is not None:
        params["model_scenario"] = str(model)
    if spec.params:
        params["params"] = json.dumps(dict(spec.params), sort_keys=True)
    if output is not None:
        params["output"] = str(output)
    return params


def _check_rtf(rtf: float) -> None:
    if not rtf >= 0.0:
        raise VbiError(f"rtf = {rtf!r}: must be >= 0 (0: as fast as the subscribers take the data)")


def _check_wait_for(names: Sequence[str]) -> None:
    for name in names:
        if not re.match(r"/?([A-Za-z_][A-Za-z0-9_]*/)*[A-Za-z_][A-Za-z0-9_]*\Z", name.strip()):
            raise VbiError(f"--wait-for {name!r}: a ROS node name (letters, digits, _; optional /namespace/)")


def graph_for_scenario(
    scenario_path: str | Path,
    *,
    rtf: float = 1.0,
    duration: float | None = None,
    record_bag: str | Path | None = None,
    rerun: str | RerunTarget | None = None,
    single_process: bool = False,
    extra: Sequence[str] = (),
    wait_for: Sequence[str] = (),
    algorithm: str | AlgorithmSpec | None = None,
    algorithm_output: str | Path | None = None,
    clock_epoch: str | None = None,
    algorithm_model: str | Path | None = None,
    sensors: str | Path | None = None,
) -> GraphSpec:
    """The default graph of a scenario: bridge_solver + traffic (+ recorder, + rerun_bridge,
    + algorithm_runner).

    ``rtf`` is the real-time factor (0: as fast as the subscribers take the data), ``duration``
    the simulated time after which the bridge solver stops (None: its default, run until
    stopped), ``record_bag`` adds a recorder writing that bag folder, ``rerun`` (``spawn``,
    ``serve`` or ``FILE.rrd``) adds the Rerun bridge, ``algorithm`` adds the algorithm runner
    (results to ``algorithm_output``), ``wait_for`` names other nodes whose subscriptions sim
    time t = 0 waits for (the recorder, Rerun bridge and algorithm runner are always waited for),
    ``algorithm_model`` is the healthy bridge model's scenario the algorithm gets (required
    by the algorithm runner when the scenario has ``bridge.damage``),
    ``clock_epoch`` overrides the scenario's ``clock.epoch``, ``sensors`` is the topic/sensor
    catalogue of every node that reads one (validated here; None: each node's default), and ``extra`` holds
    ``NODE.PARAM=VALUE`` overrides applied last. Paths are made absolute. Raises
    :class:`VbiError` (missing scenario file, bad values).
    """
    scenario = Path(scenario_path).expanduser().resolve()
    if not scenario.is_file():
        raise ScenarioError(f"scenario = {str(scenario_path)!r}: no such file")
    _check_rtf(rtf)
    if duration is not None and not duration > 0.0:
        raise VbiError(f"duration = {duration!r}: must be > 0 (seconds of simulated time)")
    _check_wait_for(wait_for)
    vehicles = count_vehicles(scenario)
    epoch = resolve_epoch(scenario, clock_epoch)
    params: dict[str, dict[str, ParamValue]] = {
        BRIDGE_SOLVER: _bridge_solver(scenario, rtf, duration, vehicles),
        TRAFFIC: _traffic(scenario),
    }
    if record_bag is not None and str(record_bag):
        params[RECORDER] = _recorder(scenario, Path(record_bag).expanduser().resolve())
    if rerun is not None:
        target = rerun if isinstance(rerun, RerunTarget) else RerunTarget.parse(rerun)
        params[RERUN_BRIDGE] = _rerun_bridge(target)
    if algorithm is not None:
        spec = algorithm if isinstance(algorithm, AlgorithmSpec) else AlgorithmSpec.parse(algorithm)
        out = Path(algorithm_output).expanduser().resolve() if algorithm_output else None
        model = Path(algorithm_model).expanduser().resolve() if algorithm_model else None
        if model is not None and not model.is_file():
            raise ScenarioError(f"--algorithm-model {str(algorithm_model)!r}: no such file")
        if model is None:
            from vbi_ros.scenario.load import load_scenario as _load_scenario

            damage = _load_scenario(scenario).scenario.bridge.damage
            if damage:
                raise VbiError(f"--algorithm {spec.name}: the scenario has bridge.damage ({len(damage)} entries); "
                               "give the healthy model the algorithm may know with --algorithm-model HEALTHY.yaml "
                               "(an algorithm never gets the simulated, damaged model)")
        params[ALGORITHM_RUNNER] = _algorithm_runner(scenario, spec, out, model)
    elif algorithm_output or algorithm_model:
        raise VbiError(f"--algorithm-output/--algorithm-model {str(algorithm_output or algorithm_model)!r}: "
                       "needs --algorithm")
    # Sim time t = 0 waits for every consumer of the graph, and for the named nodes.
    waited = [name for name in (RECORDER, RERUN_BRIDGE, ALGORITHM_RUNNER) if name in params]
    waited += [n.strip() for n in wait_for if n.strip() not in waited]
    if waited:
        params[BRIDGE_SOLVER]["wait_for_nodes"] = waited
    # One token per launch: the solver takes injections only from its own traffic node, so two
    # runs started on one domain by mistake cannot feed each other vehicles.
    import uuid

    token = uuid.uuid4().hex[:12]
    params[BRIDGE_SOLVER]["run_token"] = token
    params[TRAFFIC]["run_token"] = token
    if sensors is not None:
        from vbi_ros.sensors.catalogue import load_catalogue

        catalogue = Path(sensors).expanduser().resolve()
        load_catalogue(catalogue)  # one line if it is missing or invalid, before any node starts
        for name in CATALOGUE_NODES:
            if name in params:
                params[name]["sensors"] = str(catalogue)
    for name, node_params in params.items():
        node_params["clock_epoch"] = epoch
        if name in SIM_TIME_NODES:
            node_params["use_sim_time"] = True
    nodes = tuple(
        NodeSpec(name=name, module=NODE_MODULES[name], parameters=params[name])
        for name in START_ORDER if name in params
    )
    graph = GraphSpec(
        nodes=nodes,
        primary=PRIMARY_NODE,
        execution=Execution.SINGLE_PROCESS if single_process else Execution.PROCESSES,
    )
    graph = graph.with_overrides(extra)
    # Random traffic sends before t = 0 the vehicles that start within its lookahead, not the
    # scenario's: the solver waits for exactly those (none would start late, and it cannot
    # wait for ever for vehicles that never come).
    overridden = {parse_override(text)[:2] for text in extra}
    traffic = graph.node(TRAFFIC).parameters
    if traffic.get("mode") == "random" and duration is not None and (TRAFFIC, "traffic_duration") not in overridden:
        # Arrivals within the run: the solver refuses a vehicle that would start after its end.
        graph = graph.with_parameter(TRAFFIC, "traffic_duration", float(duration))
        traffic = graph.node(TRAFFIC).parameters
    if traffic.get("mode") == "random" and (BRIDGE_SOLVER, "wait_for_vehicles") not in overridden:
        from vbi_ros.scenario import load_scenario
        from vbi_ros.traffic.defaults import RandomTrafficParameters, sent_before_start

        length = load_scenario(scenario).scenario.bridge.length
        count = sent_before_start(RandomTrafficParameters.from_mapping(traffic), length)
        graph = graph.with_parameter(BRIDGE_SOLVER, "wait_for_vehicles", count)
    return graph


def is_campaign_file(path: str | Path) -> bool:
    """Whether the YAML file ``path`` is a campaign (docs/campaigns.md) rather than a scenario: it
    has one of :data:`CAMPAIGN_FIELDS` at the top level, or its ``bridge`` names a scenario file
    (a scenario's ``bridge`` is a mapping). Read within the scenario reader's limits; False for a
    file that cannot be read or is no YAML mapping (the scenario loader then says why)."""
    from vbi_ros.scenario.reader import bounded_yaml, read_text

    try:
        data = bounded_yaml(read_text(Path(path).expanduser()), str(path))
    except VbiError:
        return False
    return isinstance(data, dict) and (bool(CAMPAIGN_FIELDS & data.keys()) or isinstance(data.get("bridge"), str))


def graph_for_campaign(
    campaign_path: str | Path,
    *,
    rtf: float = 1.0,
    first_segment: int = 0,
    segments: int = 0,
    record_bag: str | Path | None = None,
    single_process: bool = False,
    extra: Sequence[str] = (),
    wait_for: Sequence[str] = (),
) -> GraphSpec:
    """The graph of a live campaign stream: ``bridge_solver`` running
    :data:`CAMPAIGN_SOLVER_MODULE` (+ recorder with ``record_bag``); no traffic node (the traffic
    is the campaign's own, simulated with each segment).

    The campaign is validated here as the node will (file, bridge scenario, damage, the segment
    range ``segments`` from ``first_segment``, 0 = to the last, and segments that do not overlap
    in time), so a bad one raises :class:`VbiError` before anything starts. Every node gets the
    first segment's date as ``clock_epoch``; the recorder attaches the bridge scenario, as the
    offline segment bags do."""
    from vbi_ros.campaign.live_stream import open_stream, segment_date_ns
    from vbi_ros.simtime import format_epoch

    path = Path(campaign_path).expanduser().resolve()
    if not path.is_file():
        raise ScenarioError(f"campaign = {str(campaign_path)!r}: no such file")
    _check_rtf(rtf)
    _check_wait_for(wait_for)
    camp, indices = open_stream(path, first_segment, segments)
    epoch = format_epoch(segment_date_ns(camp, indices.start))
    solver: dict[str, ParamValue] = {"campaign": str(path), "rtf": float(rtf), "first_segment": int(first_segment),
                                     "segments": int(segments)}
    nodes = []
    if record_bag is not None and str(record_bag):
        # the bridge scenario is attached, as in the offline segment bags (run-algorithm reads it)
        recorder = _recorder(camp.bridge_path, Path(record_bag).expanduser().resolve())
        recorder.update(clock_epoch=epoch, use_sim_time=True)
        nodes.append(NodeSpec(name=RECORDER, module=NODE_MODULES[RECORDER], parameters=recorder))
    waited = [n.name for n in nodes] + [n.strip() for n in wait_for if n.strip()]
    if waited:
        solver["wait_for_nodes"] = list(dict.fromkeys(waited))
    solver["clock_epoch"] = epoch
    nodes.append(NodeSpec(name=BRIDGE_SOLVER, module=CAMPAIGN_SOLVER_MODULE, parameters=solver))
    graph = GraphSpec(nodes=tuple(nodes), primary=PRIMARY_NODE,
                      execution=Execution.SINGLE_PROCESS if single_process else Execution.PROCESSES)
    return graph.with_overrides(extra)
