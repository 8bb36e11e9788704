"""The SRB model: signs, discretization, inertia, and its CoM rows against a committed gait."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from a1_robot.planar_model import PlanarModel, PlanarModelError, pinocchio_state
from a1_robot.robot_description import pinocchio_model
from jump_mpc.horizon_reference import HorizonTable
from jump_mpc.srb_model import (
    SrbModelError,
    SrbParams,
    continuous_input_matrix,
    continuous_state_matrix,
    discretize,
    srb_state,
)
from jump_planner.gait_file import load_gait

GAITS = Path(__file__).resolve().parents[3] / "gaits"
R_STANCE = np.array([[0.18, -0.25], [-0.18, -0.25]])  # feet ahead/behind, below the CoM


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def params(model):
    return SrbParams.from_planar_model(model)


def test_mass_is_the_nominal_robot(model, params):
    assert params.mass_kg == pytest.approx(12.0, abs=1e-6)
    assert params.gravity_m_s2 == pytest.approx(9.81)


def test_free_fall_matches_g_t2_over_2(params):
    a_c = continuous_state_matrix()
    b_c = continuous_input_matrix(params, R_STANCE, 0.5)
    x0 = np.array([0.1, 0.3, 0.2, 0.5, 1.0, 0.3, params.gravity_m_s2])
    for t in (0.01, 0.1, 0.4):
        a_d, _ = discretize(a_c, b_c, t)
        x = a_d @ x0
        g = params.gravity_m_s2
        assert x[0] == pytest.approx(0.1 + 0.5 * t, abs=1e-12)
        assert x[1] == pytest.approx(0.3 + 1.0 * t - g * t**2 / 2, abs=1e-12)
        assert x[2] == pytest.approx(0.2 + 0.3 * t, abs=1e-12)
        assert x[4] == pytest.approx(1.0 - g * t, abs=1e-12)


def test_upward_push_ahead_of_the_com_pitches_the_nose_up(params):
    """Pitch is positive nose-down (about +y): a push up at r_x > 0 must lower the pitch rate."""
    b_c = continuous_input_matrix(params, np.array([[0.2, -0.25], [-0.2, -0.25]]), 0.5)
    front_up = np.array([0.0, 100.0, 0.0, 0.0])
    rear_up = np.array([0.0, 0.0, 0.0, 100.0])
    assert (b_c @ front_up)[5] < 0.0  # nose up
    assert (b_c @ rear_up)[5] > 0.0   # rear pushed up: nose down
    # moment_y = r_z f_x - r_x f_z: a forward push below the CoM (r_z < 0) also pitches nose-up
    assert (b_c @ np.array([100.0, 0.0, 0.0, 0.0]))[5] == pytest.approx(-0.25 * 100 / 0.5)
    assert (b_c @ front_up)[5] == pytest.approx(-0.2 * 100 / 0.5)
    assert (b_c @ front_up)[4] == pytest.approx(100.0 / params.mass_kg)


def test_moment_sign_agrees_with_the_planar_model(model):
    """The whole-body model's angular momentum rate about the CoM has the same sign convention."""
    gait = np.load(GAITS / "periodic_D0.70.npz")
    q = gait["q"][100]
    dt = 1e-4
    r = model.foot_positions(q) - model.com_position(q)
    f = np.array([[0.0, 150.0], [0.0, 0.0]])
    tau = np.zeros(4)
    v = np.zeros(7)
    # at rest, with zero torques, gravity and the front force only: dL/dt about the CoM is the
    # force's moment (gravity has none about the CoM); L is linear in v, so dL/dt = L(q, a).
    jac = model.foot_jacobians(q).reshape(4, 7)
    a = np.linalg.solve(model.mass_matrix(q), model.actuation_matrix() @ tau
                        + jac.T @ f.reshape(4) - model.nonlinear_effects(q, v))
    moment = model.centroidal_angular_momentum(q, a * dt) / dt
    assert moment == pytest.approx(r[0, 1] * f[0, 0] - r[0, 0] * f[0, 1], rel=1e-6)
    assert moment < 0.0  # the front foot is ahead of the CoM: pushed up, the nose goes up


def test_zoh_matches_expm_and_fine_integration(params):
    a_c = continuous_state_matrix()
    b_c = continuous_input_matrix(params, R_STANCE, 0.4)
    dt = 1.0 / 30.0
    a_d, b_d = discretize(a_c, b_c, dt)
    n, m = b_c.shape
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n], augmented[:n, n:] = a_c, b_c
    exact = scipy.linalg.expm(augmented * dt)
    np.testing.assert_allclose(a_d, exact[:n, :n], atol=1e-14)
    np.testing.assert_allclose(b_d, exact[:n, n:], atol=1e-14)
    x0 = np.array([0.0, 0.28, -0.1, 1.2, -0.8, 0.5, params.gravity_m_s2])
    f = np.array([-40.0, 180.0, 30.0, 90.0])
    rk = solve_ivp(lambda _t, x: a_c @ x + b_c @ f, (0.0, dt), x0, method="RK45",
                   rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a_d @ x0 + b_d @ f, rk.y[:, -1], atol=1e-10)
    a_0, b_0 = discretize(a_c, b_c, 0.0)
    np.testing.assert_array_equal(a_0, np.eye(n))
    np.testing.assert_array_equal(b_0, np.zeros((n, m)))


