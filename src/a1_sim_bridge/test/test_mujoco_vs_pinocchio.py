"""MuJoCo's robot is Pinocchio's robot: the joint-space mass matrices agree (nominal and payload).

Conventions mapped here: MuJoCo's free joint has ``qpos = [x y z, qw qx qy qz]`` and ``qvel =
[linear velocity of the body origin in the world frame, angular velocity in the body frame]``;
Pinocchio's free-flyer has ``q = [x y z, qx qy qz qw]`` and ``v = [linear, angular]``, both in
the body frame. With ``v_mj = T v_pin`` (``T = diag(R, I, joint permutation)``) the kinetic
energy is the same, so ``M_pin = T^T M_mj T``. Hinge joints are matched by name.
"""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from a1_robot.course import load_course, resolve_course_path
from a1_robot.robot_description import NOMINAL_VARIANT, pinocchio_joint_names, pinocchio_model
from a1_sim_bridge.mujoco_model import build_sim_model

NUM_CONFIGS = 20
TOL = 1e-9


def pinocchio_with_payload(sim, offset_m=(0.0, 0.0, 0.0)):
    """The nominal Pinocchio model plus the payload box where the MuJoCo builder put its geom
    (moved by ``offset_m``)."""
    model = pinocchio_model(NOMINAL_VARIANT).copy()
    if sim.payload_geom_id < 0:
        return model
    geom = sim.payload_geom_id
    mj = sim.model
    assert mj.geom_bodyid[geom] == sim.trunk_body_id  # fused into the trunk body
    np.testing.assert_allclose(mj.geom_quat[geom], [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    size = 2.0 * mj.geom_size[geom]
    box = pin.Inertia.FromBox(sim.course.payload_kg, *size)
    placement = pin.SE3(np.eye(3), mj.geom_pos[geom] + np.asarray(offset_m))  # trunk body frame
    model.inertias[1] = model.inertias[1] + placement.act(box)
    return model


def random_configurations(model, rng):
    for _ in range(NUM_CONFIGS):
        q = pin.neutral(model)
        q[0:3] = rng.uniform(-1.0, 1.0, 3)
        quaternion = rng.normal(size=4)
        q[3:7] = quaternion / np.linalg.norm(quaternion)  # x y z w, uniform on the sphere
        q[7:] = rng.uniform(model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
        yield q


def mujoco_state(sim, model, q):
    """MuJoCo qpos of a Pinocchio configuration, and T with v_mj = T v_pin."""
    mj = sim.model
    qpos = np.zeros(mj.nq)
    root_q, root_v = sim.root_qpos_adr, sim.root_dof_adr
    qpos[root_q : root_q + 3] = q[0:3]
    x, y, z, w = q[3:7]
    qpos[root_q + 3 : root_q + 7] = (w, x, y, z)
    T = np.zeros((mj.nv, model.nv))
    rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    T[root_v : root_v + 3, 0:3] = rotation  # body-frame linear -> world-frame linear
    T[root_v + 3 : root_v + 6, 3:6] = np.eye(3)  # angular: body frame in both
    for name in pinocchio_joint_names(model):
        pin_joint = model.joints[model.getJointId(name)]
        mj_joint = mj.joint(name).id
        qpos[mj.jnt_qposadr[mj_joint]] = q[pin_joint.idx_q]
        T[mj.jnt_dofadr[mj_joint], pin_joint.idx_v] = 1.0
    return qpos, T


@pytest.mark.parametrize("course_name", ["case1", "case3"], ids=["nominal", "payload"])
def test_mujoco_mass_matrix_equals_pinocchios_crba(course_name):
    sim = build_sim_model(load_course(resolve_course_path(course_name)))
    model = pinocchio_with_payload(sim)
    total_mass = sum(inertia.mass for inertia in model.inertias)
    assert total_mass == pytest.approx(sim.model.body_mass.sum(), abs=1e-12)
    pin_data = model.createData()
    mj_data = mujoco.MjData(sim.model)
    mass_mj = np.zeros((sim.model.nv, sim.model.nv))
    rng = np.random.default_rng(42)
    for q in random_configurations(model, rng):
        qpos, T = mujoco_state(sim, model, q)
        mj_data.qpos[:] = qpos
        mujoco.mj_forward(sim.model, mj_data)
        mujoco.mj_fullM(sim.model, mj_data, mass_mj)
        upper = pin.crba(model, pin_data, q)
        mass_pin = np.triu(upper) + np.triu(upper, 1).T
        np.testing.assert_allclose(T.T @ mass_mj @ T, mass_pin, rtol=0.0, atol=TOL)


def test_the_comparison_sees_a_payload_one_centimetre_off():
    sim = build_sim_model(load_course(resolve_course_path("case3")))
    data = mujoco.MjData(sim.model)
    mass_mj = np.zeros((sim.model.nv, sim.model.nv))
    for offset in ((0.01, 0.0, 0.0), (0.0, 0.0, 0.01)):
        model = pinocchio_with_payload(sim, offset)
        q = next(random_configurations(model, np.random.default_rng(7)))
        qpos, T = mujoco_state(sim, model, q)
        data.qpos[:] = qpos
        mujoco.mj_forward(sim.model, data)
        mujoco.mj_fullM(sim.model, data, mass_mj)
        upper = pin.crba(model, model.createData(), q)
        difference = T.T @ mass_mj @ T - (np.triu(upper) + np.triu(upper, 1).T)
        assert np.abs(difference).max() > 1e-3  # 2 kg x 1 cm in the base coupling terms
