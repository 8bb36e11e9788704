"""Time one 1 kHz control tick and one simulator step in the lockstep harness, per call.

Run: ``.venv/bin/python benchmarks/bench_control_tick.py [--state estimator|ground-truth]
[--jumps N]``. Runs the first ``N`` jumps of Case I in the in-process harness (PD + MPC) and
times every :meth:`ControlLoop.tick` (state source, safety, jump controller, tracker state) and
every :meth:`SimCore.step` (motor law, MuJoCo step, LowState), and for scale one bare
``mujoco.mj_step`` of the same model before every tick (interleaved, so that it sees the same
machine: a shared one drifts). Prints p50 / p99 per call in microseconds and each p50 in bare
mj_steps. Exit status 1 if the tick's median exceeds :data:`TARGET_US` (the 1 kHz loop's budget
share).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from bench_graph import InterleavedMjStep

from a1_jump_bringup.harness import STATE_SOURCES, HarnessSettings, LockstepHarness
from a1_jump_bringup.harness_cli import course_variant
from a1_robot.course import load_course, resolve_course_path
from jump_planner.gait_library import GaitLibrary

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
TARGET_US = 250.0


def _timed(function: Callable, times_s: list[float]) -> Callable:
    def wrapper(*args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        result = function(*args, **kwargs)
        times_s.append(time.perf_counter() - start)
        return result

    return wrapper


def _row(name: str, times_s: list[float], bare_s: float) -> str:
    us = np.array(times_s) * 1e6
    return (f"  {name:12s} p50 {np.median(us):7.1f}  p99 {np.percentile(us, 99):7.1f}  "
            f"({us.size} calls)  p50 = {np.median(us) / (bare_s * 1e6):5.2f} bare mj_steps")


def main() -> int:
    """Print the per-call times; return 1 if the tick's median exceeds the target."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--state", choices=STATE_SOURCES, default="estimator")
    parser.add_argument("--jumps", type=int, default=3)
    args = parser.parse_args()
    settings = HarnessSettings.from_config(use_mpc=True, state_source=args.state)
    course = course_variant(load_course(resolve_course_path("case1")), None, args.jumps)
    harness = LockstepHarness(course, settings, GaitLibrary.load(GAITS_DIR))
    tick_s: list[float] = []
    step_s: list[float] = []
    reference = InterleavedMjStep("case1")
    timed_tick = _timed(harness.loop.tick, tick_s)

    def tick(*tick_args: object, **kwargs: object) -> object:
        reference.step()
        return timed_tick(*tick_args, **kwargs)

    harness.loop.tick = tick
    harness.core.step = _timed(harness.core.step, step_s)
    harness.run()
    bare_s = float(np.median(reference.times_s))
    print(f"Case I, first {args.jumps} jumps, state {args.state}, microseconds per call:")
    print(_row("loop.tick", tick_s, bare_s))
    print(_row("core.step", step_s, bare_s))
    print(_row("mj_step", reference.times_s, bare_s))
    median_us = float(np.median(tick_s)) * 1e6
    verdict = "OK" if median_us < TARGET_US else "TOO SLOW"
    print(f"target: loop.tick median < {TARGET_US:.0f} us -> {verdict}")
    return 0 if median_us < TARGET_US else 1


if __name__ == "__main__":
    raise SystemExit(main())
