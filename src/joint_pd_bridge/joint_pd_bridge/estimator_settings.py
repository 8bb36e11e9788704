"""Settings of the PD node's state estimator, loaded from ``config/estimator.yaml``.

Only choices live here: noise levels, contact thresholds, plausibility limits and validity
bounds (see the file for each one's meaning). Robot facts come from the planar model; the loop
period is the PD node's parameter and is passed to
:class:`joint_pd_bridge.state_estimator.StateEstimator` directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from a1_robot.config_paths import config_dir
from a1_robot.yaml_checks import YamlChecks, load_yaml_file

ESTIMATOR_CONFIG_FILE = "estimator.yaml"

_SECTIONS: dict[str, set[str]] = {
    "process_noise": {"acceleration_m_s2_per_sqrt_hz", "foothold_drift_m_per_sqrt_s"},
    "measurement_noise": {
        "leg_position_m", "leg_velocity_m_s", "unexpected_contact_noise_scale",
    },
    "kinematics": {"foot_rolling"},
    "initial_std": {"position_m", "velocity_m_s"},
    "contact": {"touchdown_counts", "liftoff_counts"},
    "slip_detection": {"velocity_gate_chi2", "max_foot_speed_m_s", "max_gated_s"},
    "plausibility": {
        "quaternion_norm_tolerance", "max_joint_speed_rad_s", "joint_step_margin_rad",
        "max_angular_speed_rad_s", "orientation_step_margin_rad", "max_specific_force_m_s2",
        "max_tick_gap_s",
    },
    "validity": {"max_foothold_relative_std_m", "max_velocity_std_m_s", "max_age_s"},
    "external_pose": {"position_noise_m", "max_age_s"},
}


class EstimatorSettingsError(ValueError):
    """A malformed estimator config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class EstimatorSettings:
    """The estimator's choices (SI units; forces in footForce counts).

    Attributes:
        acceleration_noise_m_s2_per_sqrt_hz: white acceleration noise density of the trunk.
        foothold_drift_m_per_sqrt_s: random-walk density of a latched stance foothold.
        leg_position_noise_m: std of a stance leg's trunk-to-foot vector.
        leg_velocity_noise_m_s: std of a stance leg's trunk-velocity measurement.
        unexpected_contact_noise_scale: noise factor (>= 1) of a contact the controller
            did not expect.
        foot_rolling: the feet roll without slipping: the point that stays put is the foot
            sphere centre shifted back by ``radius x`` the calf's absolute angle (rubber feet);
            false: the centre stays put (MuJoCo's soft contacts).
        initial_position_std_m: position std at initialization.
        initial_velocity_std_m_s: velocity std at initialization.
        touchdown_counts: footForce above which a foot in swing touches down.
        liftoff_counts: footForce below which a foot in stance lifts off (< touchdown).
        velocity_gate_chi2: squared Mahalanobis distance above which a stance pair's velocity
            measurement is taken for a slipping or lifting foot.
        max_foot_speed_m_s: foot speed (relative to the predicted trunk velocity) above which a
            stance pair's foot is taken for moving, whatever the covariance.
        max_gated_s: after every sensed pair was gated this long, they are used anyway.
        quaternion_norm_tolerance: largest accepted ``| |q| - 1 |`` of the IMU quaternion.
        max_joint_speed_rad_s: largest believable joint speed (|dq| and angle steps).
        joint_step_margin_rad: joint-angle step allowed on top of the speed bound.
        max_angular_speed_rad_s: largest believable |gyroscope| (and orientation steps).
        orientation_step_margin_rad: orientation step allowed on top of the speed bound.
        max_specific_force_m_s2: largest believable |accelerometer|.
        max_tick_gap_s: largest believable tick advance between two states.
        max_foothold_relative_std_m: the estimate is not valid with a larger std of the trunk
            position relative to the best-known latched foothold (the absolute position std
            grows without bound: no absolute measurement).
        max_velocity_std_m_s: the estimate is not valid with a larger velocity std.
        max_age_s: the estimate is not valid this long after the last accepted state.
        external_position_noise_m: std of an external pose's trunk position (motion capture).
        external_pose_max_age_s: an external pose older than this is dropped.
    """

    acceleration_noise_m_s2_per_sqrt_hz: float
    foothold_drift_m_per_sqrt_s: float
    leg_position_noise_m: float
    leg_velocity_noise_m_s: float
    unexpected_contact_noise_scale: float
    foot_rolling: bool
    initial_position_std_m: float
    initial_velocity_std_m_s: float
    touchdown_counts: float
    liftoff_counts: float
    velocity_gate_chi2: float
    max_foot_speed_m_s: float
    max_gated_s: float
    quaternion_norm_tolerance: float
    max_joint_speed_rad_s: float
    joint_step_margin_rad: float
    max_angular_speed_rad_s: float
    orientation_step_margin_rad: float
    max_specific_force_m_s2: float
    max_tick_gap_s: float
    max_foothold_relative_std_m: float
    max_velocity_std_m_s: float
    max_age_s: float
    external_position_noise_m: float
    external_pose_max_age_s: float


