"""Robot config, config-dir lookup and the sagittal leg kinematics behind the stance."""

import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from a1_robot import config_paths
from a1_robot.joint_order import LEGS_SDK, SDK_JOINT_NAMES
from a1_robot.robot_config import RobotConfigError, load_robot_config
from a1_robot.robot_description import NOMINAL_VARIANT, pinocchio_model
from a1_robot.sagittal_leg import (
    foot_offset_m,
    leg_ik_rad,
    leg_link_lengths_m,
    thigh_joint_positions_in_trunk_m,
)
from a1_robot.urdf import foot_collision_radius_m

SHIPPED = config_paths.config_dir() / "robot.yaml"


def shipped_raw() -> dict:
    return yaml.safe_load(SHIPPED.read_text())


def write(tmp_path: Path, raw: dict) -> Path:
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def pin_feet_in_trunk(q_joints_sdk: np.ndarray) -> np.ndarray:
    """Foot positions (4, 3), SDK legs, in the trunk frame, from Pinocchio with the base at 0."""
    model = pinocchio_model(NOMINAL_VARIANT)
    data = model.createData()
    names = [model.names[j] for j in range(2, model.njoints)]
    q = pin.neutral(model)
    for name, value in zip(SDK_JOINT_NAMES, q_joints_sdk, strict=True):
        q[7 + names.index(name)] = value
    pin.framesForwardKinematics(model, data, q)
    return np.array([data.oMf[model.getFrameId(f"{leg}_foot")].translation for leg in LEGS_SDK])


def test_shipped_config_loads():
    cfg = load_robot_config()
    assert cfg.variant == NOMINAL_VARIANT
    assert cfg.path == SHIPPED
    hip_x = thigh_joint_positions_in_trunk_m()[:, 0]
    assert cfg.foot_span_m == pytest.approx(hip_x[0] - hip_x[2])  # = URDF hip spacing
    kp, kd = cfg.standing_gains_sdk()
    assert kp.shape == kd.shape == (12,) and np.all(kp > 0) and np.all(kd >= 0)
    q = cfg.stance_joint_angles_sdk()
    assert q.shape == (12,)
    np.testing.assert_array_equal(q[0::3], 0.0)
    np.testing.assert_array_equal(q[1::3], cfg.stance_thigh_rad)
    np.testing.assert_array_equal(q[2::3], cfg.stance_calf_rad)


def test_stance_puts_feet_under_hips_at_the_stance_height():
    cfg = load_robot_config()
    feet = pin_feet_in_trunk(cfg.stance_joint_angles_sdk())
    thighs = thigh_joint_positions_in_trunk_m()
    np.testing.assert_allclose(feet[:, 0], thighs[:, 0], atol=1e-3)
    np.testing.assert_allclose(feet[:, 1], thighs[:, 1], atol=1e-12)
    np.testing.assert_allclose(
        -feet[:, 2] + foot_collision_radius_m(), cfg.stance_trunk_height_m(), atol=1e-12
    )


def test_sagittal_leg_matches_pinocchio_and_ik_inverts_it():
    rng = np.random.default_rng(7)
    l1, l2 = leg_link_lengths_m()
    assert l1 > 0 and l2 > 0
    thighs = thigh_joint_positions_in_trunk_m()
    for _ in range(20):
        thigh = rng.uniform(-0.5, 1.5)
        calf = rng.uniform(-2.6, -1.0)
        q = np.tile([0.0, thigh, calf], 4)
        feet = pin_feet_in_trunk(q)
        x, z = foot_offset_m(thigh, calf)
        np.testing.assert_allclose(feet[:, 0] - thighs[:, 0], x, atol=1e-12)
        np.testing.assert_allclose(feet[:, 2] - thighs[:, 2], z, atol=1e-12)
        thigh_ik, calf_ik = leg_ik_rad(x, z)
        assert thigh_ik == pytest.approx(thigh, abs=1e-9)
        assert calf_ik == pytest.approx(calf, abs=1e-9)
    with pytest.raises(ValueError, match="out of reach"):
        leg_ik_rad(0.0, -(l1 + l2 + 0.01))


