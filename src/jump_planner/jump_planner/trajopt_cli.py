"""``a1-jump trajopt``: optimize jumps (CasADi + IPOPT) and write gait files.

Examples::

    a1-jump trajopt --distance 0.75 --out /tmp/gaits        # one distance: periodic, start, stop
    a1-jump trajopt --library --out gaits                   # regenerate the committed library
    a1-jump trajopt --probe                                 # which distances are feasible?

IPOPT prints its iterations (objective, primal infeasibility ``inf_pr``, ...) unless ``--quiet``
(which silences IPOPT entirely, banner included). Every gait asked for is solved before any file
is written, so a failure leaves the output directory as it was. Exit status 1 with a one-line
reason when IPOPT fails, 2 for bad arguments or a bad settings file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from a1_robot.interfaces import JUMP_REFERENCE_KINDS
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfig, load_robot_config
from jump_planner.library_builder import (
    SolvedGait,
    check_distance,
    remove_stale_gaits,
    solve_distance,
    write_gaits,
)
from jump_planner.trajopt import TrajoptFailedError
from jump_planner.trajopt_settings import (
    TrajoptSettings,
    TrajoptSettingsError,
    default_trajopt_config_path,
    load_trajopt_settings,
)

PROBE_STEP_M = 0.05
PROBE_MAX_M = 2.0


def _distance_argument(text: str) -> float:
    """Return a ``--distance`` value: a finite number > 0 (m), else a usage error (status 2)."""
    try:
        return check_distance(float(text))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a jump distance (a finite number of metres > 0)"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--distance", type=_distance_argument, nargs="+", metavar="D",
                      help="jump distance(s) in m")
    what.add_argument("--library", action="store_true",
                      help="all library_distances_m of the settings (regenerates the library)")
    what.add_argument("--probe", action="store_true",
                      help="report feasibility of probe_distances_m and search upwards for "
                           f"the largest feasible periodic D (steps of {PROBE_STEP_M} m); "
                           "writes nothing")
    parser.add_argument("--out", type=Path, help="output directory (required unless --probe)")
    parser.add_argument("--kinds", nargs="+", choices=JUMP_REFERENCE_KINDS,
                        default=list(JUMP_REFERENCE_KINDS),
                        help="which gaits to make per distance (default: all)")
    parser.add_argument("--config", type=Path, default=None,
                        help="trajopt settings (default: config/trajopt.yaml)")
    parser.add_argument("--quiet", action="store_true", help="no IPOPT iteration output")


def _summary(solved: SolvedGait) -> str:
    r = solved.report
    return (f"{solved.gait.kind:8s} D = {solved.gait.distance_m:.2f} m: {r.status}, "
            f"{r.iterations} iterations, {r.solve_time_s:.2f} s solve (+{r.build_time_s:.2f} s "
            f"build), cost {r.cost:.3f}, max violation {r.max_constraint_violation:.1e}")


def run(args: argparse.Namespace) -> int:
    """Solve everything asked for, then write it, and report; returns the exit status."""
    config_path = args.config if args.config is not None else default_trajopt_config_path()
    try:
        settings = load_trajopt_settings(config_path)
    except TrajoptSettingsError as error:
        print(f"a1-jump trajopt: {error}", file=sys.stderr)
        return 2
    robot = load_robot_config()
    model = PlanarModel()
    print_level = 0 if args.quiet else None
    if args.probe:
        return _probe(settings, robot, model, print_level)
    if args.out is None:
        print("a1-jump trajopt: --out DIR is required", file=sys.stderr)
        return 2
    distances = settings.library_distances_m if args.library else tuple(args.distance)
    solved: list[SolvedGait] = []
    for distance in distances:
        try:
            solved += solve_distance(distance, settings, model, robot, args.kinds, print_level,
                                     on_solved=lambda s: print(_summary(s), flush=True))
        except TrajoptFailedError as error:
            print(f"a1-jump trajopt: {error}; nothing written", file=sys.stderr)
            return 1
    written = write_gaits(solved, args.out, config_path if args.library else None)
    for path in written:
        print(f"wrote {path}")
    if args.library:
        for path in remove_stale_gaits(args.out, args.kinds, written):
            print(f"removed {path} (its distance is no longer in library_distances_m)")
    return 0


def _probe(settings: TrajoptSettings, robot: RobotConfig, model: PlanarModel,
           print_level: int | None) -> int:
    # Each distance tried so far (rounded to the mm): solved once, however often asked for.
    feasible_by_distance: dict[float, bool] = {}

    def attempt(distance: float) -> bool:
        key = round(distance, 3)
        if key in feasible_by_distance:
            return feasible_by_distance[key]
        try:
            (solved,) = solve_distance(distance, settings, model, robot, ("periodic",),
                                       print_level)
        except TrajoptFailedError as error:
            print(f"infeasible: {error}", flush=True)
            feasible_by_distance[key] = False
            return False
        print(_summary(solved), flush=True)
        feasible_by_distance[key] = True
        return True

    for distance in settings.probe_distances_m:
        attempt(distance)
    distance = max(settings.library_distances_m) + PROBE_STEP_M
    while distance <= PROBE_MAX_M + 1e-9 and attempt(round(distance, 3)):
        distance += PROBE_STEP_M
    feasible = [d for d, ok in feasible_by_distance.items() if ok]
    if feasible:
        print(f"largest feasible periodic D found: {max(feasible):.2f} m")
    return 0