def default_estimator_config_path() -> Path:
    """Return ``<config dir>/estimator.yaml``."""
    return config_dir() / ESTIMATOR_CONFIG_FILE


def load_estimator_settings(path: str | Path | None = None) -> EstimatorSettings:
    """Load and validate the estimator settings (default: ``config/estimator.yaml``).

    Raises:
        EstimatorSettingsError: unreadable file, missing or unknown key, a value that is not a
            finite number (or a flag that is not a boolean), a noise or bound that is not
            positive, a noise scale below 1, or
            ``liftoff_counts`` not below ``touchdown_counts``.
    """
    path = default_estimator_config_path() if path is None else Path(path)
    raw = load_yaml_file(path, EstimatorSettingsError, "estimator config")
    checks = YamlChecks(
        path,
        EstimatorSettingsError,
        not_number="must be a finite number, got {value}",
        not_finite="must be a finite number, got {value}",
    )
    top = checks.exact_mapping(raw, "", set(_SECTIONS))
    sections = {
        name: checks.exact_mapping(top[name], name, keys) for name, keys in _SECTIONS.items()
    }

    def positive(key: str) -> float:
        section, name = key.split(".")
        value = checks.number(sections[section][name], key)
        if value <= 0.0:
            raise checks.fail(key, f"must be > 0, got {sections[section][name]!r}")
        return value

    scale = positive("measurement_noise.unexpected_contact_noise_scale")
    if scale < 1.0:
        raise checks.fail(
            "measurement_noise.unexpected_contact_noise_scale", f"must be >= 1, got {scale!r}"
        )
    touchdown = positive("contact.touchdown_counts")
    liftoff = positive("contact.liftoff_counts")
    if liftoff >= touchdown:
        raise checks.fail(
            "contact.liftoff_counts",
            f"must be below contact.touchdown_counts ({touchdown}) for hysteresis, got {liftoff}",
        )
    foot_rolling = sections["kinematics"]["foot_rolling"]
    if not isinstance(foot_rolling, bool):
        raise checks.fail("kinematics.foot_rolling", f"must be true or false, got {foot_rolling!r}")
    values: dict[str, Any] = {
        "foot_rolling": foot_rolling,
        "acceleration_noise_m_s2_per_sqrt_hz": positive(
            "process_noise.acceleration_m_s2_per_sqrt_hz"
        ),
        "foothold_drift_m_per_sqrt_s": positive("process_noise.foothold_drift_m_per_sqrt_s"),
        "leg_position_noise_m": positive("measurement_noise.leg_position_m"),
        "leg_velocity_noise_m_s": positive("measurement_noise.leg_velocity_m_s"),
        "unexpected_contact_noise_scale": scale,
        "initial_position_std_m": positive("initial_std.position_m"),
        "initial_velocity_std_m_s": positive("initial_std.velocity_m_s"),
        "touchdown_counts": touchdown,
        "liftoff_counts": liftoff,
        "velocity_gate_chi2": positive("slip_detection.velocity_gate_chi2"),
        "max_foot_speed_m_s": positive("slip_detection.max_foot_speed_m_s"),
        "max_gated_s": positive("slip_detection.max_gated_s"),
    }
    for name in sorted(_SECTIONS["plausibility"]):
        values[name] = positive(f"plausibility.{name}")
    for name in sorted(_SECTIONS["validity"]):
        values[name] = positive(f"validity.{name}")
    values["external_position_noise_m"] = positive("external_pose.position_noise_m")
    values["external_pose_max_age_s"] = positive("external_pose.max_age_s")
    return EstimatorSettings(**values)
