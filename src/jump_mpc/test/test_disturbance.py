"""Integral action: the estimate's filter, bounds and gating, its response in the prediction,
and, in closed loop on an SRB plant with an acceleration the model lacks, the take-off it saves."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from jump_mpc.condensed_qp import build_qp, disturbance_response, step_matrices
from jump_mpc.disturbance import DisturbanceEstimator, Prediction
from jump_mpc.horizon_reference import HorizonTable
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_settings import DisturbanceSettings, load_mpc_settings
from jump_mpc.srb_model import (
    SrbParams,
    continuous_input_matrix,
    continuous_state_matrix,
    discretize,
)
from jump_planner.gait_file import load_gait

GAITS = Path(__file__).resolve().parents[3] / "gaits"
RATE_HZ = 30.0
STEP_S = 1.0 / RATE_HZ
N = 10
SETTINGS = DisturbanceSettings(time_constant_s=0.1, max_acceleration=(1.0, 5.0, 20.0))


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def table(model):
    reference = load_gait(GAITS / "periodic_D0.70.npz", model).placed(0, 0.0, 0.0, distance_m=0.7)
    return HorizonTable(model, reference)


def _measure(estimator, truth, table=None, time_s=STEP_S, predicted_at_s=STEP_S):
    """One update where the plant ran under ``truth`` and the prediction under the estimate.

    ``table``: the solves' HorizonTable; compared by identity only, so any object stands in."""
    table = object() if table is None else table
    prediction = Prediction(table, predicted_at_s, STEP_S, np.zeros(7))
    deviation = np.zeros(7)
    deviation[3:6] = (np.asarray(truth) - estimator.acceleration) * STEP_S
    return estimator.update(prediction, table, time_s, deviation)


def test_the_estimate_is_a_first_order_lowpass_of_the_truth():
    estimator = DisturbanceEstimator(SETTINGS)
    truth = np.array([0.5, -3.0, 8.0])
    gain = 1.0 - math.exp(-STEP_S / SETTINGS.time_constant_s)
    for k in range(1, 31):
        assert _measure(estimator, truth)
        np.testing.assert_allclose(estimator.acceleration, truth * (1.0 - (1.0 - gain) ** k))
    np.testing.assert_allclose(estimator.acceleration, truth, rtol=1e-3)
    assert estimator.updates == 30
    estimator.reset()
    assert estimator.updates == 0 and not estimator.acceleration.any()


def test_the_estimate_stays_within_its_bounds():
    estimator = DisturbanceEstimator(SETTINGS)
    for _ in range(50):
        _measure(estimator, [10.0, -50.0, 0.0])
    np.testing.assert_allclose(estimator.acceleration, [1.0, -5.0, 0.0])
    off = DisturbanceEstimator(dataclasses.replace(SETTINGS, max_acceleration=(0.0, 0.0, 0.0)))
    assert not _measure(off, [1.0, 1.0, 1.0]) and not off.acceleration.any()


def test_only_the_next_solve_on_the_same_reference_measures_a_prediction():
    estimator = DisturbanceEstimator(SETTINGS)
    table = object()  # compared by identity only
    assert not estimator.update(None, table, STEP_S, np.ones(7))
    prediction = Prediction(table, STEP_S, STEP_S, np.zeros(7))
    assert not estimator.update(prediction, object(), STEP_S, np.ones(7))  # another reference
    assert not estimator.update(prediction, table, 2 * STEP_S, np.ones(7))  # one skipped
    assert not estimator.acceleration.any()
    assert _measure(estimator, [0.0, -1.0, 0.0], table, time_s=STEP_S + 0.001)  # a tick late


