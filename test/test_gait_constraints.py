"""Every committed gait satisfies the constraints of eq. (2), re-checked from the file alone.

The checks use only the samples of each file and the planar model's numeric kinematics and
dynamics; none of the optimizer's code (its constraint functions or residuals) is used.
"""

import itertools
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from jump_planner.gait_file import load_gait

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
GAIT_FILES = sorted(GAITS_DIR.glob("*.npz"))
LIBRARY_DISTANCES_M = (0.6, 0.7, 0.8, 0.9)

POSITION_TOL_M = 1e-5
"""Solver tolerance (1e-6 on scaled constraints) with margin."""
DYNAMICS_TOL = 1e-3
"""Generalized-force residual (N, N m) of the discrete dynamics; IPOPT's is ~1e-7."""
LIMIT_TOL = 1e-5
MODEL = PlanarModel()


@pytest.fixture(scope="module", params=GAIT_FILES, ids=[p.name for p in GAIT_FILES])
def gait(request):
    return load_gait(request.param, MODEL)


def knots(gait):
    """Samples at the knot times: indices of knots, and held contacts at each knot."""
    per = round(gait.meta["knot_step_s"] / gait.meta["sample_step_s"])
    idx = np.arange(0, gait.num_samples, per)
    held = np.zeros((len(idx), 2), dtype=bool)
    held[:-1] |= gait.contact[idx[:-1]]
    held[1:] |= gait.contact[idx[:-1]]
    return idx, held


def test_library_is_complete():
    names = {p.name for p in GAIT_FILES}
    for d in LIBRARY_DISTANCES_M:
        for kind in ("periodic", "start", "stop"):
            assert f"{kind}_D{d:.2f}.npz" in names
    assert (GAITS_DIR / "trajopt.yaml").is_file()


def test_sampled_for_the_1khz_controller(gait):
    assert gait.meta["sample_step_s"] == pytest.approx(0.001)
    assert np.allclose(np.diff(gait.t), 0.001)


