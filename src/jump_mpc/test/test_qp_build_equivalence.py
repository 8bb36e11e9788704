"""The MPC's QP build against the one it replaced (commit c336c4d), kept here as the reference.

The speed work of issue 8 changed how a solve's QP is built (the horizon's steps from prefix
data, ``H`` and ``b`` from the steps' timing as polynomials of the partial step), not what it
is. The functions prefixed ``_c336c4d_`` are that commit's horizon cut and QP build, without
their caches (a cache returns the numbers it computed once). On realistic inputs (every gait,
30 Hz solve times on the runner's 1 ms grid and off it, perturbed measured states, every QP
setting: the residual correction on and off, torque rows, the disturbance term) the new build
gives the same ``P, q, A, l, u`` to 1e-9 relative (measured: ~2e-15), and the MPC the same
corrections along warm-started solve sequences: the same OSQP iterations and status, and
``delta_tau`` within 1e-4 N m (measured: ~2e-9 N m here, ~1e-5 N m at worst on larger random
perturbations: OSQP at eps 1e-5 amplifies last-bit differences of ``H`` and ``b``), far below
the 1/256 N m the A1's torque command resolves.
"""

import dataclasses
import itertools
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from jump_mpc.condensed_qp import (
    CondensedQpBuilder,
    constraint_matrix,
    disturbance_response,
    project_to_bounds,
    state_weight_diagonal,
    torque_pattern,
)
from jump_mpc.horizon_reference import TIME_TOLERANCE_S, HorizonTable
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_settings import load_mpc_settings
from jump_mpc.osqp_solver import DenseQpSolver
from jump_mpc.srb_model import (
    FORCE_SIZE,
    PITCH_RATE_INDEX,
    STATE_SIZE,
    SrbParams,
    ZeroOrderHold,
    continuous_state_matrix,
)
from jump_planner.gait_file import load_gait

GAITS = Path(__file__).resolve().parents[3] / "gaits"
RATE_HZ = 30.0
N = 10
RELATIVE_TOLERANCE = 1e-9
DELTA_TAU_TOLERANCE_NM = 1e-4
PERTURBATION = np.array([0.0, 0.02, 0.05, -0.1, 0.0, 0.0, 0.0])


def _c336c4d_horizon(table: HorizonTable, t0: float, dt: float, num_steps: int) -> dict:
    """c336c4d's ``JumpReference.horizon`` (now ``HorizonTable``'s): the fields the QP reads."""
    boundaries = [t0 + dt * k for k in range(num_steps + 1)]
    takeoff = table.reference.takeoff_time_s
    clamp = takeoff is not None and t0 < takeoff - TIME_TOLERANCE_S
    if clamp:
        boundaries = [min(b, takeoff) for b in boundaries]
    durations = [end - start for start, end in itertools.pairwise(boundaries)]
    clamped = [clamp and d <= TIME_TOLERANCE_S for d in durations]
    last = len(table.reference.t) - 1
    nearest, below, weights = [], [], []
    for time_s in boundaries:
        position = (time_s - table.reference.t[0]) / table.sample_step_s
        nearest.append(min(max(round(position), 0), last))
        position = min(max(position, 0.0), float(last))
        i = min(int(position), last - 1)
        below.append(i)
        weights.append((1.0 - (position - i), position - i))
    steps = []
    for k, step_clamped in enumerate(clamped):
        first = nearest[k]
        stop = first + 1 if step_clamped else max(nearest[k + 1], first + 1)
        steps.append(_c336c4d_step(table, first, min(stop, last + 1), step_clamped))
    f_d, tau_d, contact, pitch_gains = (np.array(values) for values in zip(*steps, strict=True))
    neighbours = np.stack((table.x[:-1], table.x[1:]), axis=1)
    return {
        "step_durations_s": np.array([0.0 if c else d
                                      for c, d in zip(clamped, durations, strict=True)]),
        "x_d": (np.array(weights)[:, :, np.newaxis] * neighbours[below]).sum(axis=1),
        "f_d": f_d, "tau_d": tau_d, "contact": contact, "pitch_gains": pitch_gains,
    }


