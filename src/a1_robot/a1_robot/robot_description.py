"""The one definition of the robot the project simulates and controls.

Our nominal robot is the paper's 12 kg A1 (Table I): example-robot-data's URDF with the body
rigidly attached to the floating base (trunk + IMU link, "the trunk body") given the mass that
makes the whole robot weigh 12 kg and Table I's principal inertia 0.017 / 0.056 / 0.065 kg m^2
about its centre of mass. The URDF's own 13.74 kg robot stays available as ``URDF_VARIANT``: to
controllers built on the nominal model it is an unknown 1.74 kg payload.

Pinocchio, MuJoCo and the planar model all take the trunk body from :func:`trunk_body_inertial`,
so they cannot disagree.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from a1_robot.urdf import a1_urdf_path

TABLE_I_TOTAL_MASS_KG = 12.0
TABLE_I_TRUNK_INERTIA_KG_M2 = (0.017, 0.056, 0.065)
TRUNK_FRAME = "trunk"


@dataclass(frozen=True)
class RobotVariant:
    """Which mass properties the trunk body gets.

    Attributes:
        name: identifier used in configs and file metadata.
        total_mass_kg: the whole robot's mass; ``None`` keeps the URDF's trunk mass.
        trunk_inertia_kg_m2: principal inertia (xx, yy, zz) of the trunk body about its CoM,
            in the trunk frame; ``None`` keeps the URDF's.
    """

    name: str
    total_mass_kg: float | None
    trunk_inertia_kg_m2: tuple[float, float, float] | None


NOMINAL_VARIANT = RobotVariant("paper_12kg", TABLE_I_TOTAL_MASS_KG, TABLE_I_TRUNK_INERTIA_KG_M2)
URDF_VARIANT = RobotVariant("urdf_13_74kg", None, None)
VARIANTS = {v.name: v for v in (NOMINAL_VARIANT, URDF_VARIANT)}


def variant_by_name(name: str) -> RobotVariant:
    """Return the variant called ``name``; raises ``ValueError`` listing the known ones."""
    try:
        return VARIANTS[name]
    except KeyError:
        raise ValueError(f"unknown robot variant {name!r}; known: {sorted(VARIANTS)}") from None


@functools.cache
def _urdf_pinocchio_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(a1_urdf_path()), pin.JointModelFreeFlyer())


@dataclass(frozen=True)
class TrunkInertial:
    """Mass properties of the trunk body, expressed in the trunk frame (SI units).

    The arrays are read-only: :func:`trunk_body_inertial` is cached, so every caller shares them.
    """

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray
    """3x3 inertia about the CoM."""


@functools.cache
def trunk_body_inertial(variant: RobotVariant = NOMINAL_VARIANT) -> TrunkInertial:
    """Return the trunk body's mass properties for ``variant`` (see the module docstring)."""
    urdf_model = _urdf_pinocchio_model()
    root = urdf_model.inertias[1]
    legs_mass = sum(urdf_model.inertias[j].mass for j in range(2, urdf_model.njoints))
    mass = root.mass if variant.total_mass_kg is None else variant.total_mass_kg - legs_mass
    if mass <= 0.0:
        raise ValueError(f"variant {variant.name}: trunk mass {mass} kg is not positive")
    inertia = (
        np.array(root.inertia)
        if variant.trunk_inertia_kg_m2 is None
        else np.diag(variant.trunk_inertia_kg_m2)
    )
    com = np.array(root.lever, dtype=np.float64)
    inertia = np.array(inertia, dtype=np.float64)
    com.setflags(write=False)
    inertia.setflags(write=False)
    return TrunkInertial(mass_kg=float(mass), com_m=com, inertia_kg_m2=inertia)


@functools.cache
def pinocchio_model(variant: RobotVariant = NOMINAL_VARIANT) -> pin.Model:
    """Return the free-flyer Pinocchio model of the A1 for ``variant``.

    The configuration is ``[x y z qx qy qz qw, 12 joints in Pinocchio order]``. Do not mutate
    the returned model: it is shared (copy it first).
    """
    model = _urdf_pinocchio_model().copy()
    trunk = trunk_body_inertial(variant)
    model.inertias[1] = pin.Inertia(trunk.mass_kg, trunk.com_m, trunk.inertia_kg_m2)
    return model


def pinocchio_joint_names(model: pin.Model) -> list[str]:
    """Return the names of the 12 actuated joints in Pinocchio's velocity order."""
    return [name for name in model.names[2:]]


def total_mass_kg(variant: RobotVariant = NOMINAL_VARIANT) -> float:
    """Return the whole robot's mass."""
    model = pinocchio_model(variant)
    return float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