def test_solver_converged(gait):
    assert gait.meta["solver"]["status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def test_periodicity(gait):
    if gait.kind != "periodic":
        pytest.skip("periodic gaits only")
    shift = np.zeros(7)
    shift[0] = gait.distance_m
    np.testing.assert_allclose(gait.q[-1] - gait.q[0], shift, atol=1e-6)
    np.testing.assert_allclose(gait.dq[-1], gait.dq[0], atol=1e-6)


def test_boundary_states(gait):
    robot = load_robot_config()
    stance = np.array([robot.stance_thigh_rad, robot.stance_calf_rad] * 2)
    if gait.kind == "start":
        np.testing.assert_allclose(gait.dq[0], 0.0, atol=1e-6)
        np.testing.assert_allclose(gait.q[0, 3:], stance, atol=1e-6)
        np.testing.assert_allclose(gait.q[0, 2], 0.0, atol=1e-6)
    if gait.kind == "stop":
        np.testing.assert_allclose(gait.dq[-1], 0.0, atol=1e-6)
        np.testing.assert_allclose(gait.q[-1, 3:], stance, atol=1e-6)


def test_start_and_stop_join_the_cycle():
    for d in LIBRARY_DISTANCES_M:
        cycle = load_gait(GAITS_DIR / f"periodic_D{d:.2f}.npz", MODEL)
        start = load_gait(GAITS_DIR / f"start_D{d:.2f}.npz", MODEL)
        stop = load_gait(GAITS_DIR / f"stop_D{d:.2f}.npz", MODEL)
        landing = cycle.q[0].copy()
        landing[0] += d
        np.testing.assert_allclose(start.q[-1], landing, atol=1e-6)
        np.testing.assert_allclose(start.dq[-1], cycle.dq[0], atol=1e-6)
        np.testing.assert_allclose(stop.q[0], cycle.q[0], atol=1e-6)
        np.testing.assert_allclose(stop.dq[0], cycle.dq[0], atol=1e-6)


def test_feet_at_footholds_in_contact_and_above_the_stones(gait):
    idx, held = knots(gait)
    radius = MODEL.params.foot_radius_m
    footholds = np.array(gait.meta["footholds_m"])
    span = load_robot_config().foot_span_m
    np.testing.assert_allclose(footholds, [[0.0, radius], [-span, radius]])
    for n, i in enumerate(idx):
        feet = MODEL.foot_positions(gait.q[i])
        for leg in range(2):
            if held[n, leg]:
                np.testing.assert_allclose(feet[leg], footholds[leg], atol=POSITION_TOL_M)
    # Never below the stone top: foot centres at least one radius above it, at every sample
    # (between knots the samples interpolate joint angles, so allow 1 mm there).
    lowest = min(MODEL.foot_positions(q)[:, 1].min() for q in gait.q)
    assert lowest >= radius - 1e-3
    lowest_knot = min(MODEL.foot_positions(gait.q[i])[:, 1].min() for i in idx)
    assert lowest_knot >= radius - POSITION_TOL_M


def test_discrete_dynamics_hold(gait):
    idx, _ = knots(gait)
    h = gait.meta["knot_step_s"]
    worst = 0.0
    for a, b in itertools.pairwise(idx):
        acc = (gait.dq[b] - gait.dq[a]) / h
        res = MODEL.dynamics_residual(gait.q[a], gait.dq[a], acc, gait.tau[a],
                                      gait.f[a].reshape(2, 2))
        worst = max(worst, float(np.abs(res).max()))
        np.testing.assert_allclose(gait.q[b], gait.q[a] + h * gait.dq[b], atol=1e-6)
    assert worst < DYNAMICS_TOL


def test_prelanding_configuration(gait):
    if gait.kind == "stop":
        pytest.skip("a stop has no flight")
    idx, _ = knots(gait)
    n = gait.meta["settings"]["prelanding_knots"]
    assert n == 10
    np.testing.assert_allclose(gait.dq[idx[-n:], 3:], 0.0, atol=1e-6)


def test_limits(gait):
    p = MODEL.params
    assert np.all(gait.q[:, 3:] >= np.array(p.joint_lower_rad) - LIMIT_TOL)
    assert np.all(gait.q[:, 3:] <= np.array(p.joint_upper_rad) + LIMIT_TOL)
    assert np.abs(gait.dq[:, 3:]).max() <= 21.0 + LIMIT_TOL
    assert np.abs(gait.tau).max() <= 33.5 + LIMIT_TOL


def test_ground_forces(gait):
    mu = 0.6
    assert gait.meta["friction_coefficient"] == mu
    fz_max = gait.meta["normal_force_max_n"]
    for leg in range(2):
        fx, fz = gait.f[:, 2 * leg], gait.f[:, 2 * leg + 1]
        on = gait.contact[:, leg]
        np.testing.assert_allclose(gait.f[~on, 2 * leg : 2 * leg + 2], 0.0, atol=1e-6)
        assert np.all(fz >= -1e-6)
        assert np.all(fz <= fz_max + 1e-4)
        assert np.all(np.abs(fx) <= mu * fz + 1e-4)
    # The weight is carried: the mean vertical force over the gait equals m g for a cycle.
    if gait.kind == "periodic":
        mean_fz = (gait.f[:-1, 1] + gait.f[:-1, 3]).mean()
        assert mean_fz == pytest.approx(MODEL.total_mass_kg * 9.81, rel=0.02)


def test_geometric_constraints(gait):
    settings = gait.meta["settings"]["geometry"]
    idx, _ = knots(gait)
    for i in idx:
        q = gait.q[i]
        assert MODEL.trunk_corners(q)[:, 1].min() >= settings["trunk_clearance_m"] - LIMIT_TOL
        assert MODEL.knee_positions(q)[:, 1].min() >= settings["knee_clearance_m"] - LIMIT_TOL
        body = np.concatenate(([0.0, 0.0, 0.0], q[3:]))
        feet, knees_b = MODEL.foot_positions(body), MODEL.knee_positions(body)
        assert feet[0, 0] - feet[1, 0] >= settings["leg_separation_m"] - LIMIT_TOL
        assert knees_b[0, 0] - knees_b[1, 0] >= settings["leg_separation_m"] - LIMIT_TOL
        assert feet[:, 1].max() <= -settings["foot_below_trunk_m"] + LIMIT_TOL


def test_same_structure_across_the_library():
    for kind in ("periodic", "start", "stop"):
        gaits = [load_gait(GAITS_DIR / f"{kind}_D{d:.2f}.npz", MODEL) for d in LIBRARY_DISTANCES_M]
        for g in gaits[1:]:
            assert g.num_samples == gaits[0].num_samples
            assert np.array_equal(g.contact, gaits[0].contact)
            assert g.meta["phases"] == gaits[0].meta["phases"]
