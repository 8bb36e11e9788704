"""The node graph's timing on this machine, and where the 1 kHz loop's time goes.

Part 1 runs a course (default case1) in graph mode: ``sim_node``, ``pd_node``, ``mpc_node`` and
``gait_library_node`` as separate processes (``a1-jump run``), and prints pd_node's loop period
(p50, p99, max) and compute time (LowState received to command sent; p50, p99) over the whole
run, the graph's real-time factor, and the MPC's solve time, each with its ratio to the 1 ms
period; then each jump's landings against the headless harness's on the same course. Targets
(issue 7): period p99 within 1000 +- 100 us, compute p99 <= 250 us, real-time factor >= 0.95.

Part 2 measures, in one process on the same course (the headless harness), what one tick of
each process costs: pd_node's loop tick (and in it the state source, safety, the jump
controller, the tracker state), the simulator's step (``SimCore.step``: the motor model and
MuJoCo), its judge, and the harness's own plumbing (the planner's releases, the MPC, the state
record), each against one bare ``mj_step`` of the same model timed interleaved with the run:
ratios that hold across machines (issue 8's target: the whole tick <= 3).

    .venv/bin/python benchmarks/bench_graph.py [--course case1] [--state estimator]
        [--skip-graph] [--skip-ticks]
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import time
from collections.abc import Callable

import mujoco
import numpy as np

from a1_jump_bringup.harness import HarnessSettings, LockstepHarness
from a1_jump_bringup.run_cli import GraphRun
from a1_robot.config_paths import data_dir
from a1_robot.course import load_course, resolve_course_path
from a1_sim_bridge.mujoco_model import build_sim_model
from jump_planner.gait_library import GaitLibrary

PERIOD_US = 1000.0


def _timed(owner: object, name: str, times: list[float],
           clock: Callable[[], float] = time.perf_counter) -> None:
    """Wrap ``owner.name`` so each call's time on ``clock`` is appended to ``times``."""
    inner = getattr(owner, name)

    def wrapper(*args: object, **kwargs: object) -> object:
        start = clock()
        value = inner(*args, **kwargs)
        times.append(clock() - start)
        return value

    setattr(owner, name, wrapper)


def _clock_read_s(clock: Callable[[], float], reads: int = 2000) -> float:
    """Return the median cost [s] of one read of ``clock`` (taken out of the timed calls)."""
    costs = []
    for _ in range(reads):
        start = time.perf_counter()
        clock()
        costs.append(time.perf_counter() - start)
    return float(np.median(costs))


def _us(values: list[float]) -> tuple[float, float]:
    p50, p99 = np.percentile(np.asarray(values) * 1e6, [50, 99])
    return float(p50), float(p99)


class InterleavedMjStep:
    """One bare ``mj_step`` of the same model before every harness tick, timed.

    The scale of the ratios, measured interleaved with what it scales: on a shared machine the
    speed drifts by 2x within a minute, and a reference timed before or after the run does not
    see the same machine. Its own data starts standing (motors off) and restarts so every
    ``restart_steps``.
    """

    def __init__(self, course_name: str, restart_steps: int = 3000) -> None:
        self.sim = build_sim_model(load_course(resolve_course_path(course_name)))
        self.standing = mujoco.MjData(self.sim.model)
        mujoco.mj_forward(self.sim.model, self.standing)
        self.data = mujoco.MjData(self.sim.model)
        self.restart_steps = restart_steps
        self.times_s: list[float] = []

    def step(self) -> None:
        """Take one timed bare step."""
        if len(self.times_s) % self.restart_steps == 0:
            mujoco.mj_copyData(self.data, self.sim.model, self.standing)
        start = time.perf_counter()
        mujoco.mj_step(self.sim.model, self.data)
        self.times_s.append(time.perf_counter() - start)


def graph_figures(course_name: str, state: str) -> None:
    """Run the graph on the course, print its timing and its landings against the harness's."""
    course = load_course(resolve_course_path(course_name))
    run = GraphRun(course, use_mpc=True, state=state, out=io.StringIO())
    summary = run.run()
    library = GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz"))
    headless = LockstepHarness(course, HarnessSettings.from_config(
        use_mpc=True, state_source=state), library).run()
    for index, jump in enumerate(headless.jumps):
        graph_jump = run.jumps[index] if index < len(run.jumps) else None
        if graph_jump is None:
            print(f"  jump {index}: harness landed {jump.landed}, graph: not started")
            continue
        graph_x = np.array([np.nan if x is None else x for x in graph_jump["landed_x_m"]])
        difference = float(np.nanmax(np.abs(graph_x - jump.landed_x_m), initial=np.nan))
        print(f"  jump {index}: landed harness {jump.landed} / graph {graph_jump['landed']}, "
              f"largest foot difference {100 * difference:.1f} cm")
    period, compute, mpc = (summary["pd_period_us"], summary["pd_compute_us"],
                            summary["mpc_solve_ms"])
    print(f"graph run {course_name} ({state}): {summary['jumps_completed']} of "
          f"{summary['jumps_planned']} jumps landed, success {summary['success']}")
    if period and compute:
        print(f"  pd_node period  p50 {period['p50']:7.0f} us  p99 {period['p99']:7.0f} us  "
              f"max {period['max']:7.0f} us   (p99 / 1 ms period = "
              f"{period['p99'] / PERIOD_US:.2f}; target 0.9-1.1)")
        print(f"  pd_node compute p50 {compute['p50']:7.0f} us  p99 {compute['p99']:7.0f} us"
              f"   (p99 / 1 ms period = {compute['p99'] / PERIOD_US:.2f}; target <= 0.25)")
    print(f"  real-time factor {summary['real_time_factor']}  (target >= 0.95)")
    if mpc:
        print(f"  mpc_node solve p50 {mpc['p50']:.2f} ms  p99 {mpc['p99']:.2f} ms")


