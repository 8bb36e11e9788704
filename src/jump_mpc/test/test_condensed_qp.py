"""The condensed QP and its OSQP solution: optimality, bounds, and the predicted states."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from jump_mpc.condensed_qp import (
    build_qp,
    constraint_matrix,
    project_to_bounds,
    step_matrices,
)
from jump_mpc.horizon_reference import HorizonTable
from jump_mpc.mpc_settings import WEIGHTED_STATES, load_mpc_settings
from jump_mpc.osqp_solver import DenseQpSolver, QpSolverError, QpStatus
from jump_mpc.srb_model import SrbParams
from jump_planner.gait_file import load_gait

GAITS = Path(__file__).resolve().parents[3] / "gaits"
DT = 1.0 / 30.0
N = 10
PERTURBATION = np.array([0.0, 0.02, 0.05, -0.1, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def table(model):
    reference = load_gait(GAITS / "periodic_D0.70.npz", model).placed(0, 0.0, 0.0, distance_m=0.7)
    return HorizonTable(model, reference)


@pytest.fixture(scope="module")
def committed_settings():
    return load_mpc_settings()


@pytest.fixture(scope="module")
def settings(committed_settings):
    """The force QP alone (no torque rows: they have their own tests), without the 10 ms wall
    cap (a loaded test machine runs a solve past it; these tests are about the QP)."""
    return dataclasses.replace(
        committed_settings,
        torque_limit=dataclasses.replace(committed_settings.torque_limit, steps=0),
        osqp=dataclasses.replace(committed_settings.osqp, time_limit_s=10.0),
    )


@pytest.fixture(scope="module")
def params(model):
    return SrbParams.from_planar_model(model)


def _tight(settings):
    return dataclasses.replace(
        settings, osqp=dataclasses.replace(settings.osqp, eps_abs=1e-9, eps_rel=1e-9,
                                           max_iter=100000, time_limit_s=10.0))


@pytest.mark.parametrize("correction", [True, False])
def test_unconstrained_osqp_solution_is_numpys_solve(table, settings, params, correction):
    settings = dataclasses.replace(_tight(settings), reference_residual_correction=correction)
    horizon = table.horizon(0.1, DT, N)
    x0 = table.state_at(0.1) + 0.2 * PERTURBATION
    qp = build_qp(horizon, x0, params, settings)
    # b is the paper's: 2 B^T S (A x0 + D - X_d) - 2 alpha F_d, with H = 2 B^T S B + 2 alpha
    s_diag = np.diag(qp.hessian - 2 * qp.b_qp.T @ np.diag(_s(settings)) @ qp.b_qp)
    np.testing.assert_allclose(s_diag, 2 * settings.force_weight, rtol=1e-9)
    expected_b = (2 * qp.b_qp.T @ (_s(settings) * (qp.a_qp @ x0 + qp.offset - qp.x_d))
                  - 2 * settings.force_weight * qp.f_d)
    np.testing.assert_allclose(qp.gradient, expected_b, rtol=1e-12, atol=1e-9)
    # no constraint: the flight/clamped steps' forces are free too (no effect but alpha)
    solver = DenseQpSolver(qp.constraint_matrix, settings.osqp)
    free = np.full(len(qp.lower), np.inf)
    solution = solver.solve(qp.hessian, qp.gradient, -free, free)
    assert solution.status is QpStatus.SOLVED
    expected = np.linalg.solve(qp.hessian, -qp.gradient)
    np.testing.assert_allclose(solution.x, expected, atol=1e-4 * np.abs(expected).max())
    assert np.abs(expected - qp.f_d).max() > 1.0  # the perturbation does move the forces


def _s(settings):
    weights = np.zeros(7)
    weights[:6] = settings.state_weights
    s = np.tile(weights, (N, 1))
    s[-1] *= settings.terminal_weight_multiplier
    return s.reshape(-1)


ACTIVE_SET_PITCH_RATE_WEIGHT = 5.0e1
"""The pitch-rate weight of the active-set cases below (the committed weights otherwise; 50
before the stance-damping tuning made it 500): which bounds a perturbation reaches depends on
the tuning, and these cases are about the QP meeting its bounds either way."""


@pytest.mark.parametrize(("t0", "expect_active"), [(0.0, True), (0.1, True), (0.25, False)])
def test_constrained_solution_meets_every_bound(table, settings, params, t0, expect_active):
    weights = list(settings.state_weights)
    weights[WEIGHTED_STATES.index("pitch_rate")] = ACTIVE_SET_PITCH_RATE_WEIGHT
    settings = dataclasses.replace(settings, state_weights=tuple(weights))
    horizon = table.horizon(t0, DT, N)
    # a large perturbation drives forces onto the bounds
    x0 = table.state_at(t0) + np.array([0.0, -0.06, -0.3, 0.8, -1.0, 3.0, 0.0])
    qp = build_qp(horizon, x0, params, settings)
    solver = DenseQpSolver(qp.constraint_matrix, settings.osqp)
    solution = solver.solve(qp.hessian, qp.gradient, qp.lower, qp.upper, warm_x=qp.f_d)
    assert solution.ok, solution.solver_status
    c_f = qp.constraint_matrix @ solution.x
    slack = 1e-3 * settings.normal_force_max_n
    assert np.all(c_f >= qp.lower - slack) and np.all(c_f <= qp.upper + slack)
    active = np.isclose(c_f, qp.lower, atol=slack) | np.isclose(c_f, qp.upper, atol=slack)
    contact_rows = np.repeat(horizon.contact.reshape(-1), 3)
    assert active[contact_rows].any() == expect_active  # some cone or fz bound is active
    forces = project_to_bounds(solution.x, horizon.contact, settings.friction_coefficient,
                               settings.normal_force_min_n, settings.normal_force_max_n)
    assert np.abs(forces - solution.x).max() <= slack
    per_leg = forces.reshape(N, 2, 2)
    fx, fz = per_leg[..., 0], per_leg[..., 1]
    swing = ~horizon.contact
    assert np.all(fx[swing] == 0.0) and np.all(fz[swing] == 0.0)
    assert np.all(fz[horizon.contact] >= settings.normal_force_min_n)
    assert np.all(fz[horizon.contact] <= settings.normal_force_max_n)
    assert np.all(np.abs(fx) <= settings.friction_coefficient * fz)


@pytest.mark.parametrize("correction", [True, False])
def test_predicted_states_are_the_model_rolled_out(table, settings, params, correction):
    settings = dataclasses.replace(settings, reference_residual_correction=correction)
    horizon = table.horizon(0.05, DT, N)
    x0 = table.state_at(0.05) + PERTURBATION
    qp = build_qp(horizon, x0, params, settings)
    rng = np.random.default_rng(3)
    forces = qp.f_d + rng.normal(0.0, 20.0, qp.f_d.shape)
    a_k, b_k = step_matrices(horizon, params)
    x_d = horizon.x_d
    x = x0.copy()
    for k in range(N):
        residual = x_d[k + 1] - a_k[k] @ x_d[k] - b_k[k] @ horizon.f_d[k] if correction else 0.0
        x = a_k[k] @ x + b_k[k] @ forces[4 * k : 4 * k + 4] + residual
        np.testing.assert_allclose(qp.predicted_states(forces)[k], x, atol=1e-12)
    if correction:  # the reference is an exact solution of the corrected model
        qp_at_ref = build_qp(horizon, x_d[0], params, settings)
        np.testing.assert_allclose(qp_at_ref.predicted_states(qp.f_d), x_d[1:], atol=1e-12)


def test_constraint_matrix_layout():
    c = constraint_matrix(2, 0.6)
    assert c.shape == (12, 8)
    np.testing.assert_array_equal(c[3], [0, 0, 1, -0.6, 0, 0, 0, 0])
    np.testing.assert_array_equal(c[4], [0, 0, 1, 0.6, 0, 0, 0, 0])
    np.testing.assert_array_equal(c[11], [0, 0, 0, 0, 0, 0, 0, 1])


def test_solver_reports_caps_as_failures_and_checks_shapes(table, settings, params):
    horizon = table.horizon(0.0, DT, N)
    qp = build_qp(horizon, table.state_at(0.0) + PERTURBATION, params, settings)
    capped = dataclasses.replace(settings.osqp, max_iter=1)
    solver = DenseQpSolver(qp.constraint_matrix, capped)
    solution = solver.solve(qp.hessian, qp.gradient, qp.lower, qp.upper)
    assert solution.status is QpStatus.FAILED and not solution.ok
    assert solution.x is None and "maximum iterations" in solution.solver_status
    with pytest.raises(QpSolverError, match=r"gradient must have shape \(40,\)"):
        solver.solve(qp.hessian, qp.gradient[:5], qp.lower, qp.upper)


@pytest.mark.parametrize("t0", [0.0, 0.22, 0.3])
def test_the_closed_form_qp_is_the_recursions(table, settings, params, t0):
    """H and b of the closed-form B_qp equal 2 B^T S B + 2 alpha and 2 B^T S e - 2 alpha F_d with
    B_qp and A_qp stacked by the recursion x_k+1 = A_k x_k + B_k f_k (stance horizons clamped at
    the take-off, and a ballistic one after it)."""
    horizon = table.horizon(t0, DT, N)
    x0 = table.state_at(t0) + PERTURBATION
    qp = build_qp(horizon, x0, params, settings)
    a_k, b_k = step_matrices(horizon, params)
    a_qp = np.zeros((7 * N, 7))
    b_qp = np.zeros((7 * N, 4 * N))
    a_prod, b_rows = np.eye(7), np.zeros((7, 4 * N))
    for k in range(N):
        a_prod = a_k[k] @ a_prod
        b_rows = a_k[k] @ b_rows
        b_rows[:, 4 * k : 4 * k + 4] = b_k[k]
        a_qp[7 * k : 7 * k + 7], b_qp[7 * k : 7 * k + 7] = a_prod, b_rows
    np.testing.assert_allclose(qp.a_qp, a_qp, atol=1e-12)
    np.testing.assert_allclose(qp.b_qp, b_qp, atol=1e-12)
    s = _s(settings)
    hessian = 2 * b_qp.T @ (s[:, None] * b_qp) + 2 * settings.force_weight * np.eye(4 * N)
    np.testing.assert_allclose(qp.hessian, hessian, rtol=1e-10, atol=1e-9)
    error = qp.free_response - qp.x_d
    np.testing.assert_allclose(
        qp.gradient, 2 * b_qp.T @ (s * error) - 2 * settings.force_weight * qp.f_d,
        rtol=1e-10, atol=1e-9 * np.abs(qp.gradient).max())
    assert horizon.takeoff_clamped.any() == (t0 < table.reference.takeoff_time_s)
