"""config/mpc_node.yaml fits mpc_node's parameter specs."""

from pathlib import Path

from a1_robot.param_schema import check_specs, load_param_file
from jump_mpc.mpc_node import NODE_NAME, PARAM_SPECS

CONFIG = Path(__file__).resolve().parents[3] / "config"


def test_defaults_match_the_specs():
    defaults = load_param_file(CONFIG / "mpc_node.yaml", NODE_NAME)
    check_specs(PARAM_SPECS, defaults, "mpc_node.yaml")
    assert PARAM_SPECS["horizon_steps"].read_only
