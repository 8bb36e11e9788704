"""``name:=value`` launch arguments as per-node ``-p`` overrides: a name goes to every node of the
graph whose defaults file declares it, and a name no node declares is refused with the list of
what they do declare."""

import pytest

from a1_jump_bringup.graphs import (
    Graph,
    GraphNode,
    get_graph,
    node_parameter_names,
    parameter_overrides,
)
from a1_robot.config_paths import config_dir
from a1_robot.param_schema import ParameterConfigError

DEFAULTS = {
    "sim_node": {"course_file": "case1", "udp_port": 8007},
    "pd_node": {"state_timeout_s": 0.02, "shared_rate_hz": 1000.0},
    "mpc_node": {"rate_hz": 30.0, "shared_rate_hz": 30.0},
    "gait_library_node": {"course_file": "", "lead_time_s": 0.15, "nested": {"depth": 2}},
}


def write_defaults(directory, node: str, parameters: dict) -> None:
    def lines(tree: dict, indent: int) -> str:
        out = ""
        for key, value in tree.items():
            if isinstance(value, dict):
                out += " " * indent + f"{key}:\n" + lines(value, indent + 2)
            else:
                shown = f'"{value}"' if isinstance(value, str) else value
                out += " " * indent + f"{key}: {shown}\n"
        return out

    text = f"{node}:\n  ros__parameters:\n" + lines(parameters, 4)
    (directory / f"{node}.yaml").write_text(text)


@pytest.fixture
def config_directory(tmp_path):
    for node, parameters in DEFAULTS.items():
        write_defaults(tmp_path, node, parameters)
    return tmp_path


def test_node_parameter_names_are_the_defaults_files_flat_names(config_directory):
    names = node_parameter_names(GraphNode("jump_planner", "gait_library_node"),
                                 config_directory)
    assert names == {"course_file", "lead_time_s", "nested.depth"}


def test_a_name_goes_to_every_node_declaring_it(config_directory):
    overrides = parameter_overrides(get_graph("sim"), config_directory,
                                    {"course_file": "case2"})
    assert overrides == {
        "sim_node": ["-p", "course_file:=case2"],
        "pd_node": [],
        "mpc_node": [],
        "gait_library_node": ["-p", "course_file:=case2"],
    }


def test_several_names_keep_their_order_per_node(config_directory):
    overrides = parameter_overrides(
        get_graph("sim"), config_directory,
        {"shared_rate_hz": "500.0", "rate_hz": "20.0", "state_timeout_s": "0.05"})
    assert overrides["mpc_node"] == ["-p", "shared_rate_hz:=500.0", "-p", "rate_hz:=20.0"]
    assert overrides["pd_node"] == ["-p", "shared_rate_hz:=500.0", "-p",
                                    "state_timeout_s:=0.05"]
    assert overrides["sim_node"] == [] and overrides["gait_library_node"] == []


def test_a_nested_name_is_matched_in_dotted_form(config_directory):
    overrides = parameter_overrides(get_graph("sim"), config_directory, {"nested.depth": "3"})
    assert overrides["gait_library_node"] == ["-p", "nested.depth:=3"]


def test_no_arguments_give_no_overrides(config_directory):
    overrides = parameter_overrides(get_graph("sim"), config_directory, {})
    assert overrides == {node.name: [] for node in get_graph("sim").nodes}


def test_an_unknown_name_raises_key_error_listing_the_known_ones(config_directory):
    with pytest.raises(KeyError) as caught:
        parameter_overrides(get_graph("sim"), config_directory,
                            {"rate_hz": "20.0", "no_such_param": "1", "also_missing": "2"})
    message = str(caught.value)
    assert "'sim'" in message
    assert "['also_missing', 'no_such_param']" in message
    known = sorted({name for parameters in DEFAULTS.values() for name in parameters}
                   - {"nested"} | {"nested.depth"})
    assert str(known) in message


def test_a_name_of_a_node_outside_the_graph_is_unknown(config_directory):
    graph = Graph("mpc only", "one node", (GraphNode("jump_mpc", "mpc_node"),))
    with pytest.raises(KeyError, match="course_file"):
        parameter_overrides(graph, config_directory, {"course_file": "case2"})
    assert parameter_overrides(graph, config_directory, {"rate_hz": "20.0"}) == {
        "mpc_node": ["-p", "rate_hz:=20.0"]}


def test_a_missing_defaults_file_is_a_parameter_config_error(config_directory):
    (config_directory / "mpc_node.yaml").unlink()
    with pytest.raises(ParameterConfigError):
        parameter_overrides(get_graph("sim"), config_directory, {"rate_hz": "20.0"})


def test_the_repositorys_defaults_give_each_name_to_the_nodes_declaring_it():
    directory = config_dir()
    for graph_name in ("sim", "hardware"):
        graph = get_graph(graph_name)
        declared = {node.name: node_parameter_names(node, directory) for node in graph.nodes}
        every = sorted(set().union(*declared.values()))
        arguments = {name: f"v{i}" for i, name in enumerate(every)}
        overrides = parameter_overrides(graph, directory, arguments)
        assert set(overrides) == set(declared)
        for node, names in declared.items():
            expected = [item for name in every if name in names
                        for item in ("-p", f"{name}:={arguments[name]}")]
            assert overrides[node] == expected
