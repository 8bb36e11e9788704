"""The planar model against Pinocchio's full 3D model with left = right and hips at 0.

The 3D state is built here independently of the module: free-flyer position (x, 0, z), the
rotation about world +y by ``pitch``, both legs of a pair at the pair's angles. Pinocchio's base
velocity is in the trunk (LOCAL) frame, so planar velocities map to 3D ones through a
configuration-dependent matrix, ``v3 = T(q) vp``; then the planar dynamics must be the projection
``M_p = T^T M3 T`` and ``h_p = T^T (M3 Tdot vp + h3)``.
"""

import dataclasses
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from a1_robot.planar_model import (
    LEGS,
    PIN_SIDES,
    PlanarModel,
    PlanarModelError,
    pinocchio_state,
    planar_params,
)
from a1_robot.robot_description import NOMINAL_VARIANT, URDF_VARIANT, pinocchio_model
from a1_robot.urdf import a1_urdf_path

VARIANTS = [NOMINAL_VARIANT, URDF_VARIANT]
NUM_CONFIGS = 25
TOL = 1e-8


@pytest.fixture(scope="module", params=VARIANTS, ids=lambda v: v.name)
def setup(request):
    variant = request.param
    return variant, PlanarModel(planar_params(variant)), pinocchio_model(variant)


def random_states(seed: int, n: int = NUM_CONFIGS):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.concatenate(
            (
                rng.uniform(-1.0, 1.0, 1),
                rng.uniform(0.0, 1.0, 1),
                rng.uniform(-np.pi, np.pi, 1),
                rng.uniform(-np.pi, np.pi, 4),
            )
        )
        v = rng.normal(0.0, 2.0, 7)
        yield q, v


class Lifted:
    """3D state, velocity map T (18 x 7) and Tdot vp of a planar state (hips 0, left = right)."""

    def __init__(self, model: pin.Model, q: np.ndarray, v: np.ndarray) -> None:
        pitch = q[2]
        c, s = np.cos(pitch), np.sin(pitch)
        rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about +y
        self.q3 = pin.neutral(model)
        self.q3[0:3] = (q[0], 0.0, q[1])
        self.q3[3:7] = pin.Quaternion(rotation).coeffs()
        T = np.zeros((model.nv, 7))
        # base linear velocity in the trunk frame: R^T [xdot, 0, zdot]
        T[0:3, 0] = rotation.T @ np.array([1.0, 0.0, 0.0])
        T[0:3, 1] = rotation.T @ np.array([0.0, 0.0, 1.0])
        T[4, 2] = 1.0  # angular velocity about trunk y = world y
        for i, leg in enumerate(LEGS):
            for side in PIN_SIDES[leg]:
                for k, part in enumerate(("thigh", "calf")):
                    joint = model.joints[model.getJointId(f"{side}_{part}_joint")]
                    self.q3[joint.idx_q] = q[3 + 2 * i + k]
                    T[joint.idx_v, 3 + 2 * i + k] = 1.0
        self.T = T
        self.v3 = T @ v
        d_rotation_t = np.array([[-s, 0.0, -c], [0.0, 0.0, 0.0], [c, 0.0, -s]])  # d(R^T)/dpitch
        self.tdot_v = np.zeros(model.nv)
        self.tdot_v[0:3] = v[2] * d_rotation_t @ np.array([v[0], 0.0, v[1]])


def mass_matrix_3d(model, data, q3):
    upper = pin.crba(model, data, q3)
    return np.triu(upper) + np.triu(upper, 1).T


# ---------------------------------------------------------------------------- dynamics


def test_mass_matrix_matches_pinocchio(setup):
    _, planar, model = setup
    data = model.createData()
    for q, v in random_states(1):
        lifted = Lifted(model, q, v)
        expected = lifted.T.T @ mass_matrix_3d(model, data, lifted.q3) @ lifted.T
        np.testing.assert_allclose(planar.mass_matrix(q), expected, rtol=0, atol=TOL)


