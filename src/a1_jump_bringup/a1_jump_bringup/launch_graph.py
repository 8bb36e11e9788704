"""Build a ROS 2 ``LaunchDescription`` from a graph of :mod:`a1_jump_bringup.graphs`.

The launch files are one call each to :func:`launch_description`; ``ros2 launch`` (a ROS install
with ``launch`` and ``launch_ros``) runs them. The venv has no ``launch`` package: there
``a1-jump launch <graph>`` (:mod:`a1_jump_bringup.runner`) starts the same processes.
"""

from __future__ import annotations

from pathlib import Path

from launch import LaunchContext, LaunchDescription
from launch.action import Action
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from a1_jump_bringup.graphs import get_graph, parameter_overrides, params_file_paths
from a1_robot.config_paths import config_dir

PARAMS_FILE_ARGUMENT = "params_file"


def launch_description(graph_name: str) -> LaunchDescription:
    """Return the launch description starting every node of the graph ``graph_name``.

    Launch argument ``params_file:=FILE``: a parameter file applied last to every node (each
    node picks its own ``<node_name>:`` section). Any other ``name:=value`` goes to every node
    that declares a parameter ``name`` (:func:`a1_jump_bringup.graphs.parameter_overrides`, as
    ``a1-jump launch``).
    """
    graph = get_graph(graph_name)

    def nodes(context: LaunchContext) -> list[Action]:
        extra = LaunchConfiguration(PARAMS_FILE_ARGUMENT).perform(context)
        extra_file = Path(extra) if extra else None
        arguments = {name: value for name, value in context.launch_configurations.items()
                     if name != PARAMS_FILE_ARGUMENT}
        overrides = (parameter_overrides(graph, config_dir(), arguments) if arguments
                     else {node.name: [] for node in graph.nodes})
        return [
            Node(
                package=node.package,
                executable=node.executable,
                name=node.name,
                output="screen",
                parameters=[str(p) for p in params_file_paths(node, config_dir(), extra_file)],
                arguments=["--ros-args", *overrides[node.name]] if overrides[node.name] else [],
            )
            for node in graph.nodes
        ]

    return LaunchDescription([
        DeclareLaunchArgument(
            PARAMS_FILE_ARGUMENT, default_value="",
            description="parameter file applied last to every node of the graph",
        ),
        OpaqueFunction(function=nodes),
    ])
