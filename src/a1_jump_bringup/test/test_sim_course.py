"""`a1-jump sim-course` (the simulator alone): builds a course and reports the stance hold."""

import pytest
import yaml

from a1_jump_bringup.cli import main
from a1_robot.config_paths import config_dir
from a1_robot.robot_config import load_robot_config


def test_sim_course_holds_on_case1(capsys):
    case1 = str(config_dir() / "courses" / "case1.yaml")
    assert main(["sim-course", "--course", case1, "--seconds", "1"]) == 0
    out = capsys.readouterr().out
    assert "course case1" in out and "10 jumps" in out
    assert "     10       7.380    0.000" in out  # the last stone: sum of Case I's distances
    assert "FR yes, FL yes, RR yes, RL yes" in out
    assert out.rstrip().endswith("HELD")


def test_sim_course_by_name_with_box(capsys):
    assert main(["sim-course", "--course", "experiment_box", "--seconds", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "front box 0.05 m" in out
    assert "experiment_box.yaml): 1 jump\n" in out  # one jump, not "1 jumps"


def test_sim_course_fails_when_the_stance_is_not_held(tmp_path, capsys):
    # An almost limp PD: the nominal robot's feed-forward alone cannot carry an unknown 5 kg.
    raw = yaml.safe_load((config_dir() / "robot.yaml").read_text())
    raw["standing_pd"]["kp_nm_per_rad"] = [0.01, 0.01, 0.01]
    weak = tmp_path / "weak_robot.yaml"
    weak.write_text(yaml.safe_dump(raw))
    heavy = tmp_path / "heavy.yaml"
    heavy.write_text("distances_m: [0.7]\npayload_kg: 5.0\n")
    argv = ["sim-course", "--course", str(heavy), "--seconds", "1", "--robot-config", str(weak)]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert out.rstrip().endswith("FAILED")
    assert f"designed {load_robot_config().stance_trunk_height_m():.4f} m" in out  # the reference


def test_sim_course_bad_inputs_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("distances_m: [0.7, -1]\n")
    assert main(["sim-course", "--course", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: key 'distances_m[1]': must be > 0.0, got -1.0" in err


@pytest.mark.parametrize("seconds", ["0", "-1", "nan", "inf", "two"])
def test_sim_course_needs_a_positive_duration(capsys, seconds):
    # Holding for no time would print HELD without simulating a step.
    with pytest.raises(SystemExit) as info:
        main(["sim-course", "--course", "case1", "--seconds", seconds])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --seconds: '{seconds}' is not a duration (a finite number of s > 0)" in err
