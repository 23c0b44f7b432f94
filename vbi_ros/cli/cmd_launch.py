"""``vbi-ros launch SCENARIO.yaml``: run the simulation's node graph (see docs/launch.md).

The graph is bridge_solver + traffic, plus a recorder with ``--record BAG`` and the Rerun bridge
with ``--rerun``; each node is a process of its own (``--single-process``: one process, one
executor). The launch ends when bridge_solver finishes (status 0), a node fails (1), on Ctrl-C
(130) / SIGTERM (143) or at ``--timeout`` (124); every node is stopped before the command returns.
A bad scenario is found before any node starts (status 2, also with ``--dry-run``).

A campaign file (:func:`vbi_ros.launch.graph.is_campaign_file`) is streamed live instead:
bridge_solver runs :mod:`vbi_ros.nodes.campaign_solver` over the campaign's segments
(``--segments``, ``--first-segment``), with the recorder of ``--record`` and no traffic node
(docs/campaigns.md "Live"); it is validated before any node starts, status 2 if bad.
"""

from __future__ import annotations

import argparse
import importlib.util
import shlex
import sys
from typing import TYPE_CHECKING

from vbi_ros.errors import VbiError

if TYPE_CHECKING:
    from vbi_ros.launch.graph import GraphSpec


def _number(text: str, kind: type[float] | type[int] = float) -> float:
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None


