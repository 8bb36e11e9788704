"""Settings of the PD node's state estimator, loaded from ``config/estimator.yaml``.

Only choices live here: noise levels, contact thresholds, plausibility limits and validity
bounds (see the file for each one's meaning). Robot facts come from the planar model; the loop
period is the PD node's parameter and is passed to
:class:`joint_pd_bridge.state_estimator.StateEstimator` directly.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from a1_robot.config_paths import config_dir
from a1_robot.settings import load_settings, setting

ESTIMATOR_CONFIG_FILE = "estimator.yaml"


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

    acceleration_noise_m_s2_per_sqrt_hz: float = setting(
        "process_noise.acceleration_m_s2_per_sqrt_hz", gt=0.0)
    foothold_drift_m_per_sqrt_s: float = setting("process_noise.foothold_drift_m_per_sqrt_s",
                                                 gt=0.0)
    leg_position_noise_m: float = setting("measurement_noise.leg_position_m", gt=0.0)
    leg_velocity_noise_m_s: float = setting("measurement_noise.leg_velocity_m_s", gt=0.0)
    unexpected_contact_noise_scale: float = setting(
        "measurement_noise.unexpected_contact_noise_scale", ge=1.0)
    foot_rolling: bool = setting("kinematics.foot_rolling")
    initial_position_std_m: float = setting("initial_std.position_m", gt=0.0)
    initial_velocity_std_m_s: float = setting("initial_std.velocity_m_s", gt=0.0)
    touchdown_counts: float = setting("contact.touchdown_counts", gt=0.0)
    liftoff_counts: float = setting("contact.liftoff_counts", gt=0.0)
    velocity_gate_chi2: float = setting("slip_detection.velocity_gate_chi2", gt=0.0)
    max_foot_speed_m_s: float = setting("slip_detection.max_foot_speed_m_s", gt=0.0)
    max_gated_s: float = setting("slip_detection.max_gated_s", gt=0.0)
    quaternion_norm_tolerance: float = setting("plausibility.quaternion_norm_tolerance", gt=0.0)
    max_joint_speed_rad_s: float = setting("plausibility.max_joint_speed_rad_s", gt=0.0)
    joint_step_margin_rad: float = setting("plausibility.joint_step_margin_rad", gt=0.0)
    max_angular_speed_rad_s: float = setting("plausibility.max_angular_speed_rad_s", gt=0.0)
    orientation_step_margin_rad: float = setting("plausibility.orientation_step_margin_rad",
                                                 gt=0.0)
    max_specific_force_m_s2: float = setting("plausibility.max_specific_force_m_s2", gt=0.0)
    max_tick_gap_s: float = setting("plausibility.max_tick_gap_s", gt=0.0)
    max_foothold_relative_std_m: float = setting("validity.max_foothold_relative_std_m", gt=0.0)
    max_velocity_std_m_s: float = setting("validity.max_velocity_std_m_s", gt=0.0)
    max_age_s: float = setting("validity.max_age_s", gt=0.0)
    external_position_noise_m: float = setting("external_pose.position_noise_m", gt=0.0)
    external_pose_max_age_s: float = setting("external_pose.max_age_s", gt=0.0)

    def setting_problems(self) -> Iterator[tuple[str, str]]:
        """The contact hysteresis (:mod:`a1_robot.settings`)."""
        if self.liftoff_counts >= self.touchdown_counts:
            yield "liftoff_counts", (f"must be below contact.touchdown_counts "
                                     f"({self.touchdown_counts}) for hysteresis, got "
                                     f"{self.liftoff_counts}")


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
    return load_settings(EstimatorSettings, path, EstimatorSettingsError, "estimator config")
