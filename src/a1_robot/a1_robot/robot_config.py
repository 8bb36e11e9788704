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

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from a1_robot.config_paths import config_dir
from a1_robot.joint_order import JOINTS_PER_LEG, LEGS_SDK, SDK_JOINT_NAMES
from a1_robot.robot_description import RobotVariant, variant_by_name
from a1_robot.sagittal_leg import foot_offset_m, thigh_joint_positions_in_trunk_m
from a1_robot.urdf import foot_collision_radius_m, urdf_joint_limits
from a1_robot.yaml_checks import YamlChecks, load_yaml_file

ROBOT_CONFIG_FILE = "robot.yaml"
FEET_UNDER_HIPS_TOLERANCE_M = 1e-3
"""How far (x, trunk frame) a stance foot may sit from under its thigh joint."""
MAX_FOOT_SPAN_M = 1.0


class RobotConfigError(ValueError):
    """A malformed robot config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class RobotConfig:
    """The robot choices of ``config/robot.yaml`` (SI units, URDF angle convention).

    Attributes:
        variant: the robot's mass properties (``robot_description.VARIANTS``).
        foot_span_m: ``d``, the x distance between front and rear footholds on a stone.
        stance_thigh_rad: thigh angle of the standing stance (all legs).
        stance_calf_rad: calf angle of the standing stance (all legs).
        foot_stone_friction: default sliding friction coefficient between feet and terrain.
        standing_kp_nm_per_rad: joint PD stiffness holding the stance, (hip, thigh, calf).
        standing_kd_nm_s_per_rad: joint PD damping holding the stance, (hip, thigh, calf).
        path: the file it was loaded from (``None`` if built in code).
    """

    variant: RobotVariant
    foot_span_m: float
    stance_thigh_rad: float
    stance_calf_rad: float
    foot_stone_friction: float
    standing_kp_nm_per_rad: tuple[float, float, float]
    standing_kd_nm_s_per_rad: tuple[float, float, float]
    path: Path | None = field(default=None, compare=False)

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


_KNOWN_KEYS = {"variant", "foot_span_m", "stance", "foot_stone_friction", "standing_pd"}
_STANCE_KEYS = {"thigh_rad", "calf_rad"}
_PD_KEYS = {"kp_nm_per_rad", "kd_nm_s_per_rad"}


def load_robot_config(path: str | Path | None = None) -> RobotConfig:
    """Load and validate a robot config (default: ``config/robot.yaml``).

    Raises:
        RobotConfigError: unreadable file, unknown or missing key, wrong type, value out of
            range, stance outside the URDF joint limits or feet not under the hips.
    """
    path = default_robot_config_path() if path is None else Path(path)
    raw = load_yaml_file(path, RobotConfigError, "robot config")

    checks = YamlChecks(
        path,
        RobotConfigError,
        not_number="must be a number, got {value}",
        not_finite="must be finite, got {value}",
    )
    fail = checks.fail
    number = checks.number
    mapping = checks.exact_mapping

    def triple(value: Any, key: str) -> tuple[float, float, float]:
        if not isinstance(value, list) or len(value) != len(JOINTS_PER_LEG):
            raise fail(key, f"must be a list of {len(JOINTS_PER_LEG)} numbers {JOINTS_PER_LEG}")
        hip, thigh, calf = (number(v, f"{key}[{i}]") for i, v in enumerate(value))
        return hip, thigh, calf

    top = mapping(raw, "", _KNOWN_KEYS)
    if not isinstance(top["variant"], str):
        raise fail("variant", f"must be a string, got {top['variant']!r}")
    try:
        variant = variant_by_name(top["variant"])
    except ValueError as exc:
        raise fail("variant", str(exc)) from None
    foot_span = number(top["foot_span_m"], "foot_span_m")
    if not 0.0 < foot_span < MAX_FOOT_SPAN_M:
        raise fail("foot_span_m", f"must be in (0, {MAX_FOOT_SPAN_M}) m, got {foot_span}")
    stance = mapping(top["stance"], "stance", _STANCE_KEYS)
    thigh = number(stance["thigh_rad"], "stance.thigh_rad")
    calf = number(stance["calf_rad"], "stance.calf_rad")
    limits = urdf_joint_limits()
    for joint, angle in (("thigh", thigh), ("calf", calf)):
        for name in SDK_JOINT_NAMES:
            lim = limits[name]
            if name.endswith(f"_{joint}_joint") and not lim.lower_rad < angle < lim.upper_rad:
                raise fail(f"stance.{joint}_rad", f"{angle} rad outside the URDF range of {name}")
    foot_x, _ = foot_offset_m(thigh, calf)
    if abs(foot_x) > FEET_UNDER_HIPS_TOLERANCE_M:
        raise fail(
            "stance",
            f"feet must be under the hips: foot is {foot_x:+.4f} m from its thigh joint in x "
            f"(with equal links use calf_rad = -2 * thigh_rad)",
        )
    friction = number(top["foot_stone_friction"], "foot_stone_friction")
    if friction <= 0.0:
        raise fail("foot_stone_friction", f"must be positive, got {friction}")
    pd = mapping(top["standing_pd"], "standing_pd", _PD_KEYS)
    kp = triple(pd["kp_nm_per_rad"], "standing_pd.kp_nm_per_rad")
    kd = triple(pd["kd_nm_s_per_rad"], "standing_pd.kd_nm_s_per_rad")
    if min(kp) <= 0.0:
        raise fail("standing_pd.kp_nm_per_rad", f"must be positive, got {list(kp)}")
    if min(kd) < 0.0:
        raise fail("standing_pd.kd_nm_s_per_rad", f"must be non-negative, got {list(kd)}")
    return RobotConfig(
        variant=variant,
        foot_span_m=foot_span,
        stance_thigh_rad=thigh,
        stance_calf_rad=calf,
        foot_stone_friction=friction,
        standing_kp_nm_per_rad=kp,
        standing_kd_nm_s_per_rad=kd,
        path=path,
    )
