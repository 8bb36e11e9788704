"""The robot description: the paper's 12 kg A1 (Table I) and the URDF's limits, from the URDF.

Expected numbers are the specification (the paper's Table I, the URDF's stated limits), typed
here on purpose: the code under test reads them from the URDF and the variant definitions.
"""

import importlib.metadata
import pathlib

import numpy as np
import pinocchio as pin
import pytest

from a1_robot import robot_description, urdf
from a1_robot.joint_order import SDK_JOINT_NAMES
from a1_robot.robot_description import (
    NOMINAL_VARIANT,
    URDF_VARIANT,
    pinocchio_joint_names,
    pinocchio_model,
    total_mass_kg,
    trunk_body_inertial,
    variant_by_name,
)

REPO_ROOT = pathlib.Path(__file__).resolve().parents[3]

# Table I of the paper
PAPER_TOTAL_MASS_KG = 12.0
PAPER_TRUNK_INERTIA_KG_M2 = (0.017, 0.056, 0.065)
# the URDF's own robot (example-robot-data a1_description: 6.0 kg trunk)
URDF_TOTAL_MASS_KG = 13.741
# the A1's joint limits (Unitree a1_const), rad
HIP_RANGE = (-0.802, 0.802)
THIGH_RANGE = (-1.05, 4.19)
CALF_RANGE = (-2.70, -0.916)
EFFORT_NM = 33.5
VELOCITY_RAD_S = 21.0


def test_nominal_robot_weighs_12_kg():
    assert total_mass_kg(NOMINAL_VARIANT) == pytest.approx(PAPER_TOTAL_MASS_KG, abs=1e-9)
    assert pin.computeTotalMass(pinocchio_model(NOMINAL_VARIANT)) == pytest.approx(
        PAPER_TOTAL_MASS_KG, abs=1e-9
    )


def test_urdf_variant_keeps_the_urdf_mass():
    assert total_mass_kg(URDF_VARIANT) == pytest.approx(URDF_TOTAL_MASS_KG, abs=5e-4)
    difference = total_mass_kg(URDF_VARIANT) - total_mass_kg(NOMINAL_VARIANT)
    assert difference == pytest.approx(URDF_TOTAL_MASS_KG - PAPER_TOTAL_MASS_KG, abs=5e-4)


def test_nominal_trunk_inertia_is_table_one():
    inertia = np.asarray(pinocchio_model(NOMINAL_VARIANT).inertias[1].inertia)
    np.testing.assert_allclose(inertia, np.diag(PAPER_TRUNK_INERTIA_KG_M2), rtol=0, atol=1e-12)
    trunk = trunk_body_inertial(NOMINAL_VARIANT)
    np.testing.assert_allclose(trunk.inertia_kg_m2, inertia, rtol=0, atol=0)


def test_variants_differ_only_in_the_trunk():
    nominal, urdf_model = pinocchio_model(NOMINAL_VARIANT), pinocchio_model(URDF_VARIANT)
    assert nominal.nq == urdf_model.nq == 19 and nominal.nv == urdf_model.nv == 18
    np.testing.assert_array_equal(nominal.inertias[1].lever, urdf_model.inertias[1].lever)
    for j in range(2, nominal.njoints):
        assert nominal.inertias[j] == urdf_model.inertias[j]
        assert nominal.jointPlacements[j] == urdf_model.jointPlacements[j]


def test_urdf_variant_is_the_unmodified_urdf():
    reloaded = pin.buildModelFromUrdf(str(urdf.a1_urdf_path()), pin.JointModelFreeFlyer())
    model = pinocchio_model(URDF_VARIANT)
    for j in range(model.njoints):
        assert model.inertias[j] == reloaded.inertias[j]


def test_variant_by_name():
    assert variant_by_name(NOMINAL_VARIANT.name) is NOMINAL_VARIANT
    assert variant_by_name(URDF_VARIANT.name) is URDF_VARIANT
    with pytest.raises(ValueError, match="unknown robot variant 'heavy'"):
        variant_by_name("heavy")


def test_every_joint_has_the_a1_limits():
    limits = urdf.urdf_joint_limits()
    assert set(limits) == set(SDK_JOINT_NAMES)
    ranges = {"hip": HIP_RANGE, "thigh": THIGH_RANGE, "calf": CALF_RANGE}
    for name, limit in limits.items():
        lower, upper = ranges[name.split("_")[1]]
        assert limit.lower_rad == pytest.approx(lower, abs=1e-2), name
        assert limit.upper_rad == pytest.approx(upper, abs=1e-2), name
        assert limit.effort_nm == EFFORT_NM, name
        assert limit.velocity_rad_s == VELOCITY_RAD_S, name


