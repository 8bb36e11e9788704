"""Gains of the 1 kHz jumping controller, loaded strictly from ``config/jump_controller.yaml``.

One source of truth for the contact legs' joint PD (eq. 9), the swing legs' Cartesian PD
(eq. 10), the hips' hold, the touchdown rule and the bound on the MPC's torque correction.
Every key is required and no other is allowed; a bad value raises :class:`ControllerConfigError`
naming the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from a1_robot.config_paths import config_dir
from a1_robot.lowlevel.layout import KD_MAX, KP_MAX
from a1_robot.yaml_checks import YamlChecks, load_yaml_file
from joint_pd_bridge.lateral_control import LateralGains

CONTROLLER_CONFIG_FILE = "jump_controller.yaml"
MAX_HIP_PLACEMENT_RAD = 0.4
"""Bound on ``hip_lateral.max_hip_angle_rad``: well inside the URDF's hip range (+-0.8 rad)."""


class ControllerConfigError(ValueError):
    """A malformed controller config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class ControllerConfig:
    """The jumping controller's gains (SI units).

    Attributes:
        contact_kp_nm_per_rad: (2,) motor Kp of a contact leg's (thigh, calf).
        contact_kd_nm_s_per_rad: (2,) motor Kd of a contact leg's (thigh, calf).
        swing_kp_n_per_m: (2,) Cartesian stiffness of a swing foot, world (x, z).
        swing_kd_n_s_per_m: (2,) Cartesian damping of a swing foot, world (x, z).
        swing_joint_kp_nm_per_rad: (2,) motor Kp toward q_d under the Cartesian law.
        swing_joint_kd_nm_s_per_rad: (2,) motor Kd toward dq_d under the Cartesian law.
        swing_reference_feedforward: whether swing legs also get the reference torque tau_d.
        hip_kp_nm_per_rad: motor Kp holding each hip at 0.
        hip_kd_nm_s_per_rad: motor Kd of the hips.
        yaw_kp_nm_per_rad, yaw_kd_nm_s_per_rad, lateral_to_yaw_rad_per_m, max_yaw_target_rad,
            max_differential_nm: the lateral stabilizer (:mod:`joint_pd_bridge.control_laws`).
        hip_lateral: the hips' out-of-plane laws (:mod:`joint_pd_bridge.lateral_control`).
        touchdown_min_airborne_s: the front feet must have been off the ground this long after
            the reference's take-off before a contact counts as the touchdown.
        max_delta_tau_nm: per-motor bound on the MPC correction.
        path: the file it came from (``None`` if built in code).
    """

    contact_kp_nm_per_rad: np.ndarray
    contact_kd_nm_s_per_rad: np.ndarray
    swing_kp_n_per_m: np.ndarray
    swing_kd_n_s_per_m: np.ndarray
    swing_joint_kp_nm_per_rad: np.ndarray
    swing_joint_kd_nm_s_per_rad: np.ndarray
    swing_reference_feedforward: bool
    hip_kp_nm_per_rad: float
    hip_kd_nm_s_per_rad: float
    yaw_kp_nm_per_rad: float
    yaw_kd_nm_s_per_rad: float
    lateral_to_yaw_rad_per_m: float
    max_yaw_target_rad: float
    max_differential_nm: float
    hip_lateral: LateralGains
    touchdown_min_airborne_s: float
    max_delta_tau_nm: float
    path: Path | None = field(default=None, compare=False)


def default_controller_config_path() -> Path:
    """Return ``<config dir>/jump_controller.yaml``."""
    return config_dir() / CONTROLLER_CONFIG_FILE


_TOP_KEYS = {"contact_joint_pd", "swing_cartesian_pd", "hip_pd", "lateral_stabilizer",
             "hip_lateral", "touchdown", "max_delta_tau_nm"}
_HIP_LATERAL_KEYS = {"y_kp_n_per_m", "y_kd_n_s_per_m", "yaw_kp_nm_per_rad",
                     "yaw_kd_nm_s_per_rad", "roll_kp_nm_per_rad", "roll_kd_nm_s_per_rad",
                     "max_force_n", "placement_gain", "max_hip_angle_rad"}
_LATERAL_KEYS = {"yaw_kp_nm_per_rad", "yaw_kd_nm_s_per_rad", "lateral_to_yaw_rad_per_m",
                 "max_yaw_target_rad", "max_differential_nm"}
_CONTACT_KEYS = {"kp_nm_per_rad", "kd_nm_s_per_rad"}
_SWING_KEYS = {"kp_n_per_m", "kd_n_s_per_m", "joint_kp_nm_per_rad", "joint_kd_nm_s_per_rad",
               "reference_feedforward"}
_HIP_KEYS = {"kp_nm_per_rad", "kd_nm_s_per_rad"}
_TOUCHDOWN_KEYS = {"min_airborne_s"}


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Load and validate a controller config (default: ``config/jump_controller.yaml``).

    Raises:
        ControllerConfigError: unreadable file, unknown or missing key, wrong type, a negative
            gain, a non-positive stiffness where one is needed.
    """
    path = default_controller_config_path() if path is None else Path(path)
    raw = load_yaml_file(path, ControllerConfigError, "controller config")
    checks = YamlChecks(path, ControllerConfigError, not_number="must be a number, got {value}",
                        not_finite="must be finite, got {value}")
    mapping = checks.exact_mapping

    def non_negative(value: Any, key: str, positive: bool = False,
                     maximum: float = np.inf) -> float:
        number = checks.number(value, key)
        if number < 0.0 or (positive and number == 0.0):
            raise checks.fail(key, f"must be {'> 0' if positive else '>= 0'}, got {number}")
        if number > maximum:
            raise checks.fail(key, f"must be <= {maximum:g} (what the LowCmd field holds), "
                                   f"got {number}")
        return number

    def pair(value: Any, key: str, positive: bool = False,
             maximum: float = np.inf) -> np.ndarray:
        numbers = checks.number_list(value, key)
        if len(numbers) != 2:
            raise checks.fail(key, f"must be a list of 2 numbers, got {len(numbers)}")
        for i, number in enumerate(numbers):
            non_negative(number, f"{key}[{i}]", positive, maximum)
        array = np.array(numbers)
        array.flags.writeable = False
        return array

    top = mapping(raw, "", _TOP_KEYS)
    contact = mapping(top["contact_joint_pd"], "contact_joint_pd", _CONTACT_KEYS)
    swing = mapping(top["swing_cartesian_pd"], "swing_cartesian_pd", _SWING_KEYS)
    hip = mapping(top["hip_pd"], "hip_pd", _HIP_KEYS)
    touchdown = mapping(top["touchdown"], "touchdown", _TOUCHDOWN_KEYS)
    lateral = mapping(top["lateral_stabilizer"], "lateral_stabilizer", _LATERAL_KEYS)
    lateral_values = {key: non_negative(lateral[key], f"lateral_stabilizer.{key}")
                      for key in sorted(_LATERAL_KEYS)}
    hip_lateral = mapping(top["hip_lateral"], "hip_lateral", _HIP_LATERAL_KEYS)
    hip_lateral_values = {key: non_negative(hip_lateral[key], f"hip_lateral.{key}")
                          for key in sorted(_HIP_LATERAL_KEYS)}
    if hip_lateral_values["placement_gain"] > 1.0:
        raise checks.fail("hip_lateral.placement_gain",
                          f"must be <= 1 (a fraction), got {hip_lateral_values['placement_gain']}")
    if hip_lateral_values["max_hip_angle_rad"] > MAX_HIP_PLACEMENT_RAD:
        raise checks.fail("hip_lateral.max_hip_angle_rad",
                          f"must be <= {MAX_HIP_PLACEMENT_RAD}, got "
                          f"{hip_lateral_values['max_hip_angle_rad']}")
    feedforward = swing["reference_feedforward"]
    if not isinstance(feedforward, bool):
        raise checks.fail("swing_cartesian_pd.reference_feedforward",
                          f"must be true or false, got {feedforward!r}")
    max_delta = non_negative(top["max_delta_tau_nm"], "max_delta_tau_nm")
    return ControllerConfig(
        contact_kp_nm_per_rad=pair(contact["kp_nm_per_rad"], "contact_joint_pd.kp_nm_per_rad",
                                   positive=True, maximum=KP_MAX),
        contact_kd_nm_s_per_rad=pair(contact["kd_nm_s_per_rad"],
                                     "contact_joint_pd.kd_nm_s_per_rad", maximum=KD_MAX),
        swing_kp_n_per_m=pair(swing["kp_n_per_m"], "swing_cartesian_pd.kp_n_per_m",
                              positive=True),
        swing_kd_n_s_per_m=pair(swing["kd_n_s_per_m"], "swing_cartesian_pd.kd_n_s_per_m"),
        swing_joint_kp_nm_per_rad=pair(swing["joint_kp_nm_per_rad"],
                                       "swing_cartesian_pd.joint_kp_nm_per_rad", maximum=KP_MAX),
        swing_joint_kd_nm_s_per_rad=pair(swing["joint_kd_nm_s_per_rad"],
                                         "swing_cartesian_pd.joint_kd_nm_s_per_rad",
                                         maximum=KD_MAX),
        swing_reference_feedforward=feedforward,
        # The hips are held by this PD alone: a zero stiffness would leave them free.
        hip_kp_nm_per_rad=non_negative(hip["kp_nm_per_rad"], "hip_pd.kp_nm_per_rad",
                                       positive=True, maximum=KP_MAX),
        hip_kd_nm_s_per_rad=non_negative(hip["kd_nm_s_per_rad"], "hip_pd.kd_nm_s_per_rad",
                                         maximum=KD_MAX),
        **lateral_values,
        hip_lateral=LateralGains(**hip_lateral_values),
        touchdown_min_airborne_s=non_negative(touchdown["min_airborne_s"],
                                              "touchdown.min_airborne_s"),
        max_delta_tau_nm=max_delta,
        path=path,
    )
