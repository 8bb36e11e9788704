"""Gains of the 1 kHz jumping controller, loaded strictly from ``config/jump_controller.yaml``.

One source of truth for the contact legs' joint PD (eq. 9), the swing legs' Cartesian PD
(eq. 10), the hips' hold, the touchdown rule and the bound on the MPC's torque correction.
Every key is required and no other is allowed; a bad value raises :class:`ControllerConfigError`
naming the file and the key.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from a1_robot.config_paths import config_dir
from a1_robot.lowlevel.layout import KD_MAX, KP_MAX
from a1_robot.settings import load_settings, setting
from joint_pd_bridge.lateral_control import LateralGains
from joint_pd_bridge.payload_estimate import PayloadWeighingSettings

CONTROLLER_CONFIG_FILE = "jump_controller.yaml"
LOWCMD_FIELD = "what the LowCmd field holds"
"""Why a motor gain is bounded: the codec would clamp a larger one silently."""


class ControllerConfigError(ValueError):
    """A malformed controller config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class ControllerConfig:
    """The jumping controller's gains (SI units).

    Attributes:
        contact_kp_nm_per_rad: (2,) motor Kp of a contact leg's (thigh, calf).
        contact_kd_nm_s_per_rad: (2,) motor Kd of a contact leg's (thigh, calf).
        start_contact_kd_nm_s_per_rad: (2,) the same in the run's start jump (from standing).
        touchdown_kd_nm_s_per_rad: (2,) a contact leg's Kd at the tick its pair goes onto the
            contact law; it blends linearly into the contact Kd over ``touchdown_ramp_s`` (0:
            the contact Kd at once).
        touchdown_ramp_s: that blend's length.
        swing_kp_n_per_m: (2,) Cartesian stiffness of a swing foot, world (x, z).
        swing_kd_n_s_per_m: (2,) Cartesian damping of a swing foot, world (x, z).
        swing_joint_kp_nm_per_rad: (2,) motor Kp toward q_d under the Cartesian law.
        swing_joint_kd_nm_s_per_rad: (2,) motor Kd toward dq_d under the Cartesian law.
        swing_reference_feedforward: whether swing legs also get the reference torque tau_d.
        swing_world_frame_s: swing feet follow the reference in the trunk's frame until this
            long before their touchdown, then blend into the world-frame foothold targets
            (0: world frame throughout, eq. (10) as written).
        swing_late_reach_m_s: a landing later than its reference's end meets a lower stone:
            the swing feet's world-frame targets then move down at this speed (0: held at the
            reference's last sample).
        swing_late_reach_max_m: how far down at most.
        swing_late_reach_after_s: the reach starts this long after the reference's end (a few
            ms late is a landing's timing, not a lower stone).
        hip_kp_nm_per_rad: motor Kp holding each hip at 0.
        hip_kd_nm_s_per_rad: motor Kd of the hips.
        yaw_kp_nm_per_rad, yaw_kd_nm_s_per_rad, lateral_to_yaw_rad_per_m, max_yaw_target_rad,
            max_differential_nm: the lateral stabilizer (:mod:`joint_pd_bridge.control_laws`).
        hip_lateral: the hips' out-of-plane laws (:mod:`joint_pd_bridge.lateral_control`).
        touchdown_min_airborne_s: the front feet must have been off the ground this long after
            the reference's take-off before a contact counts as the touchdown.
        reanchor_window_s: the followed reference's re-anchored copy replaces it only this long
            after its measured start (:mod:`joint_pd_bridge.reference_tracker`).
        max_delta_tau_nm: per-motor bound on the MPC correction.
        payload_weighing: the standing robot's weighing (:mod:`joint_pd_bridge.payload_estimate`).
        path: the file it came from (``None`` if built in code).
    """

    contact_kp_nm_per_rad: np.ndarray = setting(
        "contact_joint_pd.kp_nm_per_rad", length=2, gt=0.0, le=KP_MAX, note=LOWCMD_FIELD)
    contact_kd_nm_s_per_rad: np.ndarray = setting(
        "contact_joint_pd.kd_nm_s_per_rad", length=2, ge=0.0, le=KD_MAX, note=LOWCMD_FIELD)
    start_contact_kd_nm_s_per_rad: np.ndarray = setting(
        "contact_joint_pd.start_kd_nm_s_per_rad", length=2, ge=0.0, le=KD_MAX,
        note=LOWCMD_FIELD)
    touchdown_kd_nm_s_per_rad: np.ndarray = setting(
        "contact_joint_pd.touchdown_kd_nm_s_per_rad", length=2, ge=0.0, le=KD_MAX,
        note=LOWCMD_FIELD)
    touchdown_ramp_s: float = setting("contact_joint_pd.touchdown_ramp_s", ge=0.0)
    swing_kp_n_per_m: np.ndarray = setting("swing_cartesian_pd.kp_n_per_m", length=2, gt=0.0)
    swing_kd_n_s_per_m: np.ndarray = setting("swing_cartesian_pd.kd_n_s_per_m", length=2, ge=0.0)
    swing_joint_kp_nm_per_rad: np.ndarray = setting(
        "swing_cartesian_pd.joint_kp_nm_per_rad", length=2, ge=0.0, le=KP_MAX, note=LOWCMD_FIELD)
    swing_joint_kd_nm_s_per_rad: np.ndarray = setting(
        "swing_cartesian_pd.joint_kd_nm_s_per_rad", length=2, ge=0.0, le=KD_MAX,
        note=LOWCMD_FIELD)
    swing_reference_feedforward: bool = setting("swing_cartesian_pd.reference_feedforward")
    swing_world_frame_s: float = setting("swing_cartesian_pd.world_frame_s", ge=0.0)
    swing_late_reach_m_s: float = setting("swing_cartesian_pd.late_reach_m_s", ge=0.0, le=5.0)
    swing_late_reach_max_m: float = setting("swing_cartesian_pd.late_reach_max_m", ge=0.0,
                                            le=0.15)
    swing_late_reach_after_s: float = setting("swing_cartesian_pd.late_reach_after_s", ge=0.0,
                                              le=0.2)
    # The hips are held by this PD alone: a zero stiffness would leave them free.
    hip_kp_nm_per_rad: float = setting("hip_pd.kp_nm_per_rad", gt=0.0, le=KP_MAX,
                                       note=LOWCMD_FIELD)
    hip_kd_nm_s_per_rad: float = setting("hip_pd.kd_nm_s_per_rad", ge=0.0, le=KD_MAX,
                                         note=LOWCMD_FIELD)
    yaw_kp_nm_per_rad: float = setting("lateral_stabilizer.yaw_kp_nm_per_rad", ge=0.0)
    yaw_kd_nm_s_per_rad: float = setting("lateral_stabilizer.yaw_kd_nm_s_per_rad", ge=0.0)
    lateral_to_yaw_rad_per_m: float = setting("lateral_stabilizer.lateral_to_yaw_rad_per_m",
                                              ge=0.0)
    max_yaw_target_rad: float = setting("lateral_stabilizer.max_yaw_target_rad", ge=0.0)
    max_differential_nm: float = setting("lateral_stabilizer.max_differential_nm", ge=0.0)
    hip_lateral: LateralGains = setting()
    touchdown_min_airborne_s: float = setting("touchdown.min_airborne_s", ge=0.0)
    reanchor_window_s: float = setting("touchdown.reanchor_window_s", ge=0.0)
    max_delta_tau_nm: float = setting(ge=0.0)
    payload_weighing: PayloadWeighingSettings = setting()
    path: Path | None = field(default=None, compare=False)


def default_controller_config_path() -> Path:
    """Return ``<config dir>/jump_controller.yaml``."""
    return config_dir() / CONTROLLER_CONFIG_FILE


def load_controller_config(path: str | Path | None = None) -> ControllerConfig:
    """Load and validate a controller config (default: ``config/jump_controller.yaml``).

    Raises:
        ControllerConfigError: unreadable file, unknown or missing key, wrong type, a negative
            gain, a non-positive stiffness where one is needed.
    """
    path = default_controller_config_path() if path is None else Path(path)
    return load_settings(ControllerConfig, path, ControllerConfigError, "controller config",
                         path=path)
