"""The planar A1's parameters, extracted from Pinocchio: the one place its numbers come from.

Five bodies move in the world x-z plane (REP-103: x forward, z up):

- the trunk body: everything rigid with the floating base when the hips are at 0 (trunk, IMU
  link, the four hip links with their thigh shoulders);
- the front and rear thigh pairs and calf pairs (each calf with its foot). A pair is the left
  and the right link summed: mass and ``Iyy`` add, the pair's CoM is the mass-weighted one.

Every number comes from :func:`a1_robot.robot_description.pinocchio_model`
(:func:`planar_params`), so the planar model is the 3D model restricted to left = right and hips
at 0 (tested against Pinocchio). The equations built on them are in
:mod:`a1_robot.planar_casadi`; their numeric evaluation in :mod:`a1_robot.planar_model`.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from a1_robot.robot_description import (
    NOMINAL_VARIANT,
    TRUNK_FRAME,
    RobotVariant,
    pinocchio_model,
)
from a1_robot.urdf import a1_urdf_path, foot_collision_radius_m

LEGS: tuple[str, str] = ("front", "rear")
"""Leg pairs in the order of every per-leg row of this module."""

PLANAR_JOINTS: tuple[str, str, str, str] = ("front_thigh", "front_calf", "rear_thigh", "rear_calf")
"""Actuated planar joints, the order of ``tau`` and of ``q[3:]``."""

PIN_SIDES: dict[str, tuple[str, str]] = {"front": ("FL", "FR"), "rear": ("RL", "RR")}
"""URDF leg prefixes making up each planar leg pair (left, right)."""

TRUNK_COLLISION_GEOMETRY = "trunk_0"
"""Name Pinocchio gives the trunk link's collision box."""

_SAME_SIDE_TOLERANCE_M = 1e-12
_IDENTITY_TOLERANCE = 1e-12
_DIGEST_DECIMALS = 12


class PlanarModelError(ValueError):
    """Raised when the 3D robot does not reduce to the planar model, or on malformed input."""


def check_leg(leg: str) -> str:
    """Return ``leg`` if it is one of :data:`LEGS`.

    Raises:
        PlanarModelError: if it is not.
    """
    if leg not in LEGS:
        raise PlanarModelError(f"unknown leg {leg!r}; expected one of {LEGS}")
    return leg


@dataclass(frozen=True)
class PlanarBody:
    """Sagittal mass properties of one planar body, in the body's own frame.

    Attributes:
        mass_kg: mass.
        com_m: CoM ``(x, z)`` in the body frame.
        iyy_kg_m2: moment of inertia about the axis through the CoM parallel to +y.
    """

    mass_kg: float
    com_m: tuple[float, float]
    iyy_kg_m2: float


@dataclass(frozen=True)
class PlanarLegPair:
    """Geometry and mass properties of one leg pair (left + right summed).

    Frames: the thigh frame sits on the thigh joint axis and turns with the thigh angle, the
    calf frame on the calf joint axis; both coincide with the URDF joint frames projected on
    the sagittal plane.

    Attributes:
        hip_in_trunk_m: thigh joint axis ``(x, z)`` in the trunk frame.
        knee_in_thigh_m: calf joint axis ``(x, z)`` in the thigh frame.
        foot_in_calf_m: foot frame origin (foot sphere centre) ``(x, z)`` in the calf frame.
        thigh: the two thighs.
        calf: the two calves with their feet.
        thigh_armature_kg_m2: rotor inertia on the thigh coordinate (pair sum).
        calf_armature_kg_m2: rotor inertia on the calf coordinate (pair sum).
    """

    hip_in_trunk_m: tuple[float, float]
    knee_in_thigh_m: tuple[float, float]
    foot_in_calf_m: tuple[float, float]
    thigh: PlanarBody
    calf: PlanarBody
    thigh_armature_kg_m2: float
    calf_armature_kg_m2: float


