"""One small solve end to end (about a second), the failure path, and the settings loader."""

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from jump_planner import trajopt_cli
from jump_planner.gait_file import load_gait, validate_gait
from jump_planner.jump_problem import ballistic_guess, periodic_problem
from jump_planner.library_builder import solve_distance
from jump_planner.trajopt import (
    JumpTrajectoryOptimizer,
    TrajoptFailedError,
    _liftoff_ramp,
    solve_accepted,
)
from jump_planner.trajopt_settings import (
    TrajoptSettingsError,
    default_trajopt_config_path,
    load_trajopt_settings,
)

MODEL = PlanarModel()
ROBOT = load_robot_config()


def settings_with(tmp_path, edit):
    raw = yaml.safe_load(default_trajopt_config_path().read_text())
    edit(raw)
    path = tmp_path / "trajopt.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def test_periodic_solve_from_the_ballistic_guess():
    settings = load_trajopt_settings()
    (solved,) = solve_distance(0.65, settings, MODEL, ROBOT, ("periodic",), print_level=0)
    assert solved.report.success
    assert solved.report.max_constraint_violation < 1e-5
    validate_gait(solved.gait, MODEL)
    gait = solved.gait
    assert gait.q[-1, 0] - gait.q[0, 0] == pytest.approx(0.65, abs=1e-6)
    np.testing.assert_allclose(gait.dq[-1], gait.dq[0], atol=1e-6)
    # Its cost lies between the neighbouring library gaits' (the cost grows with D).
    costs = [load_gait(Path(__file__).resolve().parents[3] / "gaits" / f"periodic_D{d:.2f}.npz",
                       MODEL).meta["solver"]["cost"] for d in (0.6, 0.7)]
    assert costs[0] < solved.report.cost < costs[1]


def test_ipopt_failure_raises_naming_the_status(tmp_path):
    path = settings_with(tmp_path, lambda raw: raw["ipopt"].update(max_iter=3))
    settings = load_trajopt_settings(path)
    problem = periodic_problem(0.7, settings, ROBOT, MODEL)
    optimizer = JumpTrajectoryOptimizer(problem, settings, MODEL)
    q, f = ballistic_guess(problem, MODEL, ROBOT)
    with pytest.raises(TrajoptFailedError, match="Maximum_Iterations_Exceeded") as info:
        optimizer.solve(optimizer.pack_guess(q, None, None, f), print_level=0)
    assert "D = 0.7 m" in str(info.value)
    assert info.value.status == "Maximum_Iterations_Exceeded"


IPOPT_BANNER = "This program contains Ipopt"


def test_the_acceptable_level_needs_the_strict_constraint_tolerance(tmp_path):
    # One "acceptable" iterate ends the solve at the (infeasible) first iterate.
    loose = dict(acceptable_iter=1, acceptable_tol=1e20, acceptable_constr_viol_tol=1e20,
                 acceptable_dual_inf_tol=1e20, acceptable_compl_inf_tol=1e20)
    settings = load_trajopt_settings(settings_with(tmp_path,
                                                   lambda raw: raw["ipopt"].update(loose)))
    problem = periodic_problem(0.7, settings, ROBOT, MODEL)
    optimizer = JumpTrajectoryOptimizer(problem, settings, MODEL)
    q, f = ballistic_guess(problem, MODEL, ROBOT)
    with pytest.raises(TrajoptFailedError, match="above constr_viol_tol 1e-06") as info:
        optimizer.solve(optimizer.pack_guess(q, None, None, f), print_level=0)
    assert info.value.status == "Solved_To_Acceptable_Level"
    assert solve_accepted("Solved_To_Acceptable_Level", 5e-7, 1e-6)
    assert not solve_accepted("Solved_To_Acceptable_Level", 2e-6, 1e-6)
    assert solve_accepted("Solve_Succeeded", 5e-7, 1e-6)
    assert not solve_accepted("Infeasible_Problem_Detected", 0.0, 1e-6)


def cli(*args):
    cmd = [sys.executable, "-m", "a1_jump_bringup.cli", "trajopt", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180)


def test_cli_writes_gaits_and_reports_failures(tmp_path):
    out = tmp_path / "gaits"
    args = ("--distance", "0.65", "--kinds", "periodic", "--out", out)
    done = cli(*args)
    assert done.returncode == 0, done.stderr
    assert "inf_pr" in done.stdout  # IPOPT's iteration table: progress is shown
    assert "periodic D = 0.65 m: Solve_Succeeded" in done.stdout
    load_gait(out / "periodic_D0.65.npz", MODEL)
    bad = settings_with(tmp_path, lambda raw: raw["ipopt"].update(max_iter=2))
    done = cli(*args, "--quiet", "--config", bad)
    assert done.returncode == 1
    assert "IPOPT failed on the periodic jump of D = 0.65 m" in done.stderr
    assert IPOPT_BANNER not in done.stdout and "inf_pr" not in done.stdout  # --quiet is quiet