def test_nonlinear_effects_and_gravity_match_pinocchio(setup):
    _, planar, model = setup
    data = model.createData()
    for q, v in random_states(2):
        lifted = Lifted(model, q, v)
        m3 = mass_matrix_3d(model, data, lifted.q3)
        h3 = pin.nonLinearEffects(model, data, lifted.q3, lifted.v3)
        expected = lifted.T.T @ (m3 @ lifted.tdot_v + h3)
        np.testing.assert_allclose(planar.nonlinear_effects(q, v), expected, rtol=0, atol=TOL)
        g3 = pin.computeGeneralizedGravity(model, data, lifted.q3)
        np.testing.assert_allclose(planar.gravity(q), lifted.T.T @ g3, rtol=0, atol=TOL)


def test_coriolis_matches_pinocchio_and_is_h_minus_g(setup):
    _, planar, model = setup
    data = model.createData()
    for q, v in random_states(3):
        lifted = Lifted(model, q, v)
        m3 = mass_matrix_3d(model, data, lifted.q3)
        h3 = pin.nonLinearEffects(model, data, lifted.q3, lifted.v3)
        g3 = pin.computeGeneralizedGravity(model, data, lifted.q3)
        expected = lifted.T.T @ (m3 @ lifted.tdot_v + h3 - g3)
        coriolis = planar.coriolis(q, v)
        np.testing.assert_allclose(coriolis, expected, rtol=0, atol=TOL)
        np.testing.assert_allclose(
            coriolis, planar.nonlinear_effects(q, v) - planar.gravity(q), rtol=0, atol=1e-12
        )
        np.testing.assert_allclose(planar.coriolis(q, 2.0 * v), 4.0 * coriolis, atol=1e-9)
        np.testing.assert_array_equal(planar.coriolis(q, np.zeros(7)), np.zeros(7))


def test_total_mass_matches_pinocchio(setup):
    _, planar, model = setup
    assert planar.total_mass_kg == pytest.approx(pin.computeTotalMass(model), abs=1e-12)


# ---------------------------------------------------------------------------- kinematics


def test_feet_match_pinocchio(setup):
    _, planar, model = setup
    data = model.createData()
    for q, v in random_states(3):
        lifted = Lifted(model, q, v)
        pin.forwardKinematics(model, data, lifted.q3, lifted.v3, lifted.tdot_v)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, lifted.q3)
        positions = planar.foot_positions(q)
        jacobians = planar.foot_jacobians(q)
        velocities = planar.foot_velocities(q, v)
        jdot_v = planar.foot_jacobian_dot_v(q, v)
        for i, leg in enumerate(LEGS):
            for side in PIN_SIDES[leg]:
                fid = model.getFrameId(f"{side}_foot")
                world = pin.LOCAL_WORLD_ALIGNED
                j3 = pin.getFrameJacobian(model, data, fid, world)
                np.testing.assert_allclose(
                    positions[i], data.oMf[fid].translation[[0, 2]], rtol=0, atol=TOL
                )
                np.testing.assert_allclose(jacobians[i], j3[[0, 2]] @ lifted.T, rtol=0, atol=TOL)
                np.testing.assert_allclose(
                    velocities[i],
                    pin.getFrameVelocity(model, data, fid, world).linear[[0, 2]],
                    rtol=0,
                    atol=TOL,
                )
                # with planar a = 0 the 3D acceleration is Tdot vp and the foot's classical
                # acceleration is exactly Jdot v
                np.testing.assert_allclose(
                    jdot_v[i],
                    pin.getFrameClassicalAcceleration(model, data, fid, world).linear[[0, 2]],
                    rtol=0,
                    atol=TOL,
                )


def test_hips_and_knees_match_pinocchio(setup):
    _, planar, model = setup
    data = model.createData()
    for q, v in random_states(4):
        lifted = Lifted(model, q, v)
        pin.forwardKinematics(model, data, lifted.q3)
        hips, knees = planar.hip_positions(q), planar.knee_positions(q)
        for i, leg in enumerate(LEGS):
            for side in PIN_SIDES[leg]:
                thigh = data.oMi[model.getJointId(f"{side}_thigh_joint")].translation
                calf = data.oMi[model.getJointId(f"{side}_calf_joint")].translation
                np.testing.assert_allclose(hips[i], thigh[[0, 2]], rtol=0, atol=TOL)
                np.testing.assert_allclose(knees[i], calf[[0, 2]], rtol=0, atol=TOL)