@dataclass(frozen=True)
class PlanarParams:
    """Every geometry and mass fact of the planar A1 (SI units), derived from Pinocchio.

    Attributes:
        variant_name: the :class:`RobotVariant` the numbers come from.
        gravity_m_s2: magnitude of gravity, acting along world -z.
        trunk: the trunk body (trunk + IMU + hips at 0), in the trunk frame.
        front: the front leg pair.
        rear: the rear leg pair.
        motors_per_pair: motors driving one planar joint (left + right).
        trunk_box_center_m: centre ``(x, z)`` of the trunk collision box in the trunk frame.
        trunk_box_size_m: ``(length along x, height along z)`` of the trunk collision box.
        foot_radius_m: radius of the foot collision spheres.
        joint_lower_rad: lower joint limits, :data:`PLANAR_JOINTS` order.
        joint_upper_rad: upper joint limits, :data:`PLANAR_JOINTS` order.
        joint_torque_limit_nm: per-motor torque limits, :data:`PLANAR_JOINTS` order.
        joint_velocity_limit_rad_s: joint speed limits, :data:`PLANAR_JOINTS` order.
    """

    variant_name: str
    gravity_m_s2: float
    trunk: PlanarBody
    front: PlanarLegPair
    rear: PlanarLegPair
    motors_per_pair: int
    trunk_box_center_m: tuple[float, float]
    trunk_box_size_m: tuple[float, float]
    foot_radius_m: float
    joint_lower_rad: tuple[float, float, float, float]
    joint_upper_rad: tuple[float, float, float, float]
    joint_torque_limit_nm: tuple[float, float, float, float]
    joint_velocity_limit_rad_s: tuple[float, float, float, float]

    def leg(self, name: str) -> PlanarLegPair:
        """Return the leg pair called ``name`` (one of :data:`LEGS`)."""
        return getattr(self, check_leg(name))

    @property
    def total_mass_kg(self) -> float:
        """Mass of the whole robot."""
        return self.trunk.mass_kg + sum(
            self.leg(n).thigh.mass_kg + self.leg(n).calf.mass_kg for n in LEGS
        )

    def digest(self) -> str:
        """Return a stable 16-hex-digit hash of every value, for gait-file metadata.

        Floats are rounded to 12 decimals first, so last-bit differences between platforms
        (Pinocchio's composite inertias) do not change the digest; any real change does.
        """
        text = json.dumps(_canonical(dataclasses.asdict(self)), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _canonical(value: object) -> object:
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, float):
        return f"{round(value, _DIGEST_DECIMALS) + 0.0:.12g}"
    return value


def _xz(vector: np.ndarray) -> tuple[float, float]:
    return (float(vector[0]), float(vector[2]))


def _planar_body(inertias: Sequence[pin.Inertia]) -> PlanarBody:
    """Sum 3D inertias expressed in one frame whose y axis is the planar rotation axis."""
    total = inertias[0]
    for inertia in inertias[1:]:
        total = total + inertia
    return PlanarBody(
        mass_kg=float(total.mass), com_m=_xz(total.lever), iyy_kg_m2=float(total.inertia[1, 1])
    )


def _check_identity_rotation(what: str, rotation: np.ndarray) -> None:
    if np.max(np.abs(rotation - np.eye(3))) > _IDENTITY_TOLERANCE:
        raise PlanarModelError(f"{what}: rotated joint placement; the planar model needs none")


def _same_for_both_sides(what: str, left: tuple[float, float], right: tuple[float, float]) -> None:
    if max(abs(a - b) for a, b in zip(left, right, strict=True)) > _SAME_SIDE_TOLERANCE_M:
        raise PlanarModelError(f"{what}: left {left} and right {right} differ in the x-z plane")


@functools.cache
def _collision_model() -> pin.GeometryModel:
    return pin.buildGeomFromUrdf(pinocchio_model(), str(a1_urdf_path()), pin.COLLISION)


def _trunk_box() -> tuple[tuple[float, float], tuple[float, float]]:
    geometry = _collision_model()
    if not geometry.existGeometryName(TRUNK_COLLISION_GEOMETRY):
        raise PlanarModelError(f"the URDF has no collision geometry {TRUNK_COLLISION_GEOMETRY}")
    box = geometry.geometryObjects[geometry.getGeometryId(TRUNK_COLLISION_GEOMETRY)]
    if box.parentJoint != 1 or not hasattr(box.geometry, "halfSide"):
        raise PlanarModelError("the trunk collision geometry is not a box on the floating base")
    _check_identity_rotation("trunk collision box", box.placement.rotation)
    half = np.asarray(box.geometry.halfSide)
    return _xz(box.placement.translation), (float(2 * half[0]), float(2 * half[2]))


