"""The jumping MPC end to end: at the reference, in closed loop on SRB plants, on bad input."""

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest

import jump_mpc.jumping_mpc as jumping_mpc
from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import HorizonError, HorizonTable
from jump_mpc.jumping_mpc import JumpingMpc, MpcInputError, MpcStatus
from jump_mpc.mpc_settings import load_mpc_settings
from jump_mpc.srb_model import (
    SrbParams,
    continuous_input_matrix,
    continuous_state_matrix,
    discretize,
    srb_state,
)
from jump_planner.gait_file import load_gait

GAITS = Path(__file__).resolve().parents[3] / "gaits"
RATE_HZ = 30.0
N = 10
PERTURBATION = np.array([0.0, 0.02, 0.05, -0.1, 0.0, 0.0, 0.0])
"""CoM +2 cm z, pitch +0.05 rad (nose down), vx -0.1 m/s."""
ERROR_SCALE = np.array([0.01, 0.01, 0.05, 0.1, 0.1, 0.5])
"""Take-off error units: 1 cm, 1 cm, 0.05 rad, 0.1 m/s, 0.1 m/s, 0.5 rad/s (the perturbation's
own size per component), so the score weighs position, velocity, pitch and rate alike."""


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def settings():
    return load_mpc_settings()


def _table(model, distance="0.70"):
    reference = load_gait(GAITS / f"periodic_D{distance}.npz", model).placed(
        0, 0.0, 0.0, distance_m=float(distance))
    return HorizonTable(model, reference)


@pytest.fixture(scope="module")
def table(model):
    return _table(model)


@pytest.fixture(scope="module")
def reference(table):
    return table.reference


def test_at_the_reference_the_mpc_keeps_the_reference_forces(model, settings, reference, table):
    """Measured = reference, on 1 ms samples: f* = f_d up to OSQP's tolerance.

    With the residual correction the reference is an exact solution of the MPC's model, so the
    optimum is F_d itself. Solved to eps 1e-7 (OSQP's stopping tolerance, not the model, is then
    what is left): within 0.1 N, the torque correction below 0.01 N m (the force-to-torque map's
    gain is ~0.1-0.3 N m per N). At the shipped eps 1e-5, on the lift-off-ramp library, one solve
    of this set stops after 125 iterations 1.8 N from F_d (0.14 N m): a stopping criterion
    relative to forces of ~300 N, not an error of the model, hence the tight tolerance here.
    """
    tight = dataclasses.replace(settings, osqp=dataclasses.replace(
        settings.osqp, eps_abs=1e-7, eps_rel=1e-7))
    mpc = JumpingMpc(model, tight, RATE_HZ, N)
    worst_force, worst_tau = 0.0, 0.0
    for i in range(0, reference.takeoff_index, 33):
        result = mpc.solve(table, reference.t[i], reference.q[i], reference.dq[i])
        assert result.status is MpcStatus.SOLVED
        worst_force = max(worst_force, np.abs(result.forces_n - result.reference_forces_n).max())
        worst_tau = max(worst_tau, np.abs(result.delta_tau_nm).max())
        assert np.abs(result.predicted_forces_n - result.horizon.f_d).max() < 0.1
    print(f"at the reference: |f* - f_d| <= {worst_force:.4f} N, |dtau| <= {worst_tau:.5f} N m")
    assert worst_force < 0.1
    assert worst_tau < 0.01


def test_without_correction_the_paper_srb_mpc_departs_from_the_reference(model, settings,
                                                                         reference, table):
    """The paper's plain SRB prediction: at the reference it still corrects (documented why)."""
    plain = dataclasses.replace(settings, reference_residual_correction=False)
    mpc = JumpingMpc(model, plain, RATE_HZ, N)
    result = mpc.solve(table, 0.0, reference.q[0], reference.dq[0])
    print(f"plain SRB at the reference: |f* - f_d| = "
          f"{np.abs(result.forces_n - result.reference_forces_n).max():.1f} N")
    assert np.abs(result.forces_n - result.reference_forces_n).max() > 5.0