def test_cli_quiet_prints_only_the_summary(tmp_path):
    done = cli("--distance", "0.65", "--kinds", "periodic", "--out", tmp_path, "--quiet")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 2, done.stdout
    assert lines[0].startswith("periodic D = 0.65 m: Solve_Succeeded")
    assert lines[1] == f"wrote {tmp_path / 'periodic_D0.65.npz'}"


def test_cli_bad_config_is_one_line_and_status_2(tmp_path):
    bad = settings_with(tmp_path, lambda raw: raw["grf"].update(friction_coefficient=-1.0))
    done = cli("--distance", "0.65", "--out", tmp_path / "out", "--config", bad)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert str(bad) in done.stderr and "friction_coefficient" in done.stderr
    missing = cli("--distance", "0.65", "--out", tmp_path / "out", "--config",
                  tmp_path / "none.yaml")
    assert missing.returncode == 2 and len(missing.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("distance", ["-1", "0", "nan", "inf"])
def test_cli_refuses_a_distance_that_is_not_positive_and_finite(tmp_path, distance):
    done = cli("--distance", "0.7", distance, "--out", tmp_path / "out", "--quiet")
    assert done.returncode == 2
    assert f"argument --distance: '{distance}' is not a jump distance" in done.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("distance", [-1.0, 0.0, float("nan"), float("inf")])
def test_solve_distance_refuses_a_distance_that_is_not_positive_and_finite(distance):
    with pytest.raises(ValueError, match="a jump distance must be a finite number > 0 m"):
        solve_distance(distance, load_trajopt_settings(), MODEL, ROBOT, ("periodic",), 0)


def test_cli_library_writes_nothing_when_one_gait_fails(tmp_path):
    # 0.65 m solves in ~20 iterations; 2.5 m cannot within 40: the library must stay untouched.
    def edit(raw):
        raw["library_distances_m"] = [0.65, 2.5]
        raw["ipopt"]["max_iter"] = 40

    config = settings_with(tmp_path, edit)
    out = tmp_path / "gaits"
    out.mkdir()
    (out / "periodic_D0.60.npz").write_bytes(b"old library")
    done = cli("--library", "--kinds", "periodic", "--out", out, "--config", config, "--quiet")
    assert done.returncode == 1
    assert "periodic D = 0.65 m: Solve_Succeeded" in done.stdout
    assert "D = 2.5 m" in done.stderr and "nothing written" in done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["periodic_D0.60.npz"]
    assert (out / "periodic_D0.60.npz").read_bytes() == b"old library"


def test_cli_library_removes_the_gaits_of_distances_no_longer_listed(tmp_path):
    config = settings_with(tmp_path, lambda raw: raw.update(library_distances_m=[0.65]))
    out = tmp_path / "gaits"
    out.mkdir()
    for name in ("periodic_D0.60.npz", "start_D0.60.npz", "notes.npz"):
        (out / name).write_bytes(b"old library")
    done = cli("--library", "--kinds", "periodic", "--out", out, "--config", config, "--quiet")
    assert done.returncode == 0, done.stderr
    assert f"removed {out / 'periodic_D0.60.npz'}" in done.stdout
    # Only the regenerated kind's stale file goes; other kinds and other files stay.
    assert sorted(p.name for p in out.iterdir()) == [
        "notes.npz", "periodic_D0.65.npz", "start_D0.60.npz", "trajopt.yaml",
    ]


def test_probe_solves_each_distance_once(tmp_path, monkeypatch, capsys):
    # The upward search from above the library meets the probe distances: they are not re-solved.
    def edit(raw):
        raw["library_distances_m"] = [0.6]
        raw["probe_distances_m"] = [0.65, 0.7]

    monkeypatch.setattr(trajopt_cli, "PROBE_MAX_M", 0.7)
    parser = argparse.ArgumentParser()
    trajopt_cli.add_arguments(parser)
    args = parser.parse_args(["--probe", "--quiet", "--config", str(settings_with(tmp_path, edit))])
    assert trajopt_cli.run(args) == 0
    lines = capsys.readouterr().out.splitlines()
    solved = [line.split(":")[0].split() for line in lines if line.startswith("periodic")]
    assert solved == [["periodic", "D", "=", "0.65", "m"], ["periodic", "D", "=", "0.70", "m"]]
    assert lines[-1] == "largest feasible periodic D found: 0.70 m"


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda raw: raw.pop("cost"), "'cost': missing"),
        (lambda raw: raw["cost"].pop("torque_weight"), "'cost.torque_weight': missing"),
        # Every level is checked, not only the top: a misspelt key is never ignored.
        (lambda raw: raw["geometry"].update(knee_clearence_m=0.03),
         r"'geometry\.knee_clearence_m': unknown key \(known: trunk_clearance_m, "),
        (lambda raw: raw["grf"].update(normal_min_n=600.0), r"must be > grf\.normal_min_n"),
        (lambda raw: raw.update(rest_knots=5.0), "'rest_knots': must be an integer, got 5.0"),
        (lambda raw: raw["periodic_phases_s"].update(hop=0.1), "'periodic_phases_s.hop': unknown"),
        (lambda raw: raw.update(ipopt=[1]), "'ipopt': must be a mapping"),
        (lambda raw: raw.update(knot_step_s=-0.01), "knot_step_s"),
        (lambda raw: raw["periodic_phases_s"].update(flight=0.0333), "not a multiple"),
        (lambda raw: raw["periodic_phases_s"].update(flight=0.04), "needs more than 10 knots"),
        (lambda raw: raw["periodic_phases_s"].pop("double_contact"), "in this order"),
        (lambda raw: raw.update(extra=1), "'extra': unknown key"),
        (lambda raw: raw.update(sample_step_s=0.003), "multiple of it"),
        (lambda raw: raw["grf"].update(friction_coefficient=0.0), "friction_coefficient"),
        (lambda raw: raw.update(library_distances_m=[0.7, float("inf")]),
         r"'library_distances_m\[1\]': must be a finite number, got inf"),
        (lambda raw: raw.update(probe_distances_m=[0.0]), r"'probe_distances_m\[0\]': must be >"),
        (lambda raw: raw.update(torque_limit_fraction=0.0), "torque_limit_fraction"),
        (lambda raw: raw.update(torque_limit_fraction=1.2), "of the URDF's limit"),
        (lambda raw: raw.pop("torque_limit_fraction"), "torque_limit_fraction"),
    ],
)
def test_bad_settings_name_the_key(tmp_path, edit, message):
    path = settings_with(tmp_path, edit)
    with pytest.raises(TrajoptSettingsError, match=message) as info:
        load_trajopt_settings(path)
    assert str(path) in str(info.value)


