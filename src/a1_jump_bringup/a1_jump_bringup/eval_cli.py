"""``a1-jump eval``: the success rate over random courses, headless, in parallel.

``a1-jump eval --random N --seed S [--distance-range A B] [--height-range A B]
[--payload-range A B] [--jumps J] [--state estimator|ground-truth] [--no-mpc] [--workers K]
[--summary FILE] [--plot FILE]`` draws N courses of J jumps (default 10) from one seeded
generator (the same seed gives the same courses on any machine: numpy's PCG64), runs each in the
headless harness (:mod:`a1_jump_bringup.harness`, the node graph's cores), one process per core
by default, with a progress bar, and prints:

- the success rate with its 95 % Wilson score interval;
- the failures tallied by reason (fallen, a foot off its stone, a body contact, not standing at
  the end, ...) and by the first jump that failed;
- the figures of the successful and the failed runs (torque, drift, real-time factor).

``--summary FILE`` writes all of it with every course's parameters and summary (the contract of
:func:`a1_jump_bringup.run_report.run_summary`); ``--plot FILE`` a PNG of success against
distance, height and payload (:func:`a1_jump_bringup.bag_plot.plot_eval_success`, with the
run plots). The state defaults to the estimator, what the robot has, with the
simulated motion capture sim_node publishes (``--no-mocap``: proprioception alone).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import re
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
from scipy.stats import binomtest

from a1_jump_bringup.harness_cli import CONFIG_ERRORS, harness_inputs, positive_int, seed
from a1_robot.course import Course, CourseError, course_from_mapping

CONFIDENCE_LEVEL = 0.95
"""The success rate's interval: two-sided 95 %."""
DEFAULT_JUMPS = 10


def wilson_interval(successes: int, trials: int) -> tuple[float, float]:
    """Return the 95 % Wilson score interval of a success rate (``(0, 1)`` without trials).

    SciPy's (``binomtest(...).proportion_ci(method="wilson")``, no continuity correction).
    """
    if trials == 0:
        return 0.0, 1.0
    interval = binomtest(successes, trials).proportion_ci(CONFIDENCE_LEVEL, method="wilson")
    return float(interval.low), float(interval.high)


def random_courses(
    count: int,
    seed: int,
    jumps: int,
    distance_range_m: tuple[float, float],
    height_range_m: tuple[float, float],
    payload_range_kg: tuple[float, float],
) -> list[Course]:
    """Draw ``count`` courses from one generator seeded ``seed`` (uniform in each range).

    Distances and heights are rounded to the millimetre, payloads to 10 g, so a course file
    written from them describes the same course.

    Raises:
        CourseError: a range the course validation refuses (e.g. a payload above 5 kg).
    """
    rng = np.random.default_rng(seed)
    courses = []
    for index in range(count):
        distances = rng.uniform(*distance_range_m, jumps).round(3)
        heights = rng.uniform(*height_range_m, jumps).round(3)
        payload = round(float(rng.uniform(*payload_range_kg)), 2)
        courses.append(course_from_mapping(
            {"distances_m": distances.tolist(), "heights_m": heights.tolist(),
             "payload_kg": payload}, f"random seed {seed} #{index}",
            default_name=f"random-s{seed}-{index:03d}"))
    return courses


_REASONS = (
    ("fallen", re.compile(r"^fallen")),
    ("fault", re.compile(r"^fault")),
    ("foot off its stone", re.compile(r"^jump \d+: feet")),
    ("foot off its target", re.compile(r"^jump \d+: a foot landed")),
    ("body contact", re.compile(r"^jump \d+: body touched")),
    ("jumps not started", re.compile(r"^only \d+ of")),
    ("not standing at the end", re.compile(r"^not standing")),
)


def failure_kinds(reasons: list[str]) -> list[str]:
    """Return the kind of each failure reason (:data:`_REASONS`; ``other`` if none fits)."""
    return [next((kind for kind, pattern in _REASONS if pattern.match(r)), "other")
            for r in reasons]