def _positive(text: str) -> float:
    value = _number(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def _non_negative(text: str) -> float:
    value = _number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def _count(text: str) -> int:
    value = int(_number(text, int))
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``launch`` sub-command."""
    p = subparsers.add_parser(
        "launch",
        help="run the ROS 2 node graph of a scenario (bridge solver, traffic, recorder...)",
        description="Start bridge_solver and traffic (and a recorder / the Rerun bridge) for a "
        "scenario, forward their output with [node] prefixes, and stop them all when "
        "bridge_solver finishes, a node fails, or on Ctrl-C. Exit status: 0 done, 1 a node "
        "failed, 2 bad arguments, 124 --timeout, 130 Ctrl-C, 143 SIGTERM.",
    )
    p.add_argument("scenario", help="scenario YAML file, or a campaign file (streamed live segment by segment)")
    p.add_argument("--rtf", type=_non_negative, default=1.0,
                   help="real-time factor of the simulation (default 1; 0: as fast as possible)")
    p.add_argument("--duration", type=_positive, default=None, metavar="S",
                   help="stop after S seconds of simulated time (default: run until Ctrl-C)")
    p.add_argument("--record", default=None, metavar="BAG",
                   help="also record every topic into this bag folder")
    p.add_argument("--rerun", default=None, metavar="{spawn,serve,FILE.rrd}",
                   help="also stream to Rerun: spawn a viewer, serve the web viewer, or write "
                   "FILE.rrd")
    p.add_argument("--wait-for", dest="wait_for", action="append", default=[], metavar="NODE",
                   help="do not start sim time t = 0 until this node is in the ROS graph with its "
                   "subscriptions matched (repeatable; --record/--rerun/--algorithm wait for theirs)")
    p.add_argument("--algorithm", default=None, metavar="NAME[:PARAM=VALUE,...]",
                   help="also run a monitoring algorithm live (bwim, driveby, module:Class)")
    p.add_argument("--algorithm-output", default=None, metavar="R.json",
                   help="write the live algorithm's results (with the ground truth) here at the end")
    p.add_argument("--algorithm-model", default=None, metavar="HEALTHY.yaml",
                   help="scenario of the healthy bridge model the live algorithm gets (required when the "
                   "scenario has bridge.damage: an algorithm never gets the simulated, damaged model)")
    p.add_argument("--clock-epoch", default=None, metavar="ISO8601|now",
                   help="wall-clock date of sim time t = 0 in every stamp (default: the scenario's "
                   "clock.epoch, 2026-01-01T00:00:00Z)")
    p.add_argument("--sensors", default=None, metavar="CATALOGUE.yaml",
                   help="topic/sensor catalogue of every node (default: msgs_config/sensors.yaml; "
                   "msgs_config/sensors_traffic.yaml shares the vehicle topics among all vehicles, "
                   "for long random-traffic runs)")
    p.add_argument("--single-process", action="store_true",
                   help="run every node in this process with one SingleThreadedExecutor")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="NODE.PARAM=VALUE",
                   help="set a node parameter (VALUE is YAML: 2.0, true, [a, b]); repeatable")
    p.add_argument("--timeout", type=_positive, default=None, metavar="S",
                   help="wall-clock limit for the whole launch, s (status 124)")
    p.add_argument("--grace", type=_non_negative, default=10.0, metavar="S",
                   help="after SIGINT, wait this long before SIGTERM/SIGKILL (default 10)")
    p.add_argument("--segments", type=_count, default=None, metavar="N",
                   help="campaign files only: stream N segments (default, or 0: every segment from --first-segment)")
    p.add_argument("--first-segment", type=_count, default=None, metavar="I",
                   help="campaign files only: the first segment streamed (default 0)")
    p.add_argument("--dry-run", action="store_true",
                   help="print each node's command and parameters, start nothing")
    p.set_defaults(func=run)


def _check_modules(modules: list[str]) -> None:
    for module in modules:
        try:
            found = importlib.util.find_spec(module)
        except (ImportError, ValueError):
            found = None
        if found is None:
            raise VbiError(f"node module {module}: not installed in this environment")


def _check_vehicle_names(loaded: object) -> None:
    """Vehicle names become topic names (``/vehicles/<name>/imu``): ROS name tokens only."""
    from vbi_ros.errors import ScenarioError
    from vbi_ros.live.injection import NAME_TOKEN

    for i, vehicle in enumerate(getattr(getattr(loaded, "scenario", None), "vehicles", [])):
        name = vehicle.name
        if name is not None and (not NAME_TOKEN.match(name) or len(name) > 64):
            raise ScenarioError(f"vehicles[{i}].name = {name[:40]!r}: letters, digits and _, not "
                                "starting with a digit, at most 64 characters (it becomes part of "
                                "topic names in the node graph)")


LONG_TRAFFIC_S = 600.0
"""Sim seconds of random traffic beyond which a topic per vehicle is worth a note."""


def _note_topic_growth(graph: GraphSpec, duration: float | None) -> None:
    """Random traffic for long with a topic per vehicle: say once that each vehicle adds four
    topics for good, and which catalogue keeps the topic set (and memory) flat."""
    from vbi_ros.launch.graph import BRIDGE_SOLVER, TRAFFIC
    from vbi_ros.sensors.catalogue import load_catalogue
    from vbi_ros.sensors.vehicle_streams import shared_topics

    names = graph.names
    if TRAFFIC not in names or graph.node(TRAFFIC).parameters.get("mode") != "random":
        return
    if duration is not None and duration <= LONG_TRAFFIC_S:
        return
    sensors = graph.node(BRIDGE_SOLVER).parameters.get("sensors") if BRIDGE_SOLVER in names else None
    if shared_topics(load_catalogue(str(sensors) if sensors else None)):
        return
    print("[launch] note: random traffic with a topic per vehicle (four new topics each, which every node "
          "keeps a few kB of until it exits); --sensors msgs_config/sensors_traffic.yaml shares them "
          "among all vehicles and keeps memory flat", file=sys.stderr)


def _campaign_graph(args: argparse.Namespace) -> GraphSpec:
    """The graph of a campaign file; the options a campaign stream does not take are refused."""
    from vbi_ros.launch.graph import graph_for_campaign

    not_here = {"--duration": args.duration, "--rerun": args.rerun, "--algorithm": args.algorithm,
                "--algorithm-output": args.algorithm_output, "--algorithm-model": args.algorithm_model,
                "--clock-epoch": args.clock_epoch, "--sensors": args.sensors}
    for option, value in not_here.items():
        if value is not None:
            why = ("the stream ends after its last segment: choose them with --segments N"
                   if option == "--duration" else "the dates are the campaign's" if option == "--clock-epoch"
                   else "not available for campaign streams")
            raise VbiError(f"{option}: {args.scenario} is a campaign file; {why}")
    return graph_for_campaign(args.scenario, rtf=args.rtf, first_segment=args.first_segment or 0,
                              segments=args.segments or 0, record_bag=args.record,
                              single_process=args.single_process, extra=args.overrides, wait_for=args.wait_for)


def _scenario_graph(args: argparse.Namespace) -> GraphSpec:
    """The graph of a scenario file, validated as the nodes will validate it."""
    from vbi_ros.launch.graph import graph_for_scenario
    from vbi_ros.scenario import load_scenario
    from vbi_ros.scenario.build import check_scenario

    for option, value in (("--segments", args.segments), ("--first-segment", args.first_segment)):
        if value is not None:
            raise VbiError(f"{option}: only for a campaign file; {args.scenario} is a scenario")
    loaded = load_scenario(args.scenario)
    check_scenario(loaded)
    _check_vehicle_names(loaded)
    return graph_for_scenario(
        args.scenario, rtf=args.rtf, duration=args.duration, record_bag=args.record,
        rerun=args.rerun, single_process=args.single_process, extra=args.overrides,
        wait_for=args.wait_for, algorithm=args.algorithm, algorithm_output=args.algorithm_output,
        clock_epoch=args.clock_epoch, algorithm_model=args.algorithm_model, sensors=args.sensors,
    )


def run(args: argparse.Namespace) -> int:
    """Check the scenario (or campaign), build the graph, check it, then run it (or print it
    with --dry-run).

    The scenario is validated as the nodes will (loaded and built, nothing written) before
    anything starts, so a bad one is one error line and status 2, with --dry-run too."""
    from pathlib import Path

    from vbi_ros.launch.graph import Execution, is_campaign_file
    from vbi_ros.launch.params import params_document
    from vbi_ros.launch.supervisor import Supervisor, SupervisorOptions, node_command

    graph = _campaign_graph(args) if is_campaign_file(args.scenario) else _scenario_graph(args)
    if args.dry_run:
        for spec in graph.nodes:
            command = node_command(spec, Path(f"<tmp>/{spec.name}.yaml"))
            print(f"# {spec.name}{' (primary)' if spec.name == graph.primary else ''}")
            print(shlex.join(command))
            print(params_document(spec.parameters), end="")
        return 0
    if args.record:
        from vbi_ros.bag.writer import WriterOptions, check_output

        check_output(Path(args.record).expanduser().resolve(), WriterOptions())
    _check_modules([spec.module for spec in graph.nodes])
    _note_topic_growth(graph, args.duration)
    if graph.execution is Execution.SINGLE_PROCESS:
        from vbi_ros.launch.single_process import run_single_process

        result = run_single_process(graph, timeout_s=args.timeout)
    else:
        options = SupervisorOptions(grace_s=args.grace, timeout_s=args.timeout)
        result = Supervisor(graph, options).run()
    if result.status != 0:
        print(f"vbi-ros launch: {result.message}", file=sys.stderr)
    else:
        print(f"[launch] {result.message}; all nodes stopped", file=sys.stderr)
    return result.status
