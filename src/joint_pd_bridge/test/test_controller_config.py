"""config/jump_controller.yaml: the committed file loads, and malformed files fail by key."""

import re

import pytest
import yaml

from a1_robot.config_paths import config_dir
from joint_pd_bridge.controller_config import ControllerConfigError, load_controller_config

COMMITTED = config_dir() / "jump_controller.yaml"


def test_the_committed_config_loads():
    config = load_controller_config()
    assert config.path == COMMITTED
    assert config.contact_kp_nm_per_rad.shape == (2,) and config.swing_kp_n_per_m.min() > 0.0
    assert config.max_delta_tau_nm > 0.0


def write(tmp_path, raw) -> str:
    path = tmp_path / "controller.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda raw: raw.update(extra=1), "extra"),
        (lambda raw: raw.pop("hip_pd"), "hip_pd"),
        (lambda raw: raw["contact_joint_pd"].update(kp_nm_per_rad=[100.0]),
         "contact_joint_pd.kp_nm_per_rad"),
        (lambda raw: raw["swing_cartesian_pd"].update(kd_n_s_per_m=[10.0, -1.0]),
         "swing_cartesian_pd.kd_n_s_per_m[1]"),
        (lambda raw: raw["swing_cartesian_pd"].update(kp_n_per_m=[0.0, 500.0]),
         "swing_cartesian_pd.kp_n_per_m[0]"),
        (lambda raw: raw["swing_cartesian_pd"].update(reference_feedforward="yes"),
         "swing_cartesian_pd.reference_feedforward"),
        (lambda raw: raw["lateral_stabilizer"].update(yaw_kp_nm_per_rad=float("nan")),
         "lateral_stabilizer.yaw_kp_nm_per_rad"),
        (lambda raw: raw.update(max_delta_tau_nm=-1.0), "max_delta_tau_nm"),
        (lambda raw: raw["contact_joint_pd"].update(touchdown_ramp_s=-0.01),
         "contact_joint_pd.touchdown_ramp_s"),
        (lambda raw: raw["contact_joint_pd"].update(touchdown_kd_nm_s_per_rad=[-1.0, 2.0]),
         "contact_joint_pd.touchdown_kd_nm_s_per_rad[0]"),
        (lambda raw: raw["contact_joint_pd"].update(start_kd_nm_s_per_rad=[5.0]),
         "contact_joint_pd.start_kd_nm_s_per_rad"),
        (lambda raw: raw.pop("hip_lateral"), "hip_lateral"),
        (lambda raw: raw["hip_lateral"].update(y_kp_n_per_m=-1.0), "hip_lateral.y_kp_n_per_m"),
        (lambda raw: raw["hip_lateral"].update(roll_kd_nm_s_per_rad=float("nan")),
         "hip_lateral.roll_kd_nm_s_per_rad"),
        (lambda raw: raw["hip_lateral"].update(placement_gain=1.5), "hip_lateral.placement_gain"),
        (lambda raw: raw["hip_lateral"].update(max_hip_angle_rad=0.5),
         "hip_lateral.max_hip_angle_rad"),
        (lambda raw: raw["hip_lateral"].update(extra=1.0), "hip_lateral.extra"),
        (lambda raw: raw["payload_weighing"].update(window_s=0.0), "payload_weighing.window_s"),
        (lambda raw: raw["payload_weighing"].update(max_rate=float("nan")),
         "payload_weighing.max_rate"),
        (lambda raw: raw.pop("payload_weighing"), "payload_weighing"),
        # Beyond what the LowCmd's i16 fields hold (the codec would clamp them silently).
        (lambda raw: raw["contact_joint_pd"].update(kp_nm_per_rad=[100.0, 1500.0]),
         "contact_joint_pd.kp_nm_per_rad[1]"),
        (lambda raw: raw["swing_cartesian_pd"].update(joint_kd_nm_s_per_rad=[3000.0, 1.0]),
         "swing_cartesian_pd.joint_kd_nm_s_per_rad[0]"),
        (lambda raw: raw["hip_pd"].update(kd_nm_s_per_rad=2100.0), "hip_pd.kd_nm_s_per_rad"),
        # Hips are held by their PD alone.
        (lambda raw: raw["hip_pd"].update(kp_nm_per_rad=0.0), "hip_pd.kp_nm_per_rad"),
    ],
)
def test_a_bad_value_names_its_key(tmp_path, edit, key):
    raw = yaml.safe_load(COMMITTED.read_text())
    edit(raw)
    with pytest.raises(ControllerConfigError, match=re.escape(f"key '{key}'")):
        load_controller_config(write(tmp_path, raw))
