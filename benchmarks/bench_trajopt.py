"""Solve time of every gait of the library (target: <= 20 s per gait on the 2-core machine).

Each gait is solved from its cold (ballistic) initial guess, as ``a1-jump trajopt`` does, and
its NLP build time, IPOPT solve time and iteration count are printed; nothing is written.

    .venv/bin/python benchmarks/bench_trajopt.py [--repeats 3] [--distances 0.6 0.9 1.0]
"""

from __future__ import annotations

import argparse
import statistics
import time

from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from jump_planner.library_builder import solve_distance
from jump_planner.trajopt_settings import load_trajopt_settings

TARGET_S = 20.0


def main() -> int:
    """Run the benchmark and print one line per gait plus a summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="solves per gait (median shown)")
    parser.add_argument("--distances", type=float, nargs="+", default=None,
                        help="distances in m (default: the library's)")
    args = parser.parse_args()
    settings = load_trajopt_settings()
    robot = load_robot_config()
    model = PlanarModel()
    distances = args.distances or settings.library_distances_m
    print(f"knot step {settings.knot_step_s} s, IPOPT {settings.ipopt_options.get('linear_solver')}"
          f", {args.repeats} repeats, median of each")
    print(f"{'gait':>16s} {'iters':>6s} {'build s':>8s} {'solve s':>8s} {'total s':>8s}")
    worst = 0.0
    wall = time.perf_counter()
    for distance in distances:
        runs = [solve_distance(distance, settings, model, robot, print_level=0)
                for _ in range(args.repeats)]
        for k, first in enumerate(runs[0]):
            reports = [run[k].report for run in runs]
            build = statistics.median(r.build_time_s for r in reports)
            solve = statistics.median(r.solve_time_s for r in reports)
            worst = max(worst, build + solve)
            print(f"{first.gait.kind + f' D={distance:.2f}':>16s} {reports[0].iterations:>6d} "
                  f"{build:>8.3f} {solve:>8.3f} {build + solve:>8.3f}")
    verdict = "OK" if worst <= TARGET_S else "TOO SLOW"
    print(f"slowest gait {worst:.2f} s (target <= {TARGET_S} s): {verdict}; "
          f"wall time {time.perf_counter() - wall:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
