"""``a1-jump eval-compare BEFORE AFTER [...]``: evaluations of the same courses, course by course.

Two ``a1-jump eval --summary`` files of the same draw (same seed, ranges and count) differ by
the change between them. Their success rates alone hide how chaotic these runs are: a change of
0.1 mm in the start frame flipped 34 of 200 courses (20 gained, 14 lost). The fair test of a
change is paired: the courses it gained and lost, and the exact two-sided McNemar p-value (the
binomial test of the discordant courses against 1/2): how often a change with no effect would
move the success count at least this far. Courses are matched by name and checked to be the
same course (distances, heights, payload); mismatched files are refused, not compared. More
pairs (the same change on other seeds' draws) are also pooled: their discordant courses add up.
The test is SciPy's exact binomial test (``scipy.stats.binomtest``).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

from scipy.stats import binomtest

COURSE_FIELDS = ("distances_m", "heights_m", "payload_kg")
"""What makes two runs the same course, beside its name."""


class EvalCompareError(ValueError):
    """Two summaries that are not of the same courses, or not summaries (the message says why)."""


@dataclass(frozen=True)
class PairedComparison:
    """The courses of two evaluations, by outcome before and after."""

    courses: int
    gained: int
    """Failed before, succeeded after."""
    lost: int
    """Succeeded before, failed after."""
    successes_before: int
    successes_after: int
    p_value: float
    """Exact two-sided McNemar p-value of the discordant courses (1.0 with none)."""


def mcnemar_exact_p(gained: int, lost: int) -> float:
    """Return the exact two-sided McNemar p-value of ``gained`` against ``lost`` courses."""
    if gained < 0 or lost < 0:
        raise ValueError(f"counts must be >= 0, got {gained}, {lost}")
    if gained + lost == 0:
        return 1.0
    return float(binomtest(gained, gained + lost, 0.5).pvalue)


def _outcomes(summary: dict, source: str) -> dict[str, tuple[bool, dict]]:
    try:
        runs = summary["runs"]
        outcomes = {run["course"]["name"]: (bool(run["summary"]["success"]), run["course"])
                    for run in runs}
    except (KeyError, TypeError) as error:
        raise EvalCompareError(f"{source}: not an a1-jump eval summary (no {error})") from None
    if len(outcomes) != len(runs):
        raise EvalCompareError(f"{source}: a course name appears twice")
    return outcomes


def paired_comparison(before: dict, after: dict, sources: tuple[str, str] = ("before", "after")
                      ) -> PairedComparison:
    """Compare two ``a1-jump eval`` summaries (their JSON, parsed) course by course.

    Raises:
        EvalCompareError: not summaries, or not the same courses (names, or a course's
            distances, heights or payload).
    """
    first, second = _outcomes(before, sources[0]), _outcomes(after, sources[1])
    if first.keys() != second.keys():
        only = sorted(first.keys() ^ second.keys())
        raise EvalCompareError(f"not the same courses: {', '.join(only[:3])} in one only")
    for name, (_, course) in first.items():
        other = second[name][1]
        for field in COURSE_FIELDS:
            if course.get(field) != other.get(field):
                raise EvalCompareError(f"course {name}: {field} {course.get(field)} in "
                                       f"{sources[0]}, {other.get(field)} in {sources[1]}")
    gained = sum(1 for name, (ok, _) in first.items() if not ok and second[name][0])
    lost = sum(1 for name, (ok, _) in first.items() if ok and not second[name][0])
    return PairedComparison(
        courses=len(first), gained=gained, lost=lost,
        successes_before=sum(ok for ok, _ in first.values()),
        successes_after=sum(ok for ok, _ in second.values()),
        p_value=mcnemar_exact_p(gained, lost),
    )


def pooled(comparisons: list[PairedComparison]) -> PairedComparison:
    """Return the comparisons of several draws (other seeds) as one, its p-value recomputed."""
    gained = sum(c.gained for c in comparisons)
    lost = sum(c.lost for c in comparisons)
    return PairedComparison(
        courses=sum(c.courses for c in comparisons), gained=gained, lost=lost,
        successes_before=sum(c.successes_before for c in comparisons),
        successes_after=sum(c.successes_after for c in comparisons),
        p_value=mcnemar_exact_p(gained, lost),
    )


def format_comparison(comparison: PairedComparison) -> str:
    """Return the comparison's printed line."""
    return (f"{comparison.courses} courses: success {comparison.successes_before} -> "
            f"{comparison.successes_after}; gained {comparison.gained}, lost {comparison.lost} "
            f"(exact McNemar p = {comparison.p_value:.3f})")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("summaries", type=Path, nargs="+", metavar="BEFORE AFTER",
                        help="a1-jump eval --summary files in pairs of the same courses "
                             "(more pairs: other draws, also pooled)")


def run(args: argparse.Namespace) -> int:
    """Print each pair's comparison (and the pooled one); exit 0, or 2 for bad files."""
    paths = args.summaries
    if len(paths) % 2:
        print(f"a1-jump eval-compare: {len(paths)} files: give them in BEFORE AFTER pairs",
              file=sys.stderr)
        return 2
    pairs = list(zip(paths[::2], paths[1::2], strict=True))
    comparisons = []
    try:
        for before, after in pairs:
            summaries = [json.loads(path.read_text()) for path in (before, after)]
            comparisons.append(paired_comparison(*summaries, sources=(str(before), str(after))))
    except (OSError, json.JSONDecodeError, EvalCompareError) as error:
        print(f"a1-jump eval-compare: {error}", file=sys.stderr)
        return 2
    for (before, after), comparison in zip(pairs, comparisons, strict=True):
        print(f"{before} -> {after}: {format_comparison(comparison)}" if len(pairs) > 1
              else format_comparison(comparison))
    if len(pairs) > 1:
        print(f"pooled: {format_comparison(pooled(comparisons))}")
    return 0