def first_failed_jump(reasons: list[str]) -> int | None:
    """Return the lowest jump index a reason names, or ``None``."""
    jumps = [int(m.group(1)) for r in reasons if (m := re.match(r"^jump (\d+):", r))]
    return min(jumps) if jumps else None


class EvalInputError(ValueError):
    """A settings file, the gait library or a directory the evaluation cannot start from."""


_WORKER: dict = {}
"""What every course's harness is built from, loaded once in the parent (workers fork it)."""


def _run_course(course: Course) -> dict:
    from a1_jump_bringup.harness import LockstepHarness, summary_of

    result = LockstepHarness(course, **_WORKER).run()
    return {
        "course": {"name": course.name, "distances_m": list(course.distances_m),
                   "heights_m": list(course.heights_m), "payload_kg": course.payload_kg},
        "summary": summary_of(result),
        "reasons": list(result.failure_reasons),
    }


def evaluate(courses: list[Course], use_mpc: bool, state: str, workers: int,
             progress: bool = True, mocap: bool = True) -> list[dict]:
    """Run every course headless in ``workers`` processes; returns the runs in course order.

    An error inside a course (or Ctrl-C) cancels the courses not started; those running finish
    first (the executor has no way to stop them).

    Raises:
        EvalInputError: a bad settings file or gait library, before any course runs.
        concurrent.futures.process.BrokenProcessPool: a worker process died (it is not
            waited for).
    """
    try:  # in the parent, before any fork: in a pool's initializer a bad file killed each
        # worker as it started, and the pool, respawning them, waited for ever
        _WORKER.update(harness_inputs(use_mpc, state, mocap))
    except CONFIG_ERRORS as error:
        raise EvalInputError(str(error)) from error
    if workers <= 1:
        return list(_progress(map(_run_course, courses), len(courses), progress))
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        try:
            return list(_progress(pool.map(_run_course, courses), len(courses), progress))
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _progress(iterator, total: int, enabled: bool):  # noqa: ANN001, ANN202 - an iterator
    if not enabled:
        return iterator
    from tqdm import tqdm

    return tqdm(iterator, total=total, desc="courses", unit="course", file=sys.stderr)


def report(runs: list[dict]) -> dict:
    """Return the evaluation's figures: rate, interval, tallies, per-course summaries."""
    successes = sum(run["summary"]["success"] for run in runs)
    low, high = wilson_interval(successes, len(runs))
    by_reason: Counter[str] = Counter()
    by_jump: Counter[str] = Counter()
    for run in runs:
        if run["summary"]["success"]:
            continue
        by_reason.update(set(failure_kinds(run["reasons"])))
        jump = first_failed_jump(run["reasons"])
        by_jump["none named" if jump is None else f"jump {jump}"] += 1

    def figures(selected: list[dict]) -> dict | None:
        if not selected:
            return None
        summaries = [run["summary"] for run in selected]
        return {
            "max_asked_nm_p50": float(np.median([s["torque"]["max_asked_nm"] for s in summaries])),
            "saturated_fraction_mean": float(np.mean(
                [s["torque"]["saturated_fraction"] for s in summaries])),
            "lateral_drift_m_max": float(np.max([s["lateral_drift_m"] or 0.0
                                                  for s in summaries])),
            "real_time_factor_p50": float(np.median([s["real_time_factor"] or 0.0
                                                      for s in summaries])),
        }

    return {
        "courses": len(runs), "successes": successes,
        "success_rate": successes / len(runs) if runs else math.nan,
        "wilson_95": [low, high],
        "failures_by_reason": dict(by_reason.most_common()),
        "failures_by_first_jump": dict(sorted(by_jump.items())),
        "successful": figures([r for r in runs if r["summary"]["success"]]),
        "failed": figures([r for r in runs if not r["summary"]["success"]]),
        "runs": runs,
    }