def test_the_response_is_the_rollout_of_the_acceleration_in_contact(table, model):
    """``W d`` is the model rolled out with ``d`` held in the steps with a leg in contact."""
    settings = load_mpc_settings()
    settings = dataclasses.replace(
        settings, torque_limit=dataclasses.replace(settings.torque_limit, steps=0))
    params = SrbParams.from_planar_model(model)
    t0 = table.reference.takeoff_time_s - 0.2  # the horizon reaches the take-off clamp
    horizon = table.horizon(t0, STEP_S, N)
    assert horizon.takeoff_clamped.any()
    d = np.array([0.4, -2.0, 6.0])
    x0 = horizon.x_d[0].copy()
    plain = build_qp(horizon, x0, params, settings)
    disturbed = build_qp(horizon, x0, params, settings, disturbance=d)
    np.testing.assert_allclose(disturbed.hessian, plain.hessian)
    a_k, _ = step_matrices(horizon, params)
    b_d = np.zeros((7, 3))
    b_d[3:6] = np.eye(3)
    x = np.zeros(7)
    for k in range(N):
        held = horizon.contact[k].any()
        _, b_step = discretize(continuous_state_matrix(), b_d, horizon.step_durations_s[k])
        x = a_k[k] @ x + (b_step @ d if held else 0.0)
        np.testing.assert_allclose(disturbed.disturbance_response.reshape(N, 7)[k], x,
                                   atol=1e-12)
    np.testing.assert_allclose(disturbed.free_response - plain.free_response,
                               disturbed.disturbance_response, atol=1e-12)
    np.testing.assert_allclose(disturbed.offset, plain.offset, atol=1e-12)
    assert np.abs(disturbance_response(horizon.step_durations_s, horizon.contact.any(axis=1),
                                       d)).max() > 1e-3


def _stances(model, table, settings, extra_m_s2, stances):
    """Run ``stances`` stances of one MPC on an SRB plant that follows the reference under
    ``f_d`` plus an unknown vertical acceleration ``extra_m_s2`` in contact; return the last
    take-off's state error and the MPC's final estimate."""
    params = SrbParams.from_planar_model(model)
    a_c = continuous_state_matrix()
    reference = table.reference
    h = reference.sample_step_s
    feet = table.r_world_m + table.x[:, None, 0:2]
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    extra = np.zeros(7)
    extra[4] = extra_m_s2
    for _ in range(stances):
        x = table.x[0].copy()
        next_solve_s, correction = 0.0, None
        for i in range(reference.takeoff_index):
            if reference.t[i] >= next_solve_s - 1e-9:
                result = mpc.solve_srb_state(table, reference.t[i], x, reference.q[i])
                assert result.ok, result.solver_status
                correction = result.forces_n - result.reference_forces_n
                next_solve_s += STEP_S
            f = (reference.f[i] + correction).reshape(2, 2)
            f[~reference.contact[i]] = 0.0
            b_c = continuous_input_matrix(params, feet[i] - x[0:2], table.inertia_kg_m2[i])
            a_d, b_d = discretize(a_c, b_c, h)
            b_r = continuous_input_matrix(params, table.r_world_m[i],
                                          table.inertia_kg_m2[i])
            a_r, b_rd = discretize(a_c, b_r, h)
            x = (a_d @ x + b_d @ f.reshape(4) + extra * h
                 + table.x[i + 1] - a_r @ table.x[i] - b_rd @ reference.f[i])
    return (x - table.x[reference.takeoff_index])[:6], mpc.disturbance.acceleration


def test_integral_action_recovers_the_takeoff_under_an_unknown_acceleration(model, table):
    """A plant 2 m/s^2 weaker in z than the model (a payload's order): the estimate converges
    towards it (within the plant's other mismatches: the lever arms move with the CoM), and the
    take-off's height and vertical velocity errors shrink (measured: 9.3 -> 5.0 mm, 0.098 ->
    0.070 m/s; the MPC trades the rest against its force weight)."""
    base = load_mpc_settings()
    base = dataclasses.replace(
        base, torque_limit=dataclasses.replace(base.torque_limit, steps=0),
        osqp=dataclasses.replace(base.osqp, time_limit_s=1.0))
    on = dataclasses.replace(base, disturbance=dataclasses.replace(
        base.disturbance, max_acceleration=(3.0, 6.0, 30.0)))
    off = dataclasses.replace(base, disturbance=dataclasses.replace(
        base.disturbance, max_acceleration=(0.0, 0.0, 0.0)))
    without, _ = _stances(model, table, off, -2.0, stances=2)
    with_estimate, estimate = _stances(model, table, on, -2.0, stances=2)
    print(f"take-off error without {np.round(without, 4)}\n"
          f"               with    {np.round(with_estimate, 4)}, estimate {np.round(estimate, 3)}")
    assert -3.0 < estimate[1] < -1.5
    assert abs(with_estimate[4]) < 0.8 * abs(without[4])
    assert abs(with_estimate[1]) < 0.7 * abs(without[1])