def test_pinocchio_limits_are_the_urdf_limits():
    model = pinocchio_model(NOMINAL_VARIANT)
    limits = urdf.urdf_joint_limits()
    assert sorted(pinocchio_joint_names(model)) == sorted(SDK_JOINT_NAMES)
    for name in pinocchio_joint_names(model):
        joint = model.joints[model.getJointId(name)]
        assert model.lowerPositionLimit[joint.idx_q] == limits[name].lower_rad
        assert model.upperPositionLimit[joint.idx_q] == limits[name].upper_rad
        assert model.effortLimit[joint.idx_v] == limits[name].effort_nm
        assert model.velocityLimit[joint.idx_v] == limits[name].velocity_rad_s


def test_foot_collision_radius_is_the_urdf_sphere():
    geometry = pin.buildGeomFromUrdf(
        pinocchio_model(), str(urdf.a1_urdf_path()), pin.COLLISION
    )
    radii = {
        g.geometry.radius for g in geometry.geometryObjects if g.name.split("_")[1] == "foot"
    }
    assert radii == {urdf.foot_collision_radius_m()}


def test_urdf_comes_from_the_installed_example_robot_data():
    path = urdf.a1_urdf_path()
    assert path.is_file()
    assert path.parts[-3:] == ("a1_description", "urdf", "a1.urdf")
    dist = importlib.metadata.distribution("example-robot-data")
    shipped = {pathlib.Path(dist.locate_file(f)).resolve() for f in dist.files or []}
    assert path.resolve() in shipped
    # and the repository holds no copy of it
    skip = {".venv", "build", "install", "log", ".git"}
    copies = [
        p
        for p in REPO_ROOT.rglob("*.urdf")
        if not skip.intersection(p.relative_to(REPO_ROOT).parts)
    ]
    assert copies == []


def test_missing_urdf_raises_naming_the_fix(monkeypatch):
    def no_distribution(name):
        raise importlib.metadata.PackageNotFoundError(name)

    try:
        with monkeypatch.context() as patch:
            patch.setattr(urdf.importlib.metadata, "distribution", no_distribution)
            patch.setenv("AMENT_PREFIX_PATH", "/nonexistent")
            urdf.a1_urdf_path.cache_clear()
            with pytest.raises(urdf.UrdfNotFoundError, match="install example-robot-data"):
                urdf.a1_urdf_path()
    finally:
        urdf.a1_urdf_path.cache_clear()
    assert urdf.a1_urdf_path().is_file()


def test_trunk_mass_is_what_makes_12_kg():
    legs = total_mass_kg(URDF_VARIANT) - trunk_body_inertial(URDF_VARIANT).mass_kg
    assert trunk_body_inertial(NOMINAL_VARIANT).mass_kg == pytest.approx(
        PAPER_TOTAL_MASS_KG - legs, abs=1e-12
    )
    assert robot_description.TRUNK_FRAME in [f.name for f in pinocchio_model().frames]


URDF_JOINT = """<robot name="r">
  <link name="a"/><link name="b"/>
  <joint name="knee" type="revolute">
    <parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
    <limit {limit}/>
  </joint>
</robot>
"""
FULL_LIMIT = {"lower": "-1.5", "upper": "0.5", "effort": "33.5", "velocity": "21"}


def write_urdf(tmp_path, **limit):
    path = tmp_path / "robot.urdf"
    attributes = " ".join(f'{k}="{v}"' for k, v in limit.items())
    path.write_text(URDF_JOINT.format(limit=attributes))
    return path


def test_joint_limits_read_every_attribute(tmp_path):
    limits = urdf.joint_limits_from_urdf(write_urdf(tmp_path, **FULL_LIMIT))
    assert limits == {"knee": urdf.JointLimit(-1.5, 0.5, 33.5, 21.0)}


@pytest.mark.parametrize("attribute", ["lower", "upper", "effort", "velocity"])
def test_a_missing_limit_attribute_names_the_joint_and_the_attribute(tmp_path, attribute):
    limit = {k: v for k, v in FULL_LIMIT.items() if k != attribute}
    path = write_urdf(tmp_path, **limit)
    with pytest.raises(ValueError, match=rf"joint knee: <limit> has no '{attribute}' attribute"):
        urdf.joint_limits_from_urdf(path)


def test_a_non_numeric_limit_names_the_joint_and_the_attribute(tmp_path):
    path = write_urdf(tmp_path, **{**FULL_LIMIT, "effort": "strong"})
    with pytest.raises(ValueError, match=r"joint knee: <limit> 'effort' is not a number"):
        urdf.joint_limits_from_urdf(path)


def test_trunk_body_inertial_arrays_are_read_only():
    for variant in (NOMINAL_VARIANT, URDF_VARIANT):
        trunk = trunk_body_inertial(variant)
        for array in (trunk.com_m, trunk.inertia_kg_m2):
            assert not array.flags.writeable
            with pytest.raises(ValueError, match="read-only"):
                array[0] = 1.0