@pytest.mark.parametrize(
    ("edit", "key", "problem"),
    [
        (lambda r: r.update(varaint="x"), "varaint", "unknown key"),
        (lambda r: r.pop("foot_span_m"), "foot_span_m", "missing"),
        (lambda r: r.update(variant="heavy"), "variant", "unknown robot variant"),
        (lambda r: r.update(foot_span_m=-0.3), "foot_span_m", "must be > 0.0, got -0.3"),
        (lambda r: r.update(foot_span_m=1.0), "foot_span_m", "must be < 1.0, got 1.0"),
        (lambda r: r.update(foot_span_m="wide"), "foot_span_m", "must be a finite number"),
        (lambda r: r.update(variant=12), "variant", "must be a string"),
        (lambda r: r["stance"].update(thigh_rad=0.7), "stance", "feet must be under the hips"),
        (lambda r: r["stance"].update(calf_rad=-3.0), "stance.calf_rad", "outside the URDF"),
        (lambda r: r.update(foot_stone_friction=0.0), "foot_stone_friction", "must be > 0.0"),
        (lambda r: r.update(foot_stone_contact_time_constant_s=-0.01),
         "foot_stone_contact_time_constant_s", "must be > 0.0"),
        (lambda r: r["standing_pd"].update(kp_nm_per_rad=[1, 2]), "standing_pd.kp_nm_per_rad",
         "list of 3"),
        (lambda r: r["standing_pd"].update(kd_nm_s_per_rad=[1, -2, 1]),
         r"standing_pd.kd_nm_s_per_rad\[1\]", "must be >= 0.0"),
        (lambda r: r["standing_pd"].update(kp_nm_per_rad=[1, 0, 1]),
         r"standing_pd.kp_nm_per_rad\[1\]", "must be > 0.0"),
        (lambda r: r.update(stance=[0.8, -1.6]), "stance", "must be a mapping"),
    ],
)
def test_malformed_robot_config(tmp_path, edit, key, problem):
    raw = shipped_raw()
    edit(raw)
    path = write(tmp_path, raw)
    expected = rf"^{re.escape(str(path))}: key '{key}': .*{problem}"
    with pytest.raises(RobotConfigError, match=expected):
        load_robot_config(path)


def test_config_dir_lookup(tmp_path, monkeypatch):
    monkeypatch.delenv(config_paths.CONFIG_DIR_ENV, raising=False)
    source = config_paths.config_dir()
    assert (source / "robot.yaml").is_file() and (source / "courses").is_dir()
    monkeypatch.setenv(config_paths.CONFIG_DIR_ENV, str(tmp_path))
    with pytest.raises(config_paths.ConfigDirNotFoundError, match=config_paths.CONFIG_DIR_ENV):
        config_paths.config_dir()
    (tmp_path / "robot.yaml").write_text(SHIPPED.read_text())
    assert config_paths.config_dir() == tmp_path
    assert load_robot_config().path == tmp_path / "robot.yaml"


def test_config_dir_falls_back_to_the_ament_share(tmp_path, monkeypatch):
    monkeypatch.delenv(config_paths.CONFIG_DIR_ENV, raising=False)
    share = tmp_path / "share" / "a1_robot"
    (share / "config").mkdir(parents=True)
    (share / "config" / "robot.yaml").write_text(SHIPPED.read_text())
    index = tmp_path / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True)
    (index / "a1_robot").write_text("")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    monkeypatch.setattr(config_paths, "_source_tree_config_dir", lambda: tmp_path / "nowhere")
    assert config_paths.config_dir() == share / "config"
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "empty"))
    with pytest.raises(config_paths.ConfigDirNotFoundError, match="looked in"):
        config_paths.config_dir()


def test_stance_height_is_the_leg_reach_plus_foot_radius():
    cfg = load_robot_config()
    l1, l2 = leg_link_lengths_m()
    expected = (l1 + l2) * math.cos(cfg.stance_thigh_rad) + foot_collision_radius_m()
    assert cfg.stance_trunk_height_m() == pytest.approx(expected, abs=1e-12)


def test_a_key_given_twice_is_refused_naming_file_key_and_line(tmp_path):
    path = tmp_path / "robot.yaml"
    lines = SHIPPED.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line and line[0].isalpha())
    path.write_text("\n".join([*lines, lines[first]]) + "\n")
    key = lines[first].split(":")[0]
    with pytest.raises(RobotConfigError) as info:
        load_robot_config(path)
    assert str(info.value) == (f"{path}: cannot read robot config: line {len(lines) + 1}: key "
                               f"{key!r} given twice (first at line {first + 1})")