def test_a_settings_key_given_twice_is_refused_naming_file_key_and_line(tmp_path):
    path = tmp_path / "trajopt.yaml"
    text = default_trajopt_config_path().read_text()
    path.write_text(text + "knot_step_s: 0.02\n")
    with pytest.raises(TrajoptSettingsError) as info:
        load_trajopt_settings(path)
    lines = text.splitlines()
    first = next(n for n, line in enumerate(lines, 1) if line.startswith("knot_step_s:"))
    assert str(info.value) == (f"{path}: cannot read trajopt config: line {len(lines) + 1}: key "
                               f"'knot_step_s' given twice (first at line {first})")


def test_the_lift_off_ramp_lowers_the_force_bound_over_the_last_intervals():
    contact = np.array([True] * 6 + [False] * 3 + [True] * 2)
    fractions = [_liftoff_ramp(contact, k, 3) for k in range(6)]
    np.testing.assert_allclose(fractions, [1.0, 1.0, 1.0, 0.75, 0.5, 0.25])
    assert _liftoff_ramp(contact, 9, 3) == 1.0  # the last interval: no lift-off follows it
    assert [_liftoff_ramp(contact, k, 0) for k in range(6)] == [1.0] * 6  # 0: off


def test_a_solve_with_the_lift_off_ramp_eases_each_push_off(tmp_path):
    path = settings_with(tmp_path, lambda raw: raw["grf"].update(liftoff_ramp_s=0.015))
    settings = load_trajopt_settings(path)
    (solved,) = solve_distance(0.65, settings, MODEL, ROBOT, ("periodic",), print_level=0)
    assert solved.report.success
    gait = solved.gait
    fz_max = settings.normal_force_max_n
    for leg in range(2):
        on = gait.contact[:, leg]
        last = int(np.flatnonzero(on[:-1] & ~on[1:])[0])  # the last contact sample
        # the last knot interval (5 samples) at most a quarter of the bound, the one before half
        assert np.all(gait.f[last - 4 : last + 1, 2 * leg + 1] <= fz_max / 4 + 1e-3)
        assert np.all(gait.f[last - 9 : last - 4, 2 * leg + 1] <= fz_max / 2 + 1e-3)