def test_delta_tau_is_the_force_map_of_the_correction(model, settings, reference, table):
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    q = reference.q[100]
    v = reference.dq[100].copy()
    v[0] -= 0.2
    result = mpc.solve(table, reference.t[100], q, v)
    assert result.ok and result.contact.tolist() == [True, True]
    correction = (result.forces_n - result.reference_forces_n).reshape(2, 2)
    # the MPC's own buffers evaluate the model's very function: the same numbers
    np.testing.assert_array_equal(result.delta_tau_nm,
                                  model.joint_torques_from_forces(q, correction))
    assert np.abs(result.delta_tau_nm).max() > 0.1
    # a step with the front leg in the air: its correction and torques are exactly 0
    late = mpc.solve(table, reference.t[200], reference.q[200], v)
    assert late.contact.tolist() == [False, True]
    assert late.forces_n[0] == 0.0 and late.forces_n[1] == 0.0
    assert late.delta_tau_nm[0] == 0.0 and late.delta_tau_nm[1] == 0.0


def _planar_state(model, q_ref, v_ref, x):
    """A planar (q, v) near the reference whose SRB state is ``x`` (CoM is affine in x, z)."""
    q = q_ref.copy()
    q[2] = x[2]
    q[0:2] += x[0:2] - model.com_position(q)
    v = v_ref.copy()
    v[2] = x[5]
    v[0:2] += x[3:5] - model.com_velocity(q, v)
    return q, v


def _run_stance(model, table, settings, x0, controller, residual_plant):
    """Step an SRB plant at 1 ms from ``x0`` to the take-off; return the take-off state error.

    Args:
        controller: None (open loop: the reference's 1 ms forces f_d(t)), "force" (the MPC's
            f* held for 1/30 s, the brief's ZOH plant) or "correction" (f_d(t) + f* - f_d held,
            what the PD node applies through eq. 8: tau_d(t) + dtau).
        residual_plant: add the reference's own 1 ms residual under the SRB model, so that the
            plant follows the reference exactly under f_d(t), as the whole-body robot that the
            reference was optimized for does; deviations then obey the SRB model.
    """
    params = SrbParams.from_planar_model(model)
    a_c = continuous_state_matrix()
    reference = table.reference
    h = reference.sample_step_s
    feet = table.r_world_m + table.x[:, None, 0:2]
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    x = x0.copy()
    next_solve_s, held, correction = 0.0, None, None
    for i in range(reference.takeoff_index):
        if controller is not None and reference.t[i] >= next_solve_s - 1e-9:
            q, v = _planar_state(model, reference.q[i], reference.dq[i], x)
            np.testing.assert_allclose(srb_state(model, q, v), x, atol=1e-9)
            result = mpc.solve(table, reference.t[i], q, v)
            assert result.ok, result.solver_status
            held, correction = result.forces_n, result.forces_n - result.reference_forces_n
            next_solve_s += 1.0 / RATE_HZ
        if controller is None:
            f = reference.f[i].copy()
        elif controller == "force":
            f = held.copy()
        else:
            f = reference.f[i] + correction
        f = f.reshape(2, 2)
        f[~reference.contact[i]] = 0.0
        f[:, 1] = np.maximum(f[:, 1], 0.0)  # the ground only pushes
        b_c = continuous_input_matrix(params, feet[i] - x[0:2], table.inertia_kg_m2[i])
        a_d, b_d = discretize(a_c, b_c, h)
        x = a_d @ x + b_d @ f.reshape(4)
        if residual_plant:
            b_r = continuous_input_matrix(params, table.r_world_m[i],
                                          table.inertia_kg_m2[i])
            a_r, b_rd = discretize(a_c, b_r, h)
            x += table.x[i + 1] - a_r @ table.x[i] - b_rd @ reference.f[i]
    return (x - table.x[reference.takeoff_index])[:6]


def _score(error):
    return float(np.linalg.norm(error / ERROR_SCALE))


def _report(label, open_loop, closed_loop):
    print(f"{label}: take-off error open loop {_score(open_loop):.2f} -> MPC "
          f"{_score(closed_loop):.2f} (ratio {_score(closed_loop) / _score(open_loop):.3f})\n"
          f"  open loop [x z m, pitch rad, vx vz m/s, rate rad/s] {np.round(open_loop, 4)}\n"
          f"  MPC                                                {np.round(closed_loop, 4)}")