def format_report(figures: dict) -> str:
    """Return the evaluation's printed lines."""
    low, high = figures["wilson_95"]
    lines = [f"success {figures['successes']} of {figures['courses']} = "
             f"{100 * figures['success_rate']:.1f} % (95 % Wilson interval "
             f"{100 * low:.1f} - {100 * high:.1f} %)"]
    if figures["failures_by_reason"]:
        lines.append("failures by reason (a run may have several): " + ", ".join(
            f"{kind} {count}" for kind, count in figures["failures_by_reason"].items()))
        lines.append("failures by first failed jump: " + ", ".join(
            f"{jump} {count}" for jump, count in figures["failures_by_first_jump"].items()))
    for name in ("successful", "failed"):
        f = figures[name]
        if f is not None:
            lines.append(f"{name} runs: motor law peak p50 {f['max_asked_nm_p50']:.1f} N m, "
                         f"saturated {100 * f['saturated_fraction_mean']:.2f} % of motor-ticks, "
                         f"lateral drift max {100 * f['lateral_drift_m_max']:.1f} cm, "
                         f"real-time factor p50 {f['real_time_factor_p50']:.2f}")
    return "\n".join(lines)


def _range(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("--random", type=positive_int, required=True, metavar="N",
                        help="how many random courses")
    parser.add_argument("--seed", type=seed, default=0, help="the generator's seed")
    parser.add_argument("--jumps", type=positive_int, default=DEFAULT_JUMPS,
                        help="jumps per course (default: %(default)s)")
    parser.add_argument("--distance-range", type=_range, nargs=2, default=(0.6, 0.9),
                        metavar=("A", "B"), help="stone distances D [m] (default: 0.6 0.9)")
    parser.add_argument("--height-range", type=_range, nargs=2, default=(0.0, 0.0),
                        metavar=("A", "B"), help="landing stone heights [m] (default: 0 0)")
    parser.add_argument("--payload-range", type=_range, nargs=2, default=(0.0, 0.0),
                        metavar=("A", "B"), help="unknown payload [kg] (default: 0 0)")
    parser.add_argument("--state", choices=("estimator", "ground-truth"), default="estimator",
                        help="the controller's state (default: %(default)s, the robot's)")
    parser.add_argument("--no-mpc", action="store_true", help="PD + feed-forward alone")
    parser.add_argument("--no-mocap", action="store_true",
                        help="the estimator on proprioception alone (no motion capture)")
    parser.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1,
                        help="processes (default: one per core, %(default)s)")
    parser.add_argument("--summary", type=Path, default=None, help="write the figures as JSON")
    parser.add_argument("--plot", type=Path, default=None, help="write the success plot (PNG)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Evaluate; exit 0 (the rate is a figure, not a verdict), 2 bad input, 1 a worker died."""
    for name in ("distance_range", "height_range", "payload_range"):
        low, high = getattr(args, name)
        if low > high:
            print(f"a1-jump eval: --{name.replace('_', '-')} {low} {high}: low above high",
                  file=sys.stderr)
            return 2
    try:
        courses = random_courses(args.random, args.seed, args.jumps, args.distance_range,
                                 args.height_range, args.payload_range)
    except CourseError as error:
        print(f"a1-jump eval: {error}", file=sys.stderr)
        return 2
    try:
        runs = evaluate(courses, not args.no_mpc, args.state, min(args.workers, len(courses)),
                        progress=not args.no_progress, mocap=not args.no_mocap)
    except EvalInputError as error:
        print(f"a1-jump eval: {error}", file=sys.stderr)
        return 2
    except BrokenProcessPool as error:
        print(f"a1-jump eval: a worker process died ({error}); no figures", file=sys.stderr)
        return 1
    figures = report(runs)
    print(format_report(figures))
    if args.summary is not None:
        args.summary.write_text(json.dumps(figures, indent=1) + "\n")
        print(f"summary: {args.summary}")
    if args.plot is not None:
        from a1_jump_bringup.bag_plot import plot_eval_success

        plot_eval_success(figures, args.plot)
        print(f"plot: {args.plot}")
    return 0