def test_com_and_centroidal_momentum_match_pinocchio(setup):
    _, planar, model = setup
    data = model.createData()
    for q, v in random_states(5):
        lifted = Lifted(model, q, v)
        pin.centerOfMass(model, data, lifted.q3, lifted.v3)
        np.testing.assert_allclose(planar.com_position(q), data.com[0][[0, 2]], rtol=0, atol=TOL)
        np.testing.assert_allclose(
            planar.com_velocity(q, v), data.vcom[0][[0, 2]], rtol=0, atol=TOL
        )
        momentum = pin.computeCentroidalMomentum(model, data, lifted.q3, lifted.v3)
        assert planar.centroidal_angular_momentum(q, v) == pytest.approx(
            momentum.angular[1], abs=TOL
        )
        np.testing.assert_allclose(
            planar.com_jacobian(q) @ v, planar.com_velocity(q, v), rtol=0, atol=1e-12
        )


def test_trunk_corners_are_the_urdf_collision_box(setup):
    _, planar, model = setup
    collision = ET.parse(a1_urdf_path()).getroot().find("link[@name='trunk']/collision")
    size = np.array([float(s) for s in collision.find("geometry/box").get("size").split()])
    origin = np.array([float(s) for s in collision.find("origin").get("xyz").split()])
    data = model.createData()
    for q, v in random_states(6, n=5):
        lifted = Lifted(model, q, v)
        pin.forwardKinematics(model, data, lifted.q3)
        expected = [
            data.oMi[1].act(origin + size / 2 * np.array([sx, 0.0, sz]))[[0, 2]]
            for sx, sz in ((1, 1), (1, -1), (-1, -1), (-1, 1))
        ]
        np.testing.assert_allclose(planar.trunk_corners(q), expected, rtol=0, atol=TOL)


def test_pinocchio_state_is_the_independent_lift(setup):
    _, _, model = setup
    for q, v in random_states(7, n=5):
        lifted = Lifted(model, q, v)
        q3, v3 = pinocchio_state(q, v, model)
        np.testing.assert_allclose(pin.difference(model, lifted.q3, q3), 0.0, atol=1e-12)
        np.testing.assert_allclose(v3, lifted.v3, rtol=0, atol=1e-12)


def test_positive_pitch_lowers_the_nose():
    planar = PlanarModel()
    level = np.array([0.0, 0.3, 0.0, 0.7, -1.4, 0.7, -1.4])
    pitched = level.copy()
    pitched[2] = 0.2
    front, rear = LEGS.index("front"), LEGS.index("rear")
    hips_level, hips_pitched = planar.hip_positions(level), planar.hip_positions(pitched)
    assert hips_pitched[front, 1] < hips_level[front, 1] - 0.03
    assert hips_pitched[rear, 1] > hips_level[rear, 1] + 0.03
    corners = planar.trunk_corners(pitched)
    assert corners[0, 1] < corners[3, 1]  # front-top corner below rear-top corner
    # and it is Pinocchio's rotation about world +y: the trunk x axis points down
    model = pinocchio_model()
    data = model.createData()
    q3, _ = pinocchio_state(pitched, None, model)
    pin.forwardKinematics(model, data, q3)
    assert data.oMi[1].rotation[2, 0] == pytest.approx(-np.sin(0.2), abs=1e-12)


# ---------------------------------------------------------------------------- structure


def test_mass_matrix_is_symmetric_positive_definite():
    planar = PlanarModel()
    for q, _ in random_states(8):
        mass = planar.mass_matrix(q)
        np.testing.assert_array_equal(mass, mass.T)
        assert np.linalg.eigvalsh(mass).min() > 1e-4