@functools.cache
def planar_params(variant: RobotVariant = NOMINAL_VARIANT) -> PlanarParams:
    """Derive the planar parameters of ``variant`` from its Pinocchio model.

    Raises:
        PlanarModelError: if the 3D model does not reduce to the planar one (a rotated joint
            placement, an axis other than x for hips and y for thighs and calves, left and
            right legs differing in the x-z plane, or gravity not along -z).
    """
    model = pinocchio_model(variant)
    gravity = np.asarray(model.gravity.linear)
    if abs(gravity[0]) > 0.0 or abs(gravity[1]) > 0.0 or gravity[2] >= 0.0:
        raise PlanarModelError(f"gravity {gravity} is not along world -z")
    trunk_frame = model.frames[model.getFrameId(TRUNK_FRAME)]
    if trunk_frame.parentJoint != 1 or not trunk_frame.placement.isIdentity():
        raise PlanarModelError("the trunk frame is not the floating-base joint frame")

    def joint(name: str, shortname: str) -> int:
        if not model.existJointName(name):
            raise PlanarModelError(f"the Pinocchio model has no joint {name}")
        jid = model.getJointId(name)
        if model.joints[jid].shortname() != shortname:
            raise PlanarModelError(f"{name} is a {model.joints[jid].shortname()}, not {shortname}")
        _check_identity_rotation(name, model.jointPlacements[jid].rotation)
        return jid

    trunk_parts = [model.inertias[1]]
    pairs: dict[str, PlanarLegPair] = {}
    lower, upper, effort, velocity = [], [], [], []
    for leg in LEGS:
        per_side: dict[str, list] = {k: [] for k in ("hip", "knee", "foot", "thigh", "calf")}
        armature = {"thigh": 0.0, "calf": 0.0}
        limits: dict[str, list[tuple[float, float, float, float]]] = {"thigh": [], "calf": []}
        for side in PIN_SIDES[leg]:
            hip = joint(f"{side}_hip_joint", "JointModelRX")
            thigh = joint(f"{side}_thigh_joint", "JointModelRY")
            calf = joint(f"{side}_calf_joint", "JointModelRY")
            if model.parents[thigh] != hip or model.parents[calf] != thigh:
                raise PlanarModelError(f"{side} leg joints are not chained hip -> thigh -> calf")
            trunk_parts.append(model.jointPlacements[hip].act(model.inertias[hip]))
            hip_to_thigh = model.jointPlacements[hip] * model.jointPlacements[thigh]
            per_side["hip"].append(_xz(hip_to_thigh.translation))
            per_side["knee"].append(_xz(model.jointPlacements[calf].translation))
            foot = model.frames[model.getFrameId(f"{side}_foot")]
            if foot.parentJoint != calf:
                raise PlanarModelError(f"{side}_foot is not attached to {side}_calf_joint")
            per_side["foot"].append(_xz(foot.placement.translation))
            per_side["thigh"].append(model.inertias[thigh])
            per_side["calf"].append(model.inertias[calf])
            for part, jid in (("thigh", thigh), ("calf", calf)):
                iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
                armature[part] += float(model.armature[iv])
                limits[part].append(
                    (
                        float(model.lowerPositionLimit[iq]),
                        float(model.upperPositionLimit[iq]),
                        float(model.effortLimit[iv]),
                        float(model.velocityLimit[iv]),
                    )
                )
        for key in ("hip", "knee", "foot"):
            _same_for_both_sides(f"{leg} {key}", per_side[key][0], per_side[key][1])
        for part in ("thigh", "calf"):
            left, right = limits[part]
            if left != right:
                raise PlanarModelError(f"{leg} {part}: left limits {left} != right {right}")
            lower.append(left[0])
            upper.append(left[1])
            effort.append(left[2])
            velocity.append(left[3])
        pairs[leg] = PlanarLegPair(
            hip_in_trunk_m=per_side["hip"][0],
            knee_in_thigh_m=per_side["knee"][0],
            foot_in_calf_m=per_side["foot"][0],
            thigh=_planar_body(per_side["thigh"]),
            calf=_planar_body(per_side["calf"]),
            thigh_armature_kg_m2=armature["thigh"],
            calf_armature_kg_m2=armature["calf"],
        )
    box_center, box_size = _trunk_box()
    return PlanarParams(
        variant_name=variant.name,
        gravity_m_s2=float(-gravity[2]),
        trunk=_planar_body(trunk_parts),
        front=pairs["front"],
        rear=pairs["rear"],
        motors_per_pair=len(PIN_SIDES["front"]),
        trunk_box_center_m=box_center,
        trunk_box_size_m=box_size,
        foot_radius_m=foot_collision_radius_m(),
        joint_lower_rad=tuple(lower),
        joint_upper_rad=tuple(upper),
        joint_torque_limit_nm=tuple(effort),
        joint_velocity_limit_rad_s=tuple(velocity),
    )
