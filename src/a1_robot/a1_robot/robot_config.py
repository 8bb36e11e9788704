"""Robot facts that are choices rather than URDF facts, loaded from ``config/robot.yaml``.

The URDF states the links, masses, limits and the hip spacing; this file states what we chose
on top of it: which mass variant is the nominal robot, the front-to-rear foothold distance
``d`` used by the trajectory optimizer (the paper's eq. 2) and to size stones, the standing
stance, the default foot-stone friction of the simulator and the joint PD gains that hold
that stance (used to settle the simulator and by the stance-hold check).

The stance is the same for front and rear legs, hips at 0, and must put every foot straight
under its thigh joint (checked on load), so with ``foot_span_m`` equal to the URDF's hip
spacing (2 x 0.1805 m = 0.361 m) the legs are vertical in stance.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from a1_robot.config_paths import config_dir
from a1_robot.joint_order import LEGS_SDK, SDK_JOINT_NAMES
from a1_robot.robot_description import RobotVariant, variant_by_name
from a1_robot.sagittal_leg import foot_offset_m, thigh_joint_positions_in_trunk_m
from a1_robot.settings import load_settings, setting
from a1_robot.urdf import foot_collision_radius_m, urdf_joint_limits

ROBOT_CONFIG_FILE = "robot.yaml"
FEET_UNDER_HIPS_TOLERANCE_M = 1e-3
"""How far (x, trunk frame) a stance foot may sit from under its thigh joint."""
MAX_FOOT_SPAN_M = 1.0


class RobotConfigError(ValueError):
    """A malformed robot config; the message names the file, the key and the problem."""


def _variant(name: object) -> RobotVariant:
    if not isinstance(name, str):
        raise ValueError(f"must be a string, got {name!r}")
    return variant_by_name(name)


@dataclass(frozen=True)
class RobotConfig:
    """The robot choices of ``config/robot.yaml`` (SI units, URDF angle convention).

    Attributes:
        variant: the robot's mass properties (``robot_description.VARIANTS``).
        foot_span_m: ``d``, the x distance between front and rear footholds on a stone.
        stance_thigh_rad: thigh angle of the standing stance (all legs).
        stance_calf_rad: calf angle of the standing stance (all legs).
        foot_stone_friction: default sliding friction coefficient between feet and terrain.
        foot_stone_contact_time_constant_s: the simulator's robot-terrain contact stiffness,
            as the time constant of its spring-damper [s].
        standing_kp_nm_per_rad: joint PD stiffness holding the stance, (hip, thigh, calf).
        standing_kd_nm_s_per_rad: joint PD damping holding the stance, (hip, thigh, calf).
        path: the file it was loaded from (``None`` if built in code).
    """

    variant: RobotVariant = setting(parse=_variant)
    foot_span_m: float = setting(gt=0.0, lt=MAX_FOOT_SPAN_M)
    stance_thigh_rad: float = setting("stance.thigh_rad")
    stance_calf_rad: float = setting("stance.calf_rad")
    foot_stone_friction: float = setting(gt=0.0)
    foot_stone_contact_time_constant_s: float = setting(gt=0.0)
    standing_kp_nm_per_rad: tuple[float, float, float] = setting("standing_pd.kp_nm_per_rad",
                                                                 gt=0.0)
    standing_kd_nm_s_per_rad: tuple[float, float, float] = setting(
        "standing_pd.kd_nm_s_per_rad", ge=0.0)
    path: Path | None = field(default=None, compare=False)

    def setting_problems(self) -> Iterator[tuple[str, str]]:
        """The stance inside the URDF's joint ranges, the feet under the hips."""
        limits = urdf_joint_limits()
        for joint, angle in (("thigh", self.stance_thigh_rad), ("calf", self.stance_calf_rad)):
            for name in SDK_JOINT_NAMES:
                lim = limits[name]
                if name.endswith(f"_{joint}_joint") and not lim.lower_rad < angle < lim.upper_rad:
                    yield f"stance_{joint}_rad", f"{angle} rad outside the URDF range of {name}"
        foot_x, _ = foot_offset_m(self.stance_thigh_rad, self.stance_calf_rad)
        if abs(foot_x) > FEET_UNDER_HIPS_TOLERANCE_M:
            yield "stance", (f"feet must be under the hips: foot is {foot_x:+.4f} m from its "
                             f"thigh joint in x (with equal links use calf_rad = -2 * thigh_rad)")

    def stance_joint_angles_sdk(self) -> np.ndarray:
        """Return the (12,) standing joint angles in SDK motor order (hips 0)."""
        per_leg = (0.0, self.stance_thigh_rad, self.stance_calf_rad)
        return np.array(per_leg * len(LEGS_SDK))

    def standing_gains_sdk(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(kp, kd)``, each (12,) in SDK motor order, of the stance-holding PD."""
        n = len(LEGS_SDK)
        return (
            np.array(self.standing_kp_nm_per_rad * n),
            np.array(self.standing_kd_nm_s_per_rad * n),
        )

    def stance_trunk_height_m(self) -> float:
        """Return the trunk origin's height above a flat support surface in the stance.

        The trunk level: the leg's vertical reach below the thigh joints, plus the thigh
        joints' height in the trunk frame (0 in the A1 URDF), plus the foot sphere radius.
        """
        _, foot_z = foot_offset_m(self.stance_thigh_rad, self.stance_calf_rad)
        thigh_z = float(thigh_joint_positions_in_trunk_m()[:, 2].mean())
        return -(thigh_z + foot_z) + foot_collision_radius_m()


def default_robot_config_path() -> Path:
    """Return ``<config dir>/robot.yaml``."""
    return config_dir() / ROBOT_CONFIG_FILE


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    """Load and validate a robot config (default: ``config/robot.yaml``).

    Raises:
        RobotConfigError: unreadable file, unknown or missing key, wrong type, value out of
            range, stance outside the URDF joint limits or feet not under the hips.
    """
    path = default_robot_config_path() if path is None else Path(path)
    return load_settings(RobotConfig, path, RobotConfigError, "robot config", path=path)
