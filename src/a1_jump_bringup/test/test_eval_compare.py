"""`a1-jump eval-compare`: the paired comparison of two evaluations, its p-value, its refusals."""

import json

import pytest

from a1_jump_bringup.cli import main
from a1_jump_bringup.eval_compare import (
    EvalCompareError,
    format_comparison,
    mcnemar_exact_p,
    paired_comparison,
)


def summary(outcomes, heights=(0.0, 0.0)):
    return {"runs": [
        {"course": {"name": f"random-s1-{i:03d}", "distances_m": [0.7, 0.8],
                    "heights_m": list(heights), "payload_kg": 0.0},
         "summary": {"success": ok}, "reasons": []}
        for i, ok in enumerate(outcomes)]}


@pytest.mark.parametrize(("gained", "lost", "p"), [
    (0, 0, 1.0),
    (5, 0, 2 / 32),  # all five discordant courses one way: 2 * (1/2)^5
    (6, 14, 2 * 60460 / 2**20),  # 2 P(X <= 6), X ~ B(20, 1/2): (1+20+190+1140+4845+15504+38760)
    (14, 6, 2 * 60460 / 2**20),
    (10, 10, 1.0),
])
def test_the_exact_mcnemar_p_value(gained, lost, p):
    assert mcnemar_exact_p(gained, lost) == pytest.approx(p, rel=1e-12)


def test_courses_are_compared_one_by_one():
    before = summary([True, True, False, False, True])
    after = summary([True, False, True, True, True])
    comparison = paired_comparison(before, after)
    assert (comparison.courses, comparison.gained, comparison.lost) == (5, 2, 1)
    assert (comparison.successes_before, comparison.successes_after) == (3, 4)
    assert comparison.p_value == pytest.approx(1.0)
    assert "gained 2, lost 1" in format_comparison(comparison)


@pytest.mark.parametrize(("after", "message"), [
    (summary([True, True, True]), "not the same courses: random-s1-002"),
    (summary([True, True], heights=(0.0, 0.05)), "course random-s1-000: heights_m"),
    ({"courses": 2}, "not an a1-jump eval summary"),
])
def test_summaries_of_other_courses_are_refused(after, message):
    with pytest.raises(EvalCompareError, match=message):
        paired_comparison(summary([True, False]), after)


def test_the_command_prints_the_comparison_and_refuses_a_bad_file(tmp_path, capsys):
    before, after, broken = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    before.write_text(json.dumps(summary([False] * 6)))
    after.write_text(json.dumps(summary([True] * 6)))
    broken.write_text("{")
    assert main(["eval-compare", str(before), str(after)]) == 0
    assert "6 courses: success 0 -> 6; gained 6, lost 0 (exact McNemar p = 0.031)" in (
        capsys.readouterr().out)
    assert main(["eval-compare", str(before), str(broken)]) == 2
    assert "a1-jump eval-compare:" in capsys.readouterr().err


def test_pairs_of_draws_are_also_pooled(tmp_path, capsys):
    files = []
    for name, outcomes in (("a1", [False] * 3), ("b1", [True] * 3), ("a2", [False, True]),
                           ("b2", [True, True])):
        files.append(tmp_path / f"{name}.json")
        files[-1].write_text(json.dumps(summary(outcomes)))
    assert main(["eval-compare", *map(str, files)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3 and lines[0].endswith("gained 3, lost 0 (exact McNemar p = 0.250)")
    assert lines[2] == ("pooled: 5 courses: success 1 -> 5; gained 4, lost 0 "
                        "(exact McNemar p = 0.125)")
    assert main(["eval-compare", *map(str, files[:3])]) == 2  # not in pairs
    assert "BEFORE AFTER pairs" in capsys.readouterr().err
