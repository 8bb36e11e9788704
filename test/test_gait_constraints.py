"""Every committed gait satisfies the constraints of eq. (2), re-checked from the file alone.

The checks use only the samples of each file and the planar model's numeric kinematics and
dynamics; none of the optimizer's code (its constraint functions or residuals) is used.
"""

import functools
import itertools
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from jump_planner.gait_file import load_gait
from jump_planner.trajopt import solve_accepted

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
GAIT_FILES = sorted(GAITS_DIR.glob("*.npz"))
LIBRARY_DISTANCES_M = (0.6, 0.7, 0.8, 0.9)
PHASE_ORDER = {
    "periodic": ("front_contact", "double_contact", "rear_contact", "flight"),
    "start": ("double_contact", "rear_contact", "flight"),
    "stop": ("front_contact", "double_contact"),
}
"""The documented phase sequences (gaits/README.md; paper section III for the periodic one)."""
CONTACTS_OF_PHASE = {
    (True, False): "front_contact",
    (True, True): "double_contact",
    (False, True): "rear_contact",
    (False, False): "flight",
}

POSITION_TOL_M = 1e-5
"""Solver tolerance (1e-6 on scaled constraints) with margin."""
DYNAMICS_TOL = 1e-3
"""Generalized-force residual (N, N m) of the discrete dynamics; IPOPT's is ~1e-7."""
LIMIT_TOL = 1e-5
MODEL = PlanarModel()


def files_of(*kinds):
    """The committed files of these kinds (tests are generated only where they apply)."""
    return [p for p in GAIT_FILES if p.name.split("_")[0] in kinds]


def by_name(files):
    return pytest.mark.parametrize("path", files, ids=[p.name for p in files])


@functools.cache
def load(path):
    return load_gait(path, MODEL)


@pytest.fixture(params=GAIT_FILES, ids=[p.name for p in GAIT_FILES])
def gait(request):
    return load(request.param)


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
    solver = gait.meta["solver"]
    strict = solver["options"]["constr_viol_tol"]
    assert strict == 1e-6
    assert solve_accepted(solver["status"], solver["max_constraint_violation"], strict)
    assert solver["max_constraint_violation"] <= strict


def contact_runs(gait):
    """The phases read from the contact array: [(name, first sample, number of samples)]."""
    runs = []
    for i, row in enumerate(map(tuple, gait.contact)):
        name = CONTACTS_OF_PHASE[row]
        if runs and runs[-1][0] == name:
            runs[-1][2] += 1
        else:
            runs.append([name, i, 1])
    return [tuple(r) for r in runs]


def test_phase_order_from_the_contact_array(gait):
    runs = contact_runs(gait)
    assert tuple(name for name, _, _ in runs) == PHASE_ORDER[gait.kind]
    # The meta's phases describe the same runs (durations in samples of sample_step_s).
    step = gait.meta["sample_step_s"]
    meta = [(p["name"], p["first_sample"], round(p["duration_s"] / step))
            for p in gait.meta["phases"]]
    last = runs[-1]
    assert meta[:-1] == runs[:-1]
    assert meta[-1] == (last[0], last[1], last[2] - 1)  # the last sample repeats the last interval


def test_phase_durations_are_the_settings(gait):
    # (meta settings are stored with sorted keys: the order is the phases list's, checked above)
    durations = gait.meta["settings"][f"{gait.kind}_phases_s"]
    assert sorted(durations) == sorted(PHASE_ORDER[gait.kind])
    for phase in gait.meta["phases"]:
        assert phase["duration_s"] == pytest.approx(durations[phase["name"]])


@by_name(files_of("periodic"))
def test_periodicity(path):
    gait = load(path)
    shift = np.zeros(7)
    shift[0] = gait.distance_m
    np.testing.assert_allclose(gait.q[-1] - gait.q[0], shift, atol=1e-6)
    np.testing.assert_allclose(gait.dq[-1], gait.dq[0], atol=1e-6)


STANCE = np.array([load_robot_config().stance_thigh_rad, load_robot_config().stance_calf_rad] * 2)


