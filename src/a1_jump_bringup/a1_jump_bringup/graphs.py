"""The node graphs, in one place: which executables run and which parameter files they get.

Read by the ROS launch files (``launch/sim.launch.py``, ``launch/hardware.launch.py`` through
:mod:`a1_jump_bringup.launch_graph`) and by the venv runner (``a1-jump launch <graph>``), so the two
ways of starting the graph cannot drift apart. Pure: no rclpy, no launch.

Parameter precedence, lowest first: each node's own defaults ``config/<executable>.yaml`` (read by
the node itself, see :mod:`a1_robot.ros.params`), then the graph's ``params_files`` in order, then
a parameter file given on the command line. A node's name is its executable's name, which is also
the top-level key of its parameter files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class GraphNode:
    """One node process of a graph.

    Attributes:
        package: the ament package that installs the executable in ``lib/<package>``.
        executable: the console-script name; also the node's name.
        params_files: parameter files applied over the node's defaults, as names relative to
            the config directory (:func:`a1_robot.config_paths.config_dir`).
    """

    package: str
    executable: str
    params_files: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The ROS node name."""
        return self.executable


@dataclass(frozen=True)
class Graph:
    """A named set of node processes started together."""

    name: str
    description: str
    nodes: tuple[GraphNode, ...]


SIM_TIME = "sim_time.yaml"
"""``use_sim_time: true`` for every node but the simulator, which publishes ``/clock``."""
SIM_NODE = GraphNode("a1_sim_bridge", "sim_node")
PD_NODE = GraphNode("joint_pd_bridge", "pd_node", params_files=(SIM_TIME,))
PD_NODE_HARDWARE = GraphNode("joint_pd_bridge", "pd_node", params_files=("hardware.yaml",))
MPC_NODE = GraphNode("jump_mpc", "mpc_node")
MPC_NODE_SIM = GraphNode("jump_mpc", "mpc_node", params_files=(SIM_TIME,))
GAIT_LIBRARY_NODE = GraphNode("jump_planner", "gait_library_node", params_files=(SIM_TIME,))
GAIT_LIBRARY_NODE_HARDWARE = GraphNode(
    "jump_planner", "gait_library_node", params_files=("hardware.yaml",)
)
"""On hardware nothing publishes ``/terrain/stones``: ``hardware.yaml`` names the course file."""

GRAPHS: dict[str, Graph] = {
    graph.name: graph
    for graph in (
        Graph(
            "sim",
            "MuJoCo A1 on the stones behind the UDP protocol on loopback, and the controllers",
            (SIM_NODE, PD_NODE, MPC_NODE_SIM, GAIT_LIBRARY_NODE),
        ),
        Graph(
            "hardware",
            "the controllers driving the real A1 (pd_node and gait_library_node with "
            "config/hardware.yaml: the robot's address, the course file)",
            (PD_NODE_HARDWARE, MPC_NODE, GAIT_LIBRARY_NODE_HARDWARE),
        ),
    )
}


def get_graph(name: str) -> Graph:
    """Return the graph called ``name``; raises ``KeyError`` listing the known graphs."""
    try:
        return GRAPHS[name]
    except KeyError:
        raise KeyError(f"unknown graph {name!r}; known graphs: {sorted(GRAPHS)}") from None


def params_file_paths(
    node: GraphNode, config_directory: Path, extra_params_file: Path | None = None
) -> list[Path]:
    """Return the parameter files to pass to ``node``, in precedence order (last wins).

    Raises:
        FileNotFoundError: a file is missing; the message names the node and the file.
    """
    paths = [config_directory / name for name in node.params_files]
    if extra_params_file is not None:
        paths.append(extra_params_file)
    for path in paths:
        if not path.is_file():
            raise FileNotFoundError(f"{node.name}: parameter file {path} does not exist")
    return paths


def ros_arguments(params_files: list[Path]) -> list[str]:
    """Return the ``--ros-args`` part of a node's command line for ``params_files`` (or none)."""
    arguments = []
    for path in params_files:
        arguments += ["--params-file", str(path)]
    return ["--ros-args", *arguments] if arguments else []


def node_parameter_names(node: GraphNode, config_directory: Path) -> set[str]:
    """Return the parameters ``node`` declares (its defaults file ``<executable>.yaml``)."""
    from a1_robot.param_schema import load_param_file

    return set(load_param_file(config_directory / f"{node.executable}.yaml", node.executable))


def parameter_overrides(
    graph: Graph, config_directory: Path, arguments: dict[str, str]
) -> dict[str, list[str]]:
    """Return each node's ``-p name:=value`` overrides for ``name:=value`` launch arguments.

    As ``ros2 launch <graph>.launch.py name:=value`` does with the launch files: an argument goes
    to every node of the graph that declares a parameter of that name.

    Raises:
        KeyError: an argument no node of the graph declares; the message lists what they do.
    """
    declared = {node.name: node_parameter_names(node, config_directory) for node in graph.nodes}
    unknown = sorted(name for name in arguments
                     if not any(name in names for names in declared.values()))
    if unknown:
        known = sorted(set().union(*declared.values()))
        raise KeyError(f"no node of graph {graph.name!r} declares {unknown}; they declare "
                       f"{known}")
    return {
        node: [item for name, value in arguments.items() if name in names
               for item in ("-p", f"{name}:={value}")]
        for node, names in declared.items()
    }
