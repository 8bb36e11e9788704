"""config/mpc_node.yaml: the committed file loads, agrees with trajopt.yaml's grf, bad ones fail."""

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from jump_mpc.mpc_settings import (
    WEIGHTED_STATES,
    MpcSettingsError,
    load_mpc_node_settings,
    load_mpc_settings,
)
from jump_planner.trajopt_settings import load_trajopt_settings

CONFIG = Path(__file__).resolve().parents[3] / "config"


def test_committed_settings_load():
    node = load_mpc_node_settings()
    assert (node.rate_hz, node.horizon_steps) == (30.0, 10)
    settings = load_mpc_settings()
    assert settings == node.mpc
    assert len(settings.state_weights) == len(WEIGHTED_STATES)
    assert settings.force_weight > 0 and settings.terminal_weight_multiplier >= 1
    assert settings.osqp.time_limit_s < 1.0 / node.rate_hz


def test_force_limits_are_not_looser_than_the_trajectory_optimizers():
    """The MPC may not ask for forces the reference's optimizer was not allowed."""
    mpc = load_mpc_settings()
    trajopt = load_trajopt_settings()
    assert mpc.friction_coefficient <= trajopt.friction_coefficient
    assert mpc.normal_force_max_n <= trajopt.normal_force_max_n
    assert mpc.normal_force_min_n >= trajopt.normal_force_min_n


def _write(tmp_path, mutate):
    document = yaml.safe_load((CONFIG / "mpc_node.yaml").read_text())
    mutate(document["mpc_node"]["ros__parameters"])
    path = tmp_path / "mpc_node.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda r: r.update(extra=1), "key 'extra': unknown key (known: rate_hz, horizon_steps, "),
        (lambda r: r.pop("rate_hz"), "key 'rate_hz': missing"),
        (lambda r: r.update(horizon_steps=10.0), "key 'horizon_steps': must be an integer, got"),
        (lambda r: r.update(horizon_steps=0), "key 'horizon_steps': must be >= 1, got 0"),
        (lambda r: r["state_weights"].update(yaw=1.0), "key 'state_weights.yaw': unknown key"),
        (lambda r: r["state_weights"].pop("com_z"), "key 'state_weights.com_z': missing"),
        (lambda r: r["state_weights"].update(pitch=-1.0),
         "key 'state_weights.pitch': must be >= 0.0"),
        (lambda r: r.update(force_weight=0.0), "key 'force_weight': must be > 0.0"),
        (lambda r: r.update(force_weight="big"),
         "key 'force_weight': must be a finite number, got 'big'"),
        (lambda r: r.update(terminal_weight_multiplier=0.5),
         "key 'terminal_weight_multiplier': must be >= 1.0"),
        (lambda r: r.update(reference_residual_correction=1),
         "key 'reference_residual_correction': must be true or false"),
        (lambda r: r["grf"].update(normal_max_n=-5.0), "key 'grf.normal_max_n': must be > 0.0"),
        (lambda r: r["grf"].update(normal_min_n=600.0),
         "key 'grf.normal_max_n': must be > grf.normal_min_n (600.0), got 500.0"),
        (lambda r: r.update(grf=[1]), "key 'grf': must be a mapping, got list"),
        (lambda r: r["grf"].update(friction_coefficient=True),
         "key 'grf.friction_coefficient': must be a finite number, got True"),
        (lambda r: r["osqp"].update(max_iter=2.5), "key 'osqp.max_iter': must be an integer"),
        (lambda r: r["osqp"].update(max_iter=True), "key 'osqp.max_iter': must be an integer"),
        (lambda r: r["osqp"].update(eps_abs=float("nan")), "key 'osqp.eps_abs': must be a finite"),
        (lambda r: r["disturbance"].pop("max_com_az_m_s2"),
         "key 'disturbance.max_com_az_m_s2': missing"),
        (lambda r: r["disturbance"].update(time_constant_s=0.0),
         "key 'disturbance.time_constant_s': must be > 0.0"),
        (lambda r: r["disturbance"].update(max_pitch_acc_rad_s2=-1.0),
         "key 'disturbance.max_pitch_acc_rad_s2': must be >= 0.0"),
        (lambda r: r["torque_limit"].update(margin_nm=-0.5),
         "key 'torque_limit.margin_nm': must be >= 0.0"),
        (lambda r: r["torque_limit"].update(steps=1.5),
         "key 'torque_limit.steps': must be an integer, got 1.5"),
        (lambda r: r["torque_limit"].update(steps=-1),
         "key 'torque_limit.steps': must be >= 0, got -1"),
        (lambda r: r["payload_weights"].update(com_velocity_multiplier=0.0),
         "key 'payload_weights.com_velocity_multiplier': must be > 0.0"),
        (lambda r: r["payload_weights"].update(threshold_kg=-1.0),
         "key 'payload_weights.threshold_kg': must be >= 0.0"),
    ],
)
def test_malformed_settings_name_file_key_and_problem(tmp_path, mutate, message):
    path = _write(tmp_path, mutate)
    with pytest.raises(MpcSettingsError, match=re.escape(f"{path}: {message}")):
        load_mpc_settings(path)


def test_unreadable_duplicate_keys_or_not_the_nodes_file(tmp_path):
    with pytest.raises(MpcSettingsError, match="cannot read MPC config"):
        load_mpc_settings(tmp_path / "missing.yaml")
    path = tmp_path / "dup.yaml"
    path.write_text((CONFIG / "mpc_node.yaml").read_text() + "    force_weight: 2.0\n")
    with pytest.raises(MpcSettingsError, match="key 'force_weight' given twice"):
        load_mpc_settings(path)
    path.write_text("pd_node:\n  ros__parameters:\n    rate_hz: 30.0\n")
    with pytest.raises(MpcSettingsError, match="expected exactly one top-level key 'mpc_node'"):
        load_mpc_settings(path)


def test_the_core_imports_neither_rclpy_nor_the_planner():
    modules = ["srb_model", "horizon_reference", "condensed_qp", "osqp_solver", "mpc_settings",
               "disturbance", "jumping_mpc"]
    code = "\n".join([f"import jump_mpc.{m}" for m in modules] + [
        "import sys",
        "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'jump_planner')]",
        "assert not bad, bad",
    ])
    subprocess.run([sys.executable, "-c", code], check=True)
