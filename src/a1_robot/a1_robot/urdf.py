"""Locate the A1 URDF shipped by example-robot-data and read the facts it states.

The URDF is never copied into this repository: it is found through the installed
``example-robot-data`` package, either the PyPI (cmeel) wheel or a ROS install on
``AMENT_PREFIX_PATH``.
"""

from __future__ import annotations

import functools
import importlib.metadata
import os
import pathlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass

URDF_RELATIVE_PATH = "example-robot-data/robots/a1_description/urdf/a1.urdf"


class UrdfNotFoundError(FileNotFoundError):
    """Raised when no installed example-robot-data provides the A1 URDF."""


@functools.cache
def a1_urdf_path() -> pathlib.Path:
    """Return the path of ``a1_description/urdf/a1.urdf`` from example-robot-data.

    Raises:
        UrdfNotFoundError: if neither the PyPI wheel nor a ROS install provides it.
    """
    candidates: list[pathlib.Path] = []
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        candidates.append(pathlib.Path(dist.locate_file("cmeel.prefix/share")) / URDF_RELATIVE_PATH)
    except importlib.metadata.PackageNotFoundError:
        pass
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(pathlib.Path(prefix) / "share" / URDF_RELATIVE_PATH)
    for path in candidates:
        if path.is_file():
            return path
    raise UrdfNotFoundError(
        "a1.urdf not found; install example-robot-data (pip) or source a ROS install "
        f"providing it. Looked in: {[str(c) for c in candidates]}"
    )


@dataclass(frozen=True)
class JointLimit:
    """Limits of one revolute joint as the URDF states them (SI units)."""

    lower_rad: float
    upper_rad: float
    effort_nm: float
    velocity_rad_s: float


LIMIT_ATTRIBUTES = ("lower", "upper", "effort", "velocity")
"""The ``<limit>`` attributes a revolute joint must state (the URDF spec requires them)."""


@functools.cache
def urdf_joint_limits() -> dict[str, JointLimit]:
    """Return the ``<limit>`` of every revolute joint of the A1 URDF, by joint name."""
    return joint_limits_from_urdf(a1_urdf_path())


def joint_limits_from_urdf(path: pathlib.Path) -> dict[str, JointLimit]:
    """Return the ``<limit>`` of every revolute joint of the URDF at ``path``, by joint name.

    Raises:
        ValueError: a revolute joint without ``<limit>``, or a limit attribute missing or not a
            number; the message names the file, the joint and the attribute.
    """
    root = ET.parse(path).getroot()
    limits: dict[str, JointLimit] = {}
    for joint in root.iter("joint"):
        if joint.get("type") != "revolute":
            continue
        name = joint.get("name", "")
        lim = joint.find("limit")
        if lim is None:
            raise ValueError(f"{path}: revolute joint {name} has no <limit>")
        values = {}
        for attribute in LIMIT_ATTRIBUTES:
            text = lim.get(attribute)
            if text is None:
                raise ValueError(f"{path}: joint {name}: <limit> has no '{attribute}' attribute")
            try:
                values[attribute] = float(text)
            except ValueError:
                raise ValueError(
                    f"{path}: joint {name}: <limit> '{attribute}' is not a number: {text!r}"
                ) from None
        limits[name] = JointLimit(
            lower_rad=values["lower"],
            upper_rad=values["upper"],
            effort_nm=values["effort"],
            velocity_rad_s=values["velocity"],
        )
    return limits


@functools.cache
def foot_collision_radius_m() -> float:
    """Return the radius of the feet's collision spheres (all four are equal)."""
    root = ET.parse(a1_urdf_path()).getroot()
    radii = set()
    for link in root.iter("link"):
        if not (link.get("name", "").endswith("_foot")):
            continue
        sphere = link.find("collision/geometry/sphere")
        if sphere is not None:
            radii.add(float(sphere.get("radius", "nan")))
    if len(radii) != 1:
        raise ValueError(f"{a1_urdf_path()}: expected one foot collision radius, found {radii}")
    return radii.pop()
