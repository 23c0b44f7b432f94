"""ROS 2 launch file: the vbi_ros node graph of a scenario (same graph as ``vbi-ros launch``).

    ros2 launch vbi_ros vbi_ros.launch.py scenario:=/path/to/e01_example.yaml \
        [rtf:=1.0] [duration:=SECONDS] [record:=BAG_FOLDER] [rerun:=spawn|serve|FILE.rrd] \
        [wait_for:=NODE[,NODE...]] [algorithm:=NAME[:P=V,...]] [algorithm_output:=R.json] \
        [clock_epoch:=ISO8601|now]

``scenario`` is a path, or the name of a scenario installed in ``share/vbi_ros/scenarios``.
The node parameters come from :func:`vbi_ros.launch.graph.graph_for_scenario`, so this file
and ``vbi-ros launch`` always agree. When bridge_solver exits, the whole launch shuts down.
"""

from __future__ import annotations

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.launch_context import LaunchContext
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from vbi_ros.launch.graph import GraphSpec, graph_for_scenario

PACKAGE = "vbi_ros"


def _scenario_path(text: str) -> str:
    """A file path as given, else a scenario installed with the package."""
    if os.path.isfile(text):
        return text
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return text
    installed = os.path.join(str(get_package_share_directory(PACKAGE)), "scenarios", text)
    return installed if os.path.isfile(installed) else text


def _parameters(graph: GraphSpec, name: str) -> list[dict[str, object]]:
    return [dict(graph.node(name).parameters)]


def _nodes(context: LaunchContext) -> list[Node]:
    def arg(name: str) -> str:
        return str(LaunchConfiguration(name).perform(context)).strip()

    graph = graph_for_scenario(
        _scenario_path(arg("scenario")),
        rtf=float(arg("rtf")),
        duration=float(arg("duration")) if arg("duration") else None,
        record_bag=arg("record") or None,
        rerun=arg("rerun") or None,
        wait_for=[n.strip() for n in arg("wait_for").split(",") if n.strip()],
        algorithm=arg("algorithm") or None,
        algorithm_output=arg("algorithm_output") or None,
        clock_epoch=arg("clock_epoch") or None,
    )
    nodes: list[Node] = []
    if "recorder" in graph.names:
        nodes.append(Node(package=PACKAGE, executable="recorder", name="recorder",
                          parameters=_parameters(graph, "recorder"), output="screen"))
    if "rerun_bridge" in graph.names:
        nodes.append(Node(package=PACKAGE, executable="rerun_bridge", name="rerun_bridge",
                          parameters=_parameters(graph, "rerun_bridge"), output="screen"))
    if "algorithm_runner" in graph.names:
        nodes.append(Node(package=PACKAGE, executable="algorithm_runner", name="algorithm_runner",
                          parameters=_parameters(graph, "algorithm_runner"), output="screen"))
    nodes.append(Node(package=PACKAGE, executable="traffic", name="traffic",
                      parameters=_parameters(graph, "traffic"), output="screen"))
    nodes.append(Node(package=PACKAGE, executable="bridge_solver", name="bridge_solver",
                      parameters=_parameters(graph, "bridge_solver"), output="screen",
                      on_exit=[Shutdown(reason="bridge_solver finished")]))
    return nodes


def generate_launch_description() -> LaunchDescription:
    """Launch arguments and the node graph."""
    return LaunchDescription([
        DeclareLaunchArgument("scenario", description="scenario YAML file (path or installed name)"),
        DeclareLaunchArgument("rtf", default_value="1.0", description="real-time factor"),
        DeclareLaunchArgument("duration", default_value="",
                              description="simulated seconds to run (empty: until stopped)"),
        DeclareLaunchArgument("record", default_value="",
                              description="bag folder to record every topic into (empty: none)"),
        DeclareLaunchArgument("rerun", default_value="",
                              description="spawn, serve or FILE.rrd (empty: no Rerun bridge)"),
        DeclareLaunchArgument("wait_for", default_value="",
                              description="nodes (comma-separated) whose subscriptions t = 0 waits for"),
        DeclareLaunchArgument("algorithm", default_value="",
                              description="monitoring algorithm to run live, NAME[:P=V,...] (empty: none)"),
        DeclareLaunchArgument("algorithm_output", default_value="",
                              description="results JSON of the live algorithm (empty: none)"),
        DeclareLaunchArgument("clock_epoch", default_value="",
                              description="ISO 8601 date-time of sim time t = 0, or now (empty: the scenario's)"),
        OpaqueFunction(function=_nodes),
    ])