def test_discretize_falls_back_to_expm_for_non_nilpotent_matrices():
    a_c = np.array([[0.0, 1.0], [-4.0, -0.5]])
    b_c = np.array([[0.0], [1.0]])
    a_d, b_d = discretize(a_c, b_c, 0.1)
    exact = scipy.linalg.expm(np.block([[a_c, b_c], [np.zeros((1, 3))]]) * 0.1)
    np.testing.assert_allclose(a_d, exact[:2, :2], atol=1e-14)
    np.testing.assert_allclose(b_d, exact[:2, 2:], atol=1e-14)


def test_the_horizons_pitch_inertia_is_the_locked_joint_centroidal_inertia(model):
    """The HorizonTable's per-sample inertia (the angular momentum at PITCH_AXIS_VELOCITY)
    equals Pinocchio's locked-joint centroidal inertia Iyy (ccrba) at the sample's q."""
    pin_model = pinocchio_model()
    data = pin_model.createData()
    reference = load_gait(GAITS / "periodic_D0.70.npz", model).placed(
        0, 0.0, 0.0, distance_m=0.7)
    table = HorizonTable(model, reference)
    values = []
    for i in (0, 120, 250, 400):
        q3, v3 = pinocchio_state(reference.q[i], np.zeros(7), pin_model)
        pin.ccrba(pin_model, data, q3, v3)
        expected = float(data.Ig.inertia[1, 1])
        got = table.inertia_kg_m2[i]
        assert got == pytest.approx(expected, rel=1e-9)
        values.append(got)
    assert max(values) - min(values) > 1e-3  # it does change with the legs' configuration


def test_input_matrix_rejects_bad_input(params):
    with pytest.raises(SrbModelError, match=r"r_world_m must have shape \(2, 2\)"):
        continuous_input_matrix(params, np.zeros(4), 0.5)
    with pytest.raises(SrbModelError, match="finite"):
        continuous_input_matrix(params, np.full((2, 2), np.nan), 0.5)
    with pytest.raises(SrbModelError, match="inertia"):
        continuous_input_matrix(params, R_STANCE, 0.0)
    with pytest.raises(SrbModelError, match="dt_s"):
        discretize(continuous_state_matrix(), np.zeros((7, 4)), -0.1)


def test_srb_state_of_a_planar_state(model):
    gait = np.load(GAITS / "periodic_D0.70.npz")
    q, v = gait["q"][50], gait["dq"][50]
    x = srb_state(model, q, v)
    np.testing.assert_allclose(x[0:2], model.com_position(q))
    np.testing.assert_allclose(x[3:5], model.com_velocity(q, v))
    assert (x[2], x[5], x[6]) == (q[2], v[2], 9.81)
    # the MPC's own evaluation buffers give the very same numbers (its solves use them)
    np.testing.assert_array_equal(srb_state(model, q, v, model.create_data()), x)
    with pytest.raises(PlanarModelError, match="shape"):  # its buffers would take any 14 values
        srb_state(model, np.zeros(8), np.zeros(6), model.create_data())


@pytest.mark.parametrize("distance", ["0.60", "0.70", "0.90"])
def test_com_rows_reproduce_a_committed_gait_over_its_stance(model, params, distance):
    """Driving the SRB with the gait's f_d (1 ms ZOH) reproduces the gait's CoM.

    The gait's knots (every 5 ms) follow semi-implicit Euler, ``p_k+1 = p_k + h v_k+1``, which
    puts the position ahead of the exact ZOH motion by ``h (v_k - v_0) / 2`` (h = 5 ms), a few mm
    over a stance whose CoM velocity changes by ~3 m/s; that offset is predicted and removed, the
    rest must stay below 1.5 mm. Velocities agree within 2 cm/s: the optimizer's CoM velocity
    update uses the CoM Jacobian at the knot's start, an O(h) difference that does not accumulate.
    A wrong mass (or gravity, or force sign) fails this by far more (checked below).
    """
    reference = load_gait(GAITS / f"periodic_D{distance}.npz", model).placed(
        0, 0.0, 0.0, distance_m=float(distance))
    table = HorizonTable(model, reference)
    takeoff = reference.takeoff_index
    knot_step = 0.005
    a_c = continuous_state_matrix()

    def rollout(mass_kg):
        p = SrbParams(mass_kg=mass_kg, gravity_m_s2=params.gravity_m_s2)
        x = table.x[0].copy()
        states = [x]
        for i in range(takeoff):
            b_c = continuous_input_matrix(p, table.r_world_m[i], table.inertia_kg_m2[i])
            a_d, b_d = discretize(a_c, b_c, table.sample_step_s)
            x = a_d @ x + b_d @ reference.f[i]
            states.append(x)
        return np.array(states)

    knots = np.arange(0, takeoff + 1, 5)
    expected_offset = -knot_step / 2 * (table.x[knots, 3:5] - table.x[0, 3:5])

    def errors(states):
        position = states[knots, 0:2] - table.x[knots, 0:2] - expected_offset
        velocity = states[knots, 3:5] - table.x[knots, 3:5]
        return np.abs(position).max(), np.abs(velocity).max()

    position_error, velocity_error = errors(rollout(params.mass_kg))
    print(f"D={distance}: CoM position {position_error * 1e3:.2f} mm, "
          f"velocity {velocity_error * 1e3:.1f} mm/s over {takeoff} ms of stance")
    assert position_error < 1.5e-3
    assert velocity_error < 0.02
    wrong_position, wrong_velocity = errors(rollout(params.mass_kg * 1.1))
    assert wrong_position > 5e-3 and wrong_velocity > 0.1
