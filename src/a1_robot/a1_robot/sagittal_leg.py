"""Sagittal kinematics of one A1 leg with its hip (ab/ad) joint at zero, read from the URDF.

With the hip at 0 a leg moves in the vertical plane through its thigh joint: the thigh joint
(axis +y) and the calf joint (axis +y) form a planar two-link arm whose links are the
thigh-to-calf and calf-to-foot-centre offsets of the URDF. Angles follow the URDF convention:
a positive thigh angle swings the foot backwards (-x), the calf angle is negative (knee bent,
knee pointing backwards).

Positions are of the foot sphere's centre relative to the thigh joint, in the trunk frame
(x forward, z up), in metres.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from a1_robot.joint_order import LEGS_SDK
from a1_robot.robot_description import NOMINAL_VARIANT, pinocchio_model

_ALONG_Z_TOLERANCE_M = 1e-9


@functools.cache
def leg_link_lengths_m() -> tuple[float, float]:
    """Return ``(thigh_m, calf_m)``: thigh-joint-to-calf-joint and calf-joint-to-foot lengths.

    Raises:
        ValueError: if the URDF's offsets are not straight down (-z) or differ between legs,
            in which case this two-link model would be wrong.
    """
    model = pinocchio_model(NOMINAL_VARIANT)
    lengths = set()
    for leg in LEGS_SDK:
        calf = np.array(model.jointPlacements[model.getJointId(f"{leg}_calf_joint")].translation)
        foot = np.array(model.frames[model.getFrameId(f"{leg}_foot")].placement.translation)
        for name, offset in (("calf joint", calf), ("foot", foot)):
            if np.abs(offset[:2]).max() > _ALONG_Z_TOLERANCE_M or offset[2] >= 0.0:
                raise ValueError(f"{leg}: {name} offset {offset} is not straight down")
        lengths.add((round(-float(calf[2]), 12), round(-float(foot[2]), 12)))
    if len(lengths) != 1:
        raise ValueError(f"legs have different link lengths: {sorted(lengths)}")
    return lengths.pop()


@functools.cache
def thigh_joint_positions_in_trunk_m() -> np.ndarray:
    """Return the (4, 3) thigh-joint positions in the trunk frame with hips at 0, SDK leg order."""
    model = pinocchio_model(NOMINAL_VARIANT)
    rows = []
    for leg in LEGS_SDK:
        hip = model.jointPlacements[model.getJointId(f"{leg}_hip_joint")]
        thigh = model.jointPlacements[model.getJointId(f"{leg}_thigh_joint")]
        rows.append(np.array((hip * thigh).translation))
    return np.array(rows)


def foot_offset_m(thigh_rad: float, calf_rad: float) -> tuple[float, float]:
    """Return ``(x, z)`` of the foot centre relative to the thigh joint (trunk frame)."""
    l1, l2 = leg_link_lengths_m()
    x = -l1 * math.sin(thigh_rad) - l2 * math.sin(thigh_rad + calf_rad)
    z = -l1 * math.cos(thigh_rad) - l2 * math.cos(thigh_rad + calf_rad)
    return x, z


def leg_ik_rad(x_m: float, z_m: float) -> tuple[float, float]:
    """Return ``(thigh_rad, calf_rad)`` placing the foot centre at ``(x, z)`` from the thigh joint.

    Chooses the knee-backwards branch (calf angle negative), the A1's.

    Raises:
        ValueError: if the point is out of the leg's reach (or at full extension / fold).
    """
    l1, l2 = leg_link_lengths_m()
    r_sq = x_m * x_m + z_m * z_m
    cos_calf = (r_sq - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 < cos_calf < 1.0:
        raise ValueError(
            f"foot offset ({x_m:.4f}, {z_m:.4f}) m is out of reach "
            f"(distance {math.sqrt(r_sq):.4f} m, links {l1} + {l2} m)"
        )
    calf = -math.acos(cos_calf)
    thigh = math.atan2(-x_m, -z_m) - math.atan2(l2 * math.sin(calf), l1 + l2 * math.cos(calf))
    return thigh, calf