@by_name(files_of("start"))
def test_a_start_begins_standing_still(path):
    gait = load(path)
    np.testing.assert_allclose(gait.dq[0], 0.0, atol=1e-6)
    np.testing.assert_allclose(gait.q[0, 3:], STANCE, atol=1e-6)
    np.testing.assert_allclose(gait.q[0, 2], 0.0, atol=1e-6)


@by_name(files_of("stop"))
def test_a_stop_ends_standing_still_over_its_rest_knots(path):
    gait = load(path)
    idx, _ = knots(gait)
    rest = gait.meta["settings"]["rest_knots"]
    assert rest == 5
    np.testing.assert_allclose(gait.dq[idx[-rest:]], 0.0, atol=1e-6)
    np.testing.assert_allclose(gait.q[-1, 3:], STANCE, atol=1e-6)
    np.testing.assert_allclose(gait.q[-1, 2], 0.0, atol=1e-6)
    # ... and not before: it is still moving one knot earlier (the rest is not the whole stop).
    assert np.abs(gait.dq[idx[-rest - 2]]).max() > 1e-4


def test_start_and_stop_join_the_cycle():
    for d in LIBRARY_DISTANCES_M:
        cycle = load(GAITS_DIR / f"periodic_D{d:.2f}.npz")
        start = load(GAITS_DIR / f"start_D{d:.2f}.npz")
        stop = load(GAITS_DIR / f"stop_D{d:.2f}.npz")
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


@by_name(files_of("periodic", "start"))
def test_prelanding_configuration(path):
    gait = load(path)
    idx, _ = knots(gait)
    n = gait.meta["settings"]["prelanding_knots"]
    assert n == 10
    flight = next(p for p in gait.meta["phases"] if p["name"] == "flight")
    assert gait.meta["phases"][-1] is flight  # the flight ends the gait: its last knots are last
    np.testing.assert_allclose(gait.dq[idx[-n:], 3:], 0.0, atol=1e-6)


def test_limits(gait):
    p = MODEL.params
    assert np.all(gait.q[:, 3:] >= np.array(p.joint_lower_rad) - LIMIT_TOL)
    assert np.all(gait.q[:, 3:] <= np.array(p.joint_upper_rad) + LIMIT_TOL)
    assert np.abs(gait.dq[:, 3:]).max() <= 21.0 + LIMIT_TOL
    assert np.abs(gait.tau).max() <= 33.5 + LIMIT_TOL
    # planned within the settings' fraction of it (the feedback's headroom)
    fraction = gait.meta["settings"]["torque_limit_fraction"]
    assert 0.0 < fraction <= 1.0
    assert np.abs(gait.tau).max() <= fraction * 33.5 + LIMIT_TOL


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


def test_the_push_ramps_down_before_each_lift_off(gait):
    # the settings' liftoff_ramp_s: over its last knots before a lift-off a pair's normal force
    # falls linearly, so the push does not vanish within one knot
    ramp_s = gait.meta["settings"]["grf"]["liftoff_ramp_s"]
    step_s = gait.meta["settings"]["knot_step_s"]
    ramp = round(ramp_s / step_s)
    fz_max = gait.meta["normal_force_max_n"]
    for leg in range(2):
        on = gait.contact[:, leg]
        lift_offs = np.flatnonzero(on[:-1] & ~on[1:])  # last contact sample before a flight
        for last in lift_offs:
            for remaining in range(ramp):
                window = (gait.t > gait.t[last] - (remaining + 1) * step_s + 1e-9) & (
                    gait.t <= gait.t[last] - remaining * step_s + 1e-9) & on
                bound = fz_max * (remaining + 1) / (ramp + 1)
                assert np.all(gait.f[window, 2 * leg + 1] <= bound + 1e-4), (leg, remaining)


@by_name(files_of("periodic"))
def test_a_cycle_carries_the_weight(path):
    gait = load(path)
    # Periodic: no net vertical momentum change, so the mean vertical force equals m g.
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
        gaits = [load(GAITS_DIR / f"{kind}_D{d:.2f}.npz") for d in LIBRARY_DISTANCES_M]
        for g in gaits[1:]:
            assert g.num_samples == gaits[0].num_samples
            assert np.array_equal(g.contact, gaits[0].contact)
            assert g.meta["phases"] == gaits[0].meta["phases"]