def test_mass_matrix_is_the_kinetic_energy_hessian():
    planar = PlanarModel()
    for q, v in random_states(9, n=5):
        assert planar.kinetic_energy(q, v) == pytest.approx(
            0.5 * v @ planar.mass_matrix(q) @ v, rel=1e-12
        )


def _rk4(planar, q, v, tau, contact, dt, steps):
    def derivative(state):
        a, _ = planar.forward_dynamics_with_contacts(state[:7], state[7:], tau, contact)
        return np.concatenate((state[7:], a))

    state = np.concatenate((q, v))
    for _ in range(steps):
        k1 = derivative(state)
        k2 = derivative(state + dt / 2 * k1)
        k3 = derivative(state + dt / 2 * k2)
        k4 = derivative(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state[:7], state[7:]


def _energy(planar, q, v):
    return planar.kinetic_energy(q, v) + planar.potential_energy(q)


def test_free_fall_conserves_energy_and_momentum():
    planar = PlanarModel()
    q0 = np.array([0.0, 0.5, 0.1, 0.5, -1.2, 0.9, -1.6])
    v0 = np.array([1.0, 0.5, 2.0, 6.0, -5.0, -4.0, 7.0])
    q1, v1 = _rk4(planar, q0, v0, np.zeros(4), (False, False), dt=2e-4, steps=1500)
    kinetic = planar.kinetic_energy(q0, v0)
    assert kinetic > 1.0
    assert abs(_energy(planar, q1, v1) - _energy(planar, q0, v0)) < 1e-6 * kinetic
    assert planar.centroidal_angular_momentum(q1, v1) == pytest.approx(
        planar.centroidal_angular_momentum(q0, v0), abs=1e-8
    )
    # ballistic CoM: constant horizontal speed, vertical speed changed by -g t
    com_v0, com_v1 = planar.com_velocity(q0, v0), planar.com_velocity(q1, v1)
    assert com_v1[0] == pytest.approx(com_v0[0], abs=1e-8)
    assert com_v1[1] == pytest.approx(com_v0[1] - planar.params.gravity_m_s2 * 0.3, abs=1e-8)


def test_front_contact_holds_the_feet_and_conserves_energy():
    planar = PlanarModel()
    q0 = np.array([0.0, 0.3, -0.2, 0.7, -1.5, 1.0, -1.8])
    jac = planar.foot_jacobians(q0)[LEGS.index("front")]
    null_space = np.eye(7) - np.linalg.pinv(jac) @ jac
    v0 = null_space @ np.array([0.4, -0.3, 1.5, 2.0, -1.0, 3.0, 2.0])
    foot0 = planar.foot_positions(q0)[0]
    q1, v1 = _rk4(planar, q0, v0, np.zeros(4), (True, False), dt=2e-4, steps=1000)
    np.testing.assert_allclose(planar.foot_positions(q1)[0], foot0, rtol=0, atol=1e-7)
    kinetic = planar.kinetic_energy(q0, v0)
    assert kinetic > 0.1
    assert abs(_energy(planar, q1, v1) - _energy(planar, q0, v0)) < 1e-6 * kinetic


def test_contact_dynamics_solves_equation_one():
    planar = PlanarModel()
    rng = np.random.default_rng(10)
    for q, v in random_states(10, n=10):
        q[3:] = (0.7, -1.4, 0.9, -1.6)  # a regular stance, legs not straight
        tau = rng.uniform(-20.0, 20.0, 4)
        for contact in ((False, False), (True, False), (False, True), (True, True)):
            a, f = planar.forward_dynamics_with_contacts(q, v, tau, contact)
            np.testing.assert_allclose(
                planar.dynamics_residual(q, v, a, tau, f), 0.0, rtol=0, atol=1e-9
            )
            foot_acc = np.einsum("lij,j->li", planar.foot_jacobians(q), a)
            foot_acc += planar.foot_jacobian_dot_v(q, v)
            for i, in_contact in enumerate(contact):
                if in_contact:
                    np.testing.assert_allclose(foot_acc[i], 0.0, atol=1e-9)
                else:
                    np.testing.assert_array_equal(f[i], 0.0)
        a_free, _ = planar.forward_dynamics_with_contacts(q, v, tau, (False, False))
        expected = np.linalg.solve(
            planar.mass_matrix(q), planar.actuation_matrix() @ tau - planar.nonlinear_effects(q, v)
        )
        np.testing.assert_allclose(a_free, expected, rtol=1e-10, atol=1e-10)


def test_standing_still_needs_the_weight_on_the_feet():
    planar = PlanarModel()
    q = np.array([0.0, 0.3, 0.0, 0.7, -1.4, 0.7, -1.4])
    # pick the leg torques that the feet's forces demand, and check the robot then stays put
    g = planar.gravity(q)
    jac = planar.foot_jacobians(q).reshape(4, 7)
    # static balance: g = S tau + J^T f; the base rows fix f up to the internal force
    f_static, *_ = np.linalg.lstsq(jac[:, :3].T, g[:3], rcond=None)
    assert f_static[1] + f_static[3] == pytest.approx(
        planar.total_mass_kg * planar.params.gravity_m_s2, rel=1e-12
    )
    tau = np.linalg.solve(planar.actuation_matrix()[3:], g[3:] - jac[:, 3:].T @ f_static)
    a, f = planar.forward_dynamics_with_contacts(q, np.zeros(7), tau, (True, True))
    np.testing.assert_allclose(a, 0.0, atol=1e-9)
    np.testing.assert_allclose(f.reshape(4), f_static, rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------- actuation


def test_actuation_matrix_is_both_motors_of_a_pair(setup):
    _, planar, model = setup
    actuation = planar.actuation_matrix()
    rng = np.random.default_rng(11)
    for q, v in random_states(11, n=5):
        tau = rng.uniform(-30.0, 30.0, 4)
        lifted = Lifted(model, q, v)
        tau3 = np.zeros(model.nv)
        for i, leg in enumerate(LEGS):
            for side in PIN_SIDES[leg]:
                for k, part in enumerate(("thigh", "calf")):
                    tau3[model.joints[model.getJointId(f"{side}_{part}_joint")].idx_v] = tau[
                        2 * i + k
                    ]
        np.testing.assert_allclose(actuation @ tau, lifted.T.T @ tau3, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(actuation[:3], 0.0)


def test_torques_from_force_balance_the_force_on_each_3d_leg(setup):
    _, planar, model = setup
    data = model.createData()
    rng = np.random.default_rng(12)
    for q, v in random_states(12, n=10):
        lifted = Lifted(model, q, v)
        pin.computeJointJacobians(model, data, lifted.q3)
        pin.updateFramePlacements(model, data)
        forces = rng.uniform(-100.0, 100.0, (2, 2))
        both = planar.joint_torques_from_forces(q, forces)
        for i, leg in enumerate(LEGS):
            tau = planar.leg_joint_torques_from_force(q, leg, forces[i])
            np.testing.assert_allclose(both[2 * i : 2 * i + 2], tau, rtol=0, atol=1e-12)
            for side in PIN_SIDES[leg]:
                # each 3D foot carries half the pair's force; its own two motors hold it
                fid = model.getFrameId(f"{side}_foot")
                j3 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
                force_3d = np.array([forces[i, 0], 0.0, forces[i, 1]]) / 2
                generalized = j3.T @ force_3d
                for k, part in enumerate(("thigh", "calf")):
                    iv = model.joints[model.getJointId(f"{side}_{part}_joint")].idx_v
                    assert tau[k] + generalized[iv] == pytest.approx(0.0, abs=1e-10)


def test_pushing_down_on_the_ground_extends_the_knee():
    # the ground pushes the foot up (f_z > 0): holding it needs a calf torque against the
    # knee flexing further, i.e. towards larger (less negative) calf angles in the URDF sense
    planar = PlanarModel()
    q = np.array([0.0, 0.3, 0.0, 0.7, -1.4, 0.7, -1.4])
    tau = planar.leg_joint_torques_from_force(q, "front", np.array([0.0, 50.0]))
    assert tau[1] > 0.0


# ---------------------------------------------------------------------------- symbolic


def _numeric_outputs(planar, name, q, v, a, tau, f):
    """The numeric method's result flattened the way the CasADi function documents."""
    if name == "dynamics_terms":
        mass, h = planar.mass_matrix(q), planar.nonlinear_effects(q, v)
        return [mass, h, planar.foot_jacobians(q).reshape(4, 7), planar.foot_jacobian_dot_v(q, v)]
    if name == "actuation_matrix":
        return [planar.actuation_matrix()]
    if name == "leg_joint_torques_from_force":
        return [planar.joint_torques_from_forces(q, f.reshape(2, 2))]
    if name == "dynamics_residual":
        return [planar.dynamics_residual(q, v, a, tau, f.reshape(2, 2))]
    method = getattr(planar, name)
    inputs = {"q": q, "v": v}
    fn = planar.casadi_functions()[name]
    return [np.asarray(method(*(inputs[n] for n in fn.name_in())))]


def test_symbolic_and_numeric_agree():
    planar = PlanarModel()
    functions = planar.casadi_functions()
    expected_names = {
        "mass_matrix", "nonlinear_effects", "coriolis", "gravity", "foot_positions",
        "foot_jacobians",
        "foot_jacobian_dot_v", "foot_velocities", "knee_positions", "hip_positions",
        "trunk_corners", "com_position", "com_velocity", "centroidal_angular_momentum",
        "actuation_matrix", "leg_joint_torques_from_force",
    }  # fmt: skip
    assert expected_names <= set(functions)
    rng = np.random.default_rng(13)
    for q, v in random_states(13, n=5):
        a, tau, f = rng.normal(size=7), rng.normal(size=4), rng.normal(size=4)
        values = {"q": q, "v": v, "a": a, "tau": tau, "f": f}
        for name, fn in functions.items():
            symbolic = fn.call([values[n] for n in fn.name_in()])
            numeric = _numeric_outputs(planar, name, q, v, a, tau, f)
            assert len(symbolic) == len(numeric), name
            for s, n in zip(symbolic, numeric, strict=True):
                np.testing.assert_allclose(
                    s.full().reshape(-1), n.reshape(-1), rtol=0, atol=1e-12, err_msg=name
                )


def test_casadi_functions_accept_mx_for_the_optimizer():
    planar = PlanarModel()
    fns = planar.casadi_functions()
    q = ca.MX.sym("q", 7)
    v = ca.MX.sym("v", 7)
    expr = fns["foot_positions"](q)[2:4] + fns["nonlinear_effects"](q, v)[0:2]
    graph = ca.Function("graph", [q, v], [expr])
    qn, vn = next(random_states(14, n=1))
    expected = planar.foot_positions(qn)[1] + planar.nonlinear_effects(qn, vn)[0:2]
    np.testing.assert_allclose(graph(qn, vn).full()[:, 0], expected, rtol=0, atol=1e-12)


def test_functions_are_built_once_per_parameter_set():
    assert PlanarModel().casadi_functions()["mass_matrix"] is PlanarModel(
        planar_params()
    ).casadi_functions()["mass_matrix"]


# ---------------------------------------------------------------------------- parameters


def test_params_digest_is_stable_and_tracks_values():
    nominal = planar_params(NOMINAL_VARIANT)
    rebuilt = dataclasses.replace(nominal)
    assert rebuilt.digest() == nominal.digest()
    assert len(nominal.digest()) == 16
    assert planar_params(URDF_VARIANT).digest() != nominal.digest()
    heavier = dataclasses.replace(
        nominal, trunk=dataclasses.replace(nominal.trunk, mass_kg=nominal.trunk.mass_kg + 1e-6)
    )
    assert heavier.digest() != nominal.digest()


def test_params_describe_the_symmetric_pairs():
    params = planar_params()
    model = pinocchio_model()
    assert params.motors_per_pair == 2
    assert params.front.hip_in_trunk_m[0] > 0.0 > params.rear.hip_in_trunk_m[0]
    thigh_mass = sum(
        model.inertias[model.getJointId(f"{side}_thigh_joint")].mass for side in PIN_SIDES["front"]
    )
    assert params.front.thigh.mass_kg == pytest.approx(thigh_mass, abs=1e-12)
    assert params.trunk_box_size_m[0] > params.trunk_box_size_m[1] > 0.0
    for name, lower, upper in zip(
        ("thigh", "calf", "thigh", "calf"), params.joint_lower_rad, params.joint_upper_rad,
        strict=True,
    ):
        joint = model.joints[model.getJointId(f"FL_{name}_joint")]
        assert lower == model.lowerPositionLimit[joint.idx_q]
        assert upper == model.upperPositionLimit[joint.idx_q]


# ---------------------------------------------------------------------------- bad input


def test_bad_input_raises_a_typed_error_naming_the_problem():
    planar = PlanarModel()
    q = np.zeros(7)
    with pytest.raises(PlanarModelError, match=r"q must have shape \(7,\)"):
        planar.mass_matrix(np.zeros(6))
    with pytest.raises(PlanarModelError, match=r"v must have shape"):
        planar.nonlinear_effects(q, np.zeros((7, 1)))
    with pytest.raises(PlanarModelError, match="unknown leg 'middle'"):
        planar.leg_joint_torques_from_force(q, "middle", np.zeros(2))
    with pytest.raises(PlanarModelError, match="f_world must have shape"):
        planar.leg_joint_torques_from_force(q, "front", np.zeros(3))
    with pytest.raises(PlanarModelError, match="contact must be one flag per leg"):
        planar.forward_dynamics_with_contacts(q, q, np.zeros(4), (True,))
    with pytest.raises(PlanarModelError, match="tau must have shape"):
        planar.forward_dynamics_with_contacts(q, q, np.zeros(12), (True, True))
    assert issubclass(PlanarModelError, ValueError)


def test_planar_model_imports_no_rclpy():
    code = "import sys, a1_robot.planar_model; sys.exit('rclpy' in sys.modules)"
    result = subprocess.run(
        [sys.executable, "-c", code], check=False, cwd=pathlib.Path(__file__).parent
    )
    assert result.returncode == 0


# ---------------------------------------------------------------------------- model and data


def test_a_callers_data_evaluates_in_place_what_the_numeric_methods_return():
    planar = PlanarModel()
    data = planar.create_data()
    motion = data.bind("foot_motion")
    assert data.bind("foot_motion") is motion  # bound once, kept
    q, v = next(random_states(21, n=1))
    motion.input_values[:] = np.concatenate((q, v))
    assert motion.evaluate()
    np.testing.assert_array_equal(motion.outputs[0][:, 0], planar.foot_positions(q).ravel())
    np.testing.assert_array_equal(motion.outputs[1][:, 0], planar.foot_velocities(q, v).ravel())
    np.testing.assert_array_equal(motion.output_values[4:], motion.outputs[1][:, 0])
    state = data.bind("feet_state")
    positions, velocities, jacobians = state(q, v)
    np.testing.assert_array_equal(positions[:, 0], planar.foot_positions(q).ravel())
    np.testing.assert_array_equal(velocities[:, 0], planar.foot_velocities(q, v).ravel())
    np.testing.assert_array_equal(jacobians, planar.foot_jacobians(q).reshape(4, 7))


def test_two_datas_of_one_model_do_not_share_buffers():
    planar = PlanarModel()
    first, second = planar.create_data().bind("mass_matrix"), planar.create_data().bind(
        "mass_matrix")
    (q_a, _), (q_b, _) = random_states(22, n=2)
    first.input_values[:] = q_a
    second.input_values[:] = q_b
    assert first.evaluate() and second.evaluate()
    np.testing.assert_array_equal(first.outputs[0], planar.mass_matrix(q_a))
    np.testing.assert_array_equal(second.outputs[0], planar.mass_matrix(q_b))
    assert planar.function("mass_matrix") is planar.casadi_functions()["mass_matrix"]


def test_an_unknown_function_name_lists_the_known_ones():
    with pytest.raises(PlanarModelError, match=r"no function 'foot_speed'.*foot_motion"):
        PlanarModel().create_data().bind("foot_speed")
