"""`a1-jump eval`: reproducible random courses, the Wilson interval, the tallies, a real run,
the success plot (drawn by the plot module, :mod:`a1_jump_bringup.bag_plot`)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import pytest

from a1_jump_bringup import bag_plot, eval_cli
from a1_jump_bringup.cli import main
from a1_jump_bringup.eval_cli import (
    failure_kinds,
    first_failed_jump,
    random_courses,
    report,
    wilson_interval,
)
from a1_robot.config_paths import CONFIG_DIR_ENV


def test_the_same_seed_draws_the_same_courses_within_the_ranges():
    one = random_courses(5, 7, 10, (0.6, 0.9), (-0.06, 0.05), (0.0, 2.0))
    two = random_courses(5, 7, 10, (0.6, 0.9), (-0.06, 0.05), (0.0, 2.0))
    assert one == two
    assert random_courses(5, 8, 10, (0.6, 0.9), (-0.06, 0.05), (0.0, 2.0)) != one
    for course in one:
        assert course.num_jumps == 10
        assert all(0.6 <= d <= 0.9 for d in course.distances_m)
        assert all(-0.06 <= h <= 0.05 for h in course.heights_m)
        assert 0.0 <= course.payload_kg <= 2.0
    assert len({c.name for c in one}) == 5


@pytest.mark.parametrize(("k", "n", "low", "high"), [
    (95, 100, 0.8883, 0.9785),   # published values of the Wilson score interval
    (0, 10, 0.0, 0.2775),
    (10, 10, 0.7225, 1.0),
])
def test_wilson_interval_matches_published_values(k, n, low, high):
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(low, abs=5e-4) and got[1] == pytest.approx(high, abs=5e-4)


def test_failures_are_tallied_by_kind_and_first_jump():
    reasons = ["jump 4: feet ['FR'] not on stone 5", "jump 6: body touched ['trunk']",
               "fallen: trunk at z = 0.1 m", "not standing on the last stone at the end (x)",
               "only 7 of 10 jumps started",
               "jump 5: a foot landed 58.0 mm from its foothold (the course's tolerance: 30.0 mm)",
               "something new"]
    assert failure_kinds(reasons) == ["foot off its stone", "body contact", "fallen",
                                      "not standing at the end", "jumps not started",
                                      "foot off its target", "other"]
    assert first_failed_jump(reasons) == 4
    assert first_failed_jump(["fallen: x"]) is None
    runs = [{"summary": {"success": False, "torque": {"max_asked_nm": 40.0,
                                                      "saturated_fraction": 0.01},
                         "lateral_drift_m": 0.02, "real_time_factor": 1.0},
             "reasons": reasons},
            {"summary": {"success": True, "torque": {"max_asked_nm": 35.0,
                                                     "saturated_fraction": 0.0},
                         "lateral_drift_m": 0.01, "real_time_factor": 2.0}, "reasons": []}]
    figures = report(runs)
    assert figures["successes"] == 1 and figures["success_rate"] == 0.5
    assert figures["failures_by_reason"]["fallen"] == 1
    assert figures["failures_by_first_jump"] == {"jump 4": 1}


def _run(success: bool, distance: float, height: float, payload: float) -> dict:
    return {"course": {"distances_m": [distance, distance + 0.1], "heights_m": [0.0, height],
                       "payload_kg": payload},
            "summary": {"success": success, "torque": {"max_asked_nm": 30.0,
                                                       "saturated_fraction": 0.0},
                        "lateral_drift_m": 0.0, "real_time_factor": 1.0},
            "reasons": [] if success else ["fallen: trunk at z = 0.1 m"]}


@pytest.mark.parametrize("spread", [True, False], ids=["ranges", "one-value"])
def test_the_plot_module_draws_the_success_plot_of_an_evaluation(tmp_path, spread):
    runs = [_run(i % 3 != 0, 0.6 + 0.03 * i * spread, -0.04 * spread * (i % 2), 0.5 * i * spread)
            for i in range(8)]
    path = bag_plot.plot_eval_success(report(runs), tmp_path / "success.png")
    assert path == tmp_path / "success.png"
    height, width = matplotlib.image.imread(path).shape[:2]
    assert (width, height) == (1200, 350)  # three panels, 12 x 3.5 in at 100 dpi


def test_eval_runs_a_course_and_writes_its_summary(tmp_path, capsys, monkeypatch):
    summary = tmp_path / "eval.json"
    plot = tmp_path / "eval.png"
    drawn = []
    draw = bag_plot.plot_eval_success

    def plot_module(figures: dict, path: Path) -> Path:  # a spy on the plot module
        drawn.append(path)
        return draw(figures, path)

    monkeypatch.setattr(bag_plot, "plot_eval_success", plot_module)
    assert main(["eval", "--random", "1", "--jumps", "1", "--seed", "3", "--state",
                 "ground-truth", "--workers", "1", "--no-progress", "--summary", str(summary),
                 "--plot", str(plot)]) == 0
    figures = json.loads(summary.read_text())
    assert figures["courses"] == 1
    (run,) = figures["runs"]
    assert run["summary"]["mode"] == "headless" and run["summary"]["jumps_planned"] == 1
    assert run["summary"]["success"] == (not run["reasons"])
    assert plot.stat().st_size > 1000
    assert drawn == [plot]  # eval's plot comes from the plot module
    assert "success" in capsys.readouterr().out


def test_eval_refuses_an_empty_range_with_exit_2(capsys):
    assert main(["eval", "--random", "1", "--distance-range", "0.9", "0.6"]) == 2
    assert "low above high" in capsys.readouterr().err
    assert math.isfinite(wilson_interval(0, 0)[1])


def test_a_bad_settings_directory_is_one_clear_error_before_any_worker_starts(tmp_path):
    # In a pool's initializer the same error killed each worker as it started and the pool
    # respawned them for ever: a subprocess with a timeout, so that a hang fails the test.
    entry = "from a1_jump_bringup.cli import main; raise SystemExit(main())"
    command = [sys.executable, "-c", entry, "eval", "--random", "4", "--workers", "2",
               "--no-progress"]
    environment = {**os.environ, CONFIG_DIR_ENV: str(tmp_path)}  # no robot.yaml there
    done = subprocess.run(command, env=environment, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert CONFIG_DIR_ENV in done.stderr and "Traceback" not in done.stderr


@pytest.mark.timeout(120)  # the pool this replaced waited for ever for a dead worker's result
def test_a_worker_that_dies_ends_the_evaluation_with_exit_1(monkeypatch, capsys):
    monkeypatch.setattr(eval_cli, "_run_course", _dies)
    assert main(["eval", "--random", "2", "--jumps", "1", "--workers", "2",
                 "--no-progress"]) == 1
    assert "a worker process died" in capsys.readouterr().err


def _dies(course):  # the worker function's stand-in (module level: the pool pickles it)
    os._exit(3)