@pytest.mark.parametrize("distance", ["0.60", "0.70", "0.90"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_closed_loop_mpc_reduces_the_takeoff_error(model, settings, distance, sign):
    """Default settings, plant following the reference under f_d, correction held (eq. 8)."""
    table = _table(model, distance)
    x0 = table.x[0] + sign * PERTURBATION
    open_loop = _run_stance(model, table, settings, x0, None, residual_plant=True)
    closed_loop = _run_stance(model, table, settings, x0, "correction", residual_plant=True)
    _report(f"D={distance} sign {sign:+.0f} (reference-following plant)", open_loop, closed_loop)
    assert _score(closed_loop) < 0.2 * _score(open_loop)


@pytest.mark.parametrize("distance", ["0.60", "0.90"])
def test_closed_loop_on_the_plain_srb_plant_with_the_papers_mpc(model, settings, distance):
    """The brief's plant (the SRB model, ZOH of f*) with the paper's plain SRB prediction."""
    plain = dataclasses.replace(settings, reference_residual_correction=False)
    table = _table(model, distance)
    x0 = table.x[0] + PERTURBATION
    open_loop = _run_stance(model, table, plain, x0, None, residual_plant=False)
    closed_loop = _run_stance(model, table, plain, x0, "force", residual_plant=False)
    _report(f"D={distance} (plain SRB plant, paper's MPC)", open_loop, closed_loop)
    assert _score(closed_loop) < 0.2 * _score(open_loop)


def test_the_solve_time_counts_the_srb_state(model, settings, reference, table, monkeypatch):
    """``solve_time_s`` starts at ``solve``'s entry: the planar-to-SRB conversion is inside."""
    conversion_s = 0.02
    convert = jumping_mpc.srb_state

    def slow_srb_state(*args, **kwargs):
        time.sleep(conversion_s)
        return convert(*args, **kwargs)

    monkeypatch.setattr(jumping_mpc, "srb_state", slow_srb_state)
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    result = mpc.solve(table, reference.t[100], reference.q[100], reference.dq[100])
    assert result.ok and result.solve_time_s >= conversion_s


def test_bad_measured_state_raises_typed_errors(model, settings, reference, table):
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    q, v = reference.q[0].copy(), reference.dq[0].copy()
    q_nan = q.copy()
    q_nan[1] = np.nan
    with pytest.raises(MpcInputError, match="measured q is not finite"):
        mpc.solve(table, 0.0, q_nan, v)
    v_inf = v.copy()
    v_inf[4] = np.inf
    with pytest.raises(MpcInputError, match="measured v is not finite"):
        mpc.solve(table, 0.0, q, v_inf)
    with pytest.raises(MpcInputError, match=r"measured q must have shape \(7,\), got \(6,\)"):
        mpc.solve(table, 0.0, q[:6], v)
    with pytest.raises(HorizonError, match="outside the reference"):
        mpc.solve(table, 1.0, q, v)
    with pytest.raises(MpcInputError, match="table must be a HorizonTable"):
        mpc.solve({"q": reference.q}, 0.0, q, v)
    x = table.x[0].copy()
    x[6] = 0.0
    with pytest.raises(MpcInputError, match="gravity entry"):
        mpc.solve_srb_state(table, 0.0, x, q)
    with pytest.raises(ValueError, match="horizon_steps"):
        JumpingMpc(model, settings, RATE_HZ, 0)
    with pytest.raises(ValueError, match="rate_hz"):
        JumpingMpc(model, settings, float("nan"), N)


def test_a_failed_solve_falls_back_to_the_reference(model, settings, reference, table):
    capped = dataclasses.replace(settings, osqp=dataclasses.replace(settings.osqp, max_iter=1))
    mpc = JumpingMpc(model, capped, RATE_HZ, N)
    x_q, x_v = _planar_state(model, reference.q[50], reference.dq[50],
                             table.x[50] + PERTURBATION)
    result = mpc.solve(table, reference.t[50], x_q, x_v)
    assert result.status is MpcStatus.FAILED and not result.ok
    assert "maximum iterations" in result.solver_status
    np.testing.assert_array_equal(result.forces_n, result.reference_forces_n)
    np.testing.assert_array_equal(result.delta_tau_nm, np.zeros(4))
    np.testing.assert_array_equal(result.predicted_forces_n, result.horizon.f_d)
    assert np.all(np.isfinite(result.predicted_states))


def test_the_torque_map_is_the_models_force_to_torque_map(model, settings, reference):
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    q = reference.q[120]
    forces = np.array([[12.0, 150.0], [-8.0, 90.0]])
    np.testing.assert_allclose(mpc.torque_map(q) @ forces.reshape(4),
                               model.joint_torques_from_forces(q, forces), atol=1e-12)
    np.testing.assert_allclose(
        mpc.torque_limit_nm,
        np.asarray(model.params.joint_torque_limit_nm) - settings.torque_limit.margin_nm)


def _motor_torques(mpc, result, q):
    """Each motor's feed-forward tau_d + T (f* - f_d) of the first step, legs in contact."""
    torques = result.horizon.tau_d[0] + mpc.torque_map(q) @ (result.forces_n
                                                             - result.reference_forces_n)
    return torques[np.repeat(result.contact, 2)]


def _with_torque_rows(settings, margin_nm, steps):
    """Torque rows as given; no wall-time cap (these tests are about the rows, not the clock,
    and a loaded test machine can run a first solve past 10 ms)."""
    return dataclasses.replace(
        settings,
        torque_limit=dataclasses.replace(settings.torque_limit, margin_nm=margin_nm, steps=steps),
        osqp=dataclasses.replace(settings.osqp, time_limit_s=10.0))


def test_torque_rows_keep_the_feedforward_within_the_limit(model, settings):
    """A perturbation that makes the MPC ask beyond a tight limit (the URDF's minus 18 N m):
    with the rows the first step's motor torques stay within it; without them they do not."""
    table = _table(model)
    reference = table.reference
    i = 200  # the rear pair alone in contact, pushing off
    q, v = _planar_state(model, reference.q[i], reference.dq[i],
                         table.x[i] - 3.0 * PERTURBATION)
    free = JumpingMpc(model, _with_torque_rows(settings, 18.0, 0), RATE_HZ, N)
    limited = JumpingMpc(model, _with_torque_rows(settings, 18.0, 2), RATE_HZ, N)
    limit = limited.torque_limit_nm[np.repeat(reference.contact[i], 2)]
    asked = _motor_torques(free, free.solve(table, reference.t[i], q, v), q)
    result = limited.solve(table, reference.t[i], q, v)
    assert result.ok, result.solver_status
    kept = _motor_torques(limited, result, q)
    print(f"limit {limit}: asked {np.round(asked, 2)}, with the rows {np.round(kept, 2)}")
    assert np.any(np.abs(asked) > limit + 1.0)
    assert np.all(np.abs(kept) <= limit + 0.05)


def test_torque_rows_never_exclude_the_reference(model, settings):
    """A limit below the reference's own torques (the URDF's minus 30 N m, 3.5 N m): each
    solve at the reference stays feasible and keeps the reference forces."""
    table = _table(model)
    reference = table.reference
    mpc = JumpingMpc(model, _with_torque_rows(settings, 30.0, 3), RATE_HZ, N)
    beyond = 0
    for i in range(0, reference.takeoff_index, 33):
        result = mpc.solve(table, reference.t[i], reference.q[i], reference.dq[i])
        assert result.ok, result.solver_status
        beyond += int(np.any(np.abs(result.horizon.tau_d[0]) > mpc.torque_limit_nm))
        assert np.abs(result.forces_n - result.reference_forces_n).max() < 2.0
    assert beyond > 0


def test_torque_settings_that_cannot_hold_are_refused(model, settings):
    with pytest.raises(ValueError, match="leaves no torque"):
        JumpingMpc(model, _with_torque_rows(settings, 40.0, 1), RATE_HZ, N)
    with pytest.raises(ValueError, match="exceeds the horizon"):
        JumpingMpc(model, _with_torque_rows(settings, 5.0, N + 1), RATE_HZ, N)