def _c336c4d_step(table: HorizonTable, first: int, stop: int, clamped: bool) -> tuple:
    middle = (first + stop - 1) // 2
    r = table.r_world_m[middle].copy()
    f_d, tau_d, contact = np.zeros(FORCE_SIZE), np.zeros(4), np.zeros(2, dtype=bool)
    if not clamped:
        f_d = table.reference.f[first:stop].mean(axis=0)
        tau_d = table.reference.tau[first:stop].mean(axis=0)
        for leg in range(2):
            in_contact = np.flatnonzero(table.reference.contact[first:stop, leg])
            if len(in_contact):
                contact[leg] = True
                r[leg] = table.r_world_m[first + in_contact[len(in_contact) // 2], leg]
    gains = np.array([r[0, 1], -r[0, 0], r[1, 1], -r[1, 0]]) / table.inertia_kg_m2[middle]
    return f_d, tau_d, contact, gains


def _c336c4d_build(horizon: dict, x0: np.ndarray, params: SrbParams, settings,
                   disturbance=None, torque_map=None, torque_limit_nm=None) -> dict:
    """c336c4d's ``CondensedQpBuilder.build`` (and its ``prediction_matrices``)."""
    durations = horizon["step_durations_s"]
    num_steps = len(durations)
    acting = np.repeat(horizon["contact"], 2, axis=1)
    translation = np.zeros((STATE_SIZE, FORCE_SIZE))
    translation[3, 0::2] = translation[4, 1::2] = 1.0 / params.mass_kg
    by_state = translation[:, np.newaxis, :] * acting
    by_state[PITCH_RATE_INDEX] = np.where(acting, horizon["pitch_gains"], 0.0)
    b_c = by_state.transpose(1, 0, 2)
    zoh = ZeroOrderHold(continuous_state_matrix())
    ends = np.cumsum(durations)
    column_durations, column_middles = np.repeat(
        (durations, ends - durations / 2.0), FORCE_SIZE, axis=1
    )
    below = np.repeat(np.tri(num_steps, dtype=bool), FORCE_SIZE, axis=1)
    impulse = np.where(below, column_durations, 0.0)
    lever = impulse * (ends[:, np.newaxis] - column_middles)
    b_by_state = b_c.transpose(1, 0, 2).reshape(STATE_SIZE, -1)
    b_qp = impulse[:, np.newaxis, :] * b_by_state
    b_qp += lever[:, np.newaxis, :] * (zoh.a_c @ b_by_state)
    a_qp = zoh.transition(ends).reshape(-1, STATE_SIZE)
    b_qp = b_qp.reshape(STATE_SIZE * num_steps, FORCE_SIZE * num_steps)
    x_d = horizon["x_d"][1:].reshape(-1)
    f_d = horizon["f_d"].reshape(-1)
    if settings.reference_residual_correction:
        error = a_qp @ (x0 - horizon["x_d"][0]) - b_qp @ f_d
    else:
        error = a_qp @ x0 - x_d
    if disturbance is not None:
        error = error + disturbance_response(durations, horizon["contact"].any(axis=1),
                                             disturbance)
    weighted_b = b_qp.T * (2.0 * state_weight_diagonal(settings, num_steps))
    hessian = weighted_b @ b_qp + np.diag(np.full(FORCE_SIZE * num_steps,
                                                  2.0 * settings.force_weight))
    gradient = weighted_b @ error - 2.0 * settings.force_weight * f_d
    in_contact = np.repeat(horizon["contact"].reshape(-1), 3)
    legs = 2 * num_steps
    lower, upper = np.where(in_contact, np.stack((
        np.tile([-np.inf, 0.0, settings.normal_force_min_n], legs),
        np.tile([0.0, np.inf, settings.normal_force_max_n], legs),
    )), 0.0)
    k = settings.torque_limit.steps
    torque_values = np.zeros(0)
    if k:
        block_rows, block_cols = np.nonzero(np.asarray((0, 0, 1, 1))[:, np.newaxis]
                                            == np.repeat(np.arange(2), 2)[np.newaxis, :])
        row_max = np.abs(torque_map).max(axis=1)
        values = torque_map[block_rows, block_cols] / row_max[block_rows]
        tau_d = horizon["tau_d"][:k]
        limit = np.where(horizon["contact"][:k, [0, 0, 1, 1]], torque_limit_nm, np.inf)
        signs = np.array([-1.0, 1.0])[:, np.newaxis, np.newaxis]
        bounds = signs * np.maximum(limit, signs * tau_d)
        bounds += horizon["f_d"][:k] @ torque_map.T - tau_d
        bounds /= row_max
        torque_values = np.tile(values, k)
        lower = np.concatenate((lower, bounds[0].reshape(-1)))
        upper = np.concatenate((upper, bounds[1].reshape(-1)))
    return {"hessian": hessian, "gradient": gradient, "lower": lower, "upper": upper,
            "torque_values": torque_values, "f_d": f_d}


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


def _settings(variant: str):
    settings = load_mpc_settings()
    # no 10 ms wall cap: a loaded test machine would fail solves on time, not on the QP
    settings = dataclasses.replace(
        settings, osqp=dataclasses.replace(settings.osqp, time_limit_s=10.0)
    )
    if variant == "plain SRB":
        return dataclasses.replace(settings, reference_residual_correction=False)
    if variant == "torque rows":
        return dataclasses.replace(
            settings, torque_limit=dataclasses.replace(settings.torque_limit, steps=2)
        )
    return settings


def _table(model, name: str) -> tuple[HorizonTable, dict]:
    gait = dict(np.load(GAITS / f"{name}.npz"))
    return HorizonTable(model, load_gait(GAITS / f"{name}.npz", model).placed(
        0, 0.0, 0.0, distance_m=float(gait["distance_m"]))), gait


def _solve_inputs(table: HorizonTable, gait: dict, seed: int) -> list[tuple]:
    """The stance's 30 Hz solves from touchdown, each on the 1 ms grid a little late (as the
    runner's tracker states come), from a perturbed state; then a few at random times."""
    rng = np.random.default_rng(seed)
    end = table.reference.takeoff_time_s or float(table.reference.t[-1])
    times = [t + 1e-3 * rng.integers(0, 3) for t in np.arange(0.0, end, 1.0 / RATE_HZ)]
    times += rng.uniform(0.0, float(table.reference.t[-1]), 4).tolist()
    inputs = []
    for t in times:
        t = min(t, float(table.reference.t[-1]))
        i = min(round(t * 1000), len(gait["t"]) - 1)
        x0 = table.state_at(t) + PERTURBATION * max(0.0, 1.0 - t / end)
        x0[:6] += rng.normal(0.0, 0.003, 6)
        x0[6] = table.x[0, 6]  # gravity, which the interpolation may round
        inputs.append((t, x0, gait["q"][i] + rng.normal(0.0, 0.005, 7)))
    return inputs


def _assert_close(name: str, new: np.ndarray, old: np.ndarray) -> float:
    new, old = np.asarray(new), np.asarray(old)
    assert new.shape == old.shape, name
    finite = np.isfinite(old)
    np.testing.assert_array_equal(new[~finite], old[~finite], err_msg=name)
    scale = np.abs(old[finite]).max(initial=1e-300)
    error = float(np.abs(new[finite] - old[finite]).max(initial=0.0) / scale)
    assert error <= RELATIVE_TOLERANCE, f"{name}: {error:.2e} of its largest entry"
    return error


@pytest.mark.parametrize("variant", ["default", "plain SRB", "torque rows", "disturbance"])
@pytest.mark.parametrize("name", ["periodic_D0.70", "start_D0.90", "periodic_D0.60"])
def test_the_qp_is_c336c4ds(model, variant, name):
    settings = _settings(variant)
    table, gait = _table(model, name)
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    builder = CondensedQpBuilder(N, mpc.params, settings, torque_limit_nm=mpc.torque_limit_nm,
                                 step_s=mpc.step_s)
    upper_triangle = np.triu_indices(FORCE_SIZE * N)
    rng = np.random.default_rng(7)
    worst = 0.0
    for t, x0, q in _solve_inputs(table, gait, seed=3):
        disturbance = rng.normal(0.0, 2.0, 3) if variant == "disturbance" else None
        torque_map = mpc.torque_map(q) if variant == "torque rows" else None
        new = builder.build(table.horizon(t, mpc.step_s, N), x0, disturbance, torque_map)
        old = _c336c4d_build(_c336c4d_horizon(table, t, mpc.step_s, N), x0, mpc.params,
                             settings, disturbance, torque_map, mpc.torque_limit_nm)
        worst = max(
            worst,
            _assert_close("P", new.hessian[upper_triangle], old["hessian"][upper_triangle]),
            _assert_close("q", new.gradient, old["gradient"]),
            _assert_close("l", new.lower, old["lower"]),
            _assert_close("u", new.upper, old["upper"]),
            _assert_close("A's torque rows", new.torque_values, old["torque_values"]),
        )
    print(f"{name}, {variant}: largest relative difference {worst:.1e}")


@pytest.mark.parametrize("variant", ["default", "plain SRB", "torque rows"])
@pytest.mark.parametrize("name", ["periodic_D0.80", "start_D0.60"])
def test_the_corrections_are_c336c4ds(model, variant, name):
    """The MPC along a warm-started solve sequence against c336c4d's build on the same OSQP."""
    settings = _settings(variant)
    table, gait = _table(model, name)
    mpc = JumpingMpc(model, settings, RATE_HZ, N)
    torque_rows = settings.torque_limit.steps > 0
    solver = DenseQpSolver(
        constraint_matrix(N, settings.friction_coefficient, settings.torque_limit.steps),
        settings.osqp,
        variable_entries=torque_pattern(N, settings.torque_limit.steps),
    )
    warm_x = warm_y = None
    worst = 0.0
    for t, x0, q in _solve_inputs(table, gait, seed=11):
        result = mpc.solve_srb_state(table, t, x0, q)
        horizon = _c336c4d_horizon(table, t, mpc.step_s, N)
        torque_map = mpc.torque_map(q)
        old = _c336c4d_build(horizon, x0, mpc.params, settings,
                             torque_map=torque_map if torque_rows else None,
                             torque_limit_nm=mpc.torque_limit_nm)
        solution = solver.solve(
            old["hessian"], old["gradient"], old["lower"], old["upper"],
            warm_x=old["f_d"] if warm_x is None else warm_x, warm_y=warm_y,
            variable_values=old["torque_values"] if torque_rows else None,
        )
        assert solution.ok and result.ok
        assert (result.iterations, result.solver_status) == (
            solution.iterations, solution.solver_status
        )
        forces = project_to_bounds(solution.x, horizon["contact"],
                                   settings.friction_coefficient,
                                   settings.normal_force_min_n, settings.normal_force_max_n)
        warm_x = np.concatenate((forces[FORCE_SIZE:], forces[-FORCE_SIZE:]))
        warm_y = np.concatenate((solution.y[6:], solution.y[-6:]))
        correction = (forces[:FORCE_SIZE] - horizon["f_d"][0]) * np.repeat(
            horizon["contact"][0], 2
        )
        delta_tau = (torque_map @ correction if torque_rows
                     else model.joint_torques_from_forces(q, correction.reshape(2, 2)))
        np.testing.assert_allclose(result.delta_tau_nm, delta_tau, rtol=0.0,
                                   atol=DELTA_TAU_TOLERANCE_NM)
        np.testing.assert_allclose(result.predicted_forces_n.reshape(-1), forces, rtol=0.0,
                                   atol=1e-3)
        worst = max(worst, float(np.abs(result.delta_tau_nm - delta_tau).max()))
    print(f"{name}, {variant}: largest delta_tau difference {worst:.1e} N m")
