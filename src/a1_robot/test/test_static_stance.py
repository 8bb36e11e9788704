"""The standing feed-forward: static torques and foot forces vs Pinocchio and the planar model."""

import numpy as np
import pinocchio as pin
import pytest

from a1_robot.joint_order import LEGS_SDK, JointOrderMap
from a1_robot.planar_model import LEGS, PlanarModel, planar_params
from a1_robot.robot_config import load_robot_config
from a1_robot.robot_description import (
    NOMINAL_VARIANT,
    URDF_VARIANT,
    pinocchio_joint_names,
    pinocchio_model,
)
from a1_robot.static_stance import static_stance

GRAVITY_M_S2 = 9.81
STANCES = [(0.8, -1.6), (0.6, -1.2), (0.9, -1.5)]
"""(thigh, calf) per leg: the shipped stance, a taller and a lower one (feet not under hips)."""


def stance_angles(thigh, calf):
    return np.array([0.0, thigh, calf] * 4)


def pinocchio_configuration(model, angles_sdk):
    q = pin.neutral(model)
    q[7:] = JointOrderMap(pinocchio_joint_names(model)).from_sdk(angles_sdk)
    return q


@pytest.mark.parametrize(("variant", "mass_kg"), [(NOMINAL_VARIANT, 12.0), (URDF_VARIANT, 13.741)])
def test_the_feet_carry_the_whole_weight(variant, mass_kg):
    stance = static_stance(load_robot_config().stance_joint_angles_sdk(), variant)
    forces = stance.foot_forces_n_sdk_legs
    assert forces.sum() == pytest.approx(mass_kg * GRAVITY_M_S2, rel=1e-4)
    assert np.all(forces > 0.0)
    front, rear = forces[:2], forces[2:]  # FR, FL / RR, RL
    assert abs(front[0] - front[1]) < 0.05 * front.mean()  # left and right nearly equal
    assert abs(rear[0] - rear[1]) < 0.05 * rear.mean()


@pytest.mark.parametrize(("thigh", "calf"), STANCES)
@pytest.mark.parametrize("variant", [NOMINAL_VARIANT, URDF_VARIANT], ids=lambda v: v.name)
def test_inverse_dynamics_with_the_foot_forces_is_the_torques(variant, thigh, calf):
    # Pinocchio's RNEA with the foot forces applied as external forces on the calves: the
    # floating base needs nothing, the joints need exactly the returned torques.
    angles = stance_angles(thigh, calf)
    stance = static_stance(angles, variant)
    model = pinocchio_model(variant)
    data = model.createData()
    q = pinocchio_configuration(model, angles)
    pin.framesForwardKinematics(model, data, q)
    external = pin.StdVec_Force()
    for _ in range(model.njoints):
        external.append(pin.Force.Zero())
    for leg, fz in zip(LEGS_SDK, stance.foot_forces_n_sdk_legs, strict=True):
        frame = model.frames[model.getFrameId(f"{leg}_foot")]
        at_foot = pin.SE3(np.eye(3), data.oMf[model.getFrameId(f"{leg}_foot")].translation)
        world_force = at_foot.act(pin.Force(np.array([0.0, 0.0, fz]), np.zeros(3)))
        external[frame.parentJoint] += data.oMi[frame.parentJoint].actInv(world_force)
    zero = np.zeros(model.nv)
    tau = pin.rnea(model, data, q, zero, zero, external)
    np.testing.assert_allclose(tau[:6], 0.0, atol=1e-9)
    expected = JointOrderMap(pinocchio_joint_names(model)).to_sdk(tau[6:])
    np.testing.assert_allclose(stance.joint_torques_nm_sdk, expected, atol=1e-9)


@pytest.mark.parametrize(("thigh", "calf"), STANCES)
def test_the_sagittal_torques_match_the_planar_model(thigh, calf):
    # the planar model's pair torques (per motor) are the mean of the left and right 3D ones
    stance = static_stance(stance_angles(thigh, calf))
    planar = PlanarModel(planar_params(NOMINAL_VARIANT))
    q = np.array([0.0, 0.4, 0.0, thigh, calf, thigh, calf])
    gravity = planar.gravity(q)
    forces = stance.foot_forces_n_sdk_legs
    pair_fz = {"front": forces[0] + forces[1], "rear": forces[2] + forces[3]}
    # the planar trunk's vertical and pitch equilibrium with those pair forces
    jac = planar.foot_jacobians(q)
    base = sum(jac[i, 1, :3] * pair_fz[leg] for i, leg in enumerate(LEGS))
    np.testing.assert_allclose(base, gravity[:3], atol=1e-6)
    torques = stance.joint_torques_nm_sdk.reshape(4, 3)  # legs FR, FL, RR, RL x hip, thigh, calf
    for i, leg in enumerate(LEGS):
        legs = slice(0, 2) if leg == "front" else slice(2, 4)
        mean_3d = torques[legs, 1:].mean(axis=0)
        massless = planar.leg_joint_torques_from_force(q, leg, np.array([0.0, pair_fz[leg]]))
        leg_weight = gravity[3 + 2 * i : 5 + 2 * i] / planar.params.motors_per_pair
        np.testing.assert_allclose(mean_3d, massless + leg_weight, atol=1e-6)


def test_the_hips_hold_the_feet_outside_the_hip_axes():
    # a foot's vertical load at its lateral offset from the hip axis twists the hip outward:
    # right (FR, RR) and left (FL, RL) hips need opposite torques
    hips = static_stance(load_robot_config().stance_joint_angles_sdk()).joint_torques_nm_sdk[0::3]
    assert np.all(np.abs(hips) > 0.5)
    assert np.sign(hips[0]) == np.sign(hips[2]) == -np.sign(hips[1]) == -np.sign(hips[3])


def test_results_are_read_only():
    stance = static_stance(load_robot_config().stance_joint_angles_sdk())
    assert not stance.joint_torques_nm_sdk.flags.writeable
    assert not stance.foot_forces_n_sdk_legs.flags.writeable


def test_bad_poses_raise_naming_the_problem():
    with pytest.raises(ValueError, match="12 finite numbers"):
        static_stance(np.zeros(11))
    with pytest.raises(ValueError, match="12 finite numbers"):
        static_stance(np.full(12, np.nan))
    with pytest.raises(ValueError, match="CoM is not above the feet"):
        static_stance(stance_angles(1.5, -0.8))  # every foot far behind its hip
