"""config/pd_node.yaml and the hardware overlay config/hardware.yaml fit pd_node's parameter specs.

Checked without starting the node: the hardware file is never used by a running test.
"""

from pathlib import Path

import pytest

from a1_robot.param_schema import (
    ParameterConfigError,
    check_specs,
    check_value,
    coerce_value,
    load_param_file,
)
from joint_pd_bridge.pd_node import LOOP_RATE_HZ, NODE_NAME, PARAM_SPECS

CONFIG = Path(__file__).resolve().parents[3] / "config"


def test_defaults_match_the_specs():
    check_specs(PARAM_SPECS, load_param_file(CONFIG / "pd_node.yaml", NODE_NAME), "pd_node.yaml")


def test_hardware_overlay_names_only_valid_pd_node_parameters():
    defaults = load_param_file(CONFIG / "pd_node.yaml", NODE_NAME)
    hardware = load_param_file(CONFIG / "hardware.yaml", NODE_NAME, other_nodes=True)
    assert set(hardware) <= set(PARAM_SPECS), sorted(set(hardware) - set(PARAM_SPECS))
    for name, value in hardware.items():
        check_value(name, PARAM_SPECS[name], coerce_value(name, value, defaults[name], "hw"), "hw")
    assert hardware["robot_host"] != defaults["robot_host"]


def test_sim_defaults_stay_on_loopback():
    assert load_param_file(CONFIG / "pd_node.yaml", NODE_NAME)["robot_host"] == "127.0.0.1"


@pytest.mark.parametrize("rate_hz", [999.0, 500.0, 1.0, 2000.0])
def test_a_loop_rate_other_than_the_simulators_step_rate_is_refused(rate_hz):
    with pytest.raises(ParameterConfigError, match=r"must be 1000\.0 Hz: the simulator steps 1 ms"):
        check_value("loop_rate_hz", PARAM_SPECS["loop_rate_hz"], rate_hz, "override")


def test_the_default_loop_rate_is_the_one_accepted_rate():
    defaults = load_param_file(CONFIG / "pd_node.yaml", NODE_NAME)
    assert defaults["loop_rate_hz"] == LOOP_RATE_HZ
    check_value("loop_rate_hz", PARAM_SPECS["loop_rate_hz"], LOOP_RATE_HZ, "override")
    assert PARAM_SPECS["loop_rate_hz"].read_only