TICK_PARTS = (
    # (label, owner attribute path, method); indented labels are inside the one above
    ("pd_node loop tick", "loop", "tick"),
    ("  state source read", "loop.state_source", "read"),
    ("  safety checks", "loop", "_check_safety"),
    ("  controller observe", "controller", "observe"),
    ("  controller command", "controller", "command"),
    ("  tracker state", "loop", "_tracker_state"),
    ("SimCore.step", "core", "step"),
    ("RunJudge.after_step", "judge", "after_step"),
    ("planner release", "", "_release"),
    ("MPC step", "", "_solve"),
    ("state record", "", "_record_state"),
)


def tick_figures(course_name: str, state: str) -> None:
    """Time one tick of each process's core in the headless harness; print ratios.

    Each part's figure is its mean cost per harness tick in bare ``mj_step`` calls of the same
    model, the bare step timed interleaved with the run (:class:`InterleavedMjStep`, its p50).
    Means are of thread CPU time, less the cost of the clock's own reads (measured; the
    rest is the whole minus the parts): on a shared machine the scheduler takes the core away
    for a time slice (4-5 ms here) now and then, which would dominate wall-time means. The
    top-level rows also give the wall-time p50 per call. The issue's target: the whole tick
    <= 3.
    """
    course = load_course(resolve_course_path(course_name))
    library = GaitLibrary.load(data_dir("gaits", "jump_planner", "*.npz"))
    settings = dataclasses.replace(
        HarnessSettings.from_config(use_mpc=True, state_source=state),
        start_delay_s=0.1)
    harness = LockstepHarness(course, settings, library)
    times: dict[str, list[float]] = {}
    for label, path, name in TICK_PARTS:
        owner = harness
        for attribute in filter(None, path.split(".")):
            owner = getattr(owner, attribute)
        times[label] = []
        _timed(owner, name, times[label], time.thread_time)
        if not label.startswith(" "):
            times[label + " wall"] = []
            _timed(owner, name, times[label + " wall"])
    reference = InterleavedMjStep(course_name)
    timed_tick = harness.loop.tick

    def tick(*args: object, **kwargs: object) -> object:
        reference.step()
        return timed_tick(*args, **kwargs)

    harness.loop.tick = tick
    start, start_cpu = time.perf_counter(), time.thread_time()
    result = harness.run()
    end_cpu = time.thread_time()
    wall = time.perf_counter() - start - sum(reference.times_s)
    read_s = _clock_read_s(time.thread_time)
    calls = sum(len(times[label]) for label, _, _ in TICK_PARTS)
    inner_calls = sum(len(times[label]) for label, _, _ in TICK_PARTS if label.startswith(" "))
    wall_calls = calls - inner_calls
    # each timed call holds about one read of its own clock, and a loop tick also the two of
    # each call timed inside it; the whole run holds two per timed call of either clock
    ticks = max(len(times["pd_node loop tick"]), 1)
    cpu = (end_cpu - start_cpu - sum(reference.times_s)
           - 2 * read_s * calls - 2 * _clock_read_s(time.perf_counter) * (wall_calls + ticks))
    corrections = {label: read_s * len(times[label]) for label, _, _ in TICK_PARTS}
    corrections["pd_node loop tick"] += 2 * read_s * inner_calls
    bare_s = float(np.median(reference.times_s))
    print(f"headless {course_name} ({state}): {result.sim_time_s:.2f} s simulated in {wall:.2f} s "
          f"(real-time factor {result.sim_time_s / wall:.2f}; {cpu:.2f} s of CPU); one bare "
          f"mj_step {bare_s * 1e6:.0f} us (p50, interleaved)")
    print("  per harness tick, mean, in bare mj_steps:")
    outer = 0.0
    for label, _, _ in TICK_PARTS:
        values = times[label]
        total = sum(values) - corrections[label]
        if not label.startswith(" "):
            outer += total
        line = f"    {label:22s} {total / ticks / bare_s:5.2f}"
        if not label.startswith(" ") and values:
            p50, p99 = _us(times[label + " wall"])
            line += (f"   (p50 {p50:5.0f} us = {p50 / (bare_s * 1e6):4.1f} mj_steps, p99 "
                     f"{p99:5.0f} us; p50 {p50 / PERIOD_US:.2f} of the 1 ms period)")
        print(line)
    print(f"    {'rest of the harness':22s} {(cpu - outer) / ticks / bare_s:5.2f}")
    print(f"  whole harness tick     {cpu / ticks / bare_s:5.2f} bare mj_steps of CPU time "
          f"({cpu / ticks * 1e6:.0f} us; wall {wall / ticks / bare_s:.2f}; target <= 3)")


def main() -> int:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--course", default="case1")
    parser.add_argument("--state", choices=("estimator", "ground-truth"), default="estimator")
    parser.add_argument("--skip-graph", action="store_true")
    parser.add_argument("--skip-ticks", action="store_true")
    args = parser.parse_args()
    if not args.skip_ticks:
        tick_figures(args.course, args.state)
    if not args.skip_graph:
        graph_figures(args.course, args.state)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

