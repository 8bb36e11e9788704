"""Solve the gaits of one distance (periodic, then its start and stop) and write the library.

The start and stop of a distance end / begin at the periodic cycle's touchdown state of that
distance, so the periodic gait is solved first and passed on.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from a1_robot.interfaces import JUMP_REFERENCE_KINDS
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfig
from jump_planner.gait_file import Gait, save_gait
from jump_planner.gait_library import GAIT_FILE_PATTERN, gait_file_name
from jump_planner.gait_sampling import gait_from_solution
from jump_planner.jump_problem import (
    JumpProblem,
    ballistic_guess,
    periodic_problem,
    start_problem,
    stop_problem,
)
from jump_planner.trajopt import JumpTrajectoryOptimizer, KnotTrajectory, SolveReport
from jump_planner.trajopt_settings import TRAJOPT_CONFIG_FILE, TrajoptSettings


def check_distance(distance_m: float) -> float:
    """Return ``distance_m`` as a float if it can be a jump distance (finite, > 0 m).

    A gait of any other distance would be written, then refused by the loader.

    Raises:
        ValueError: naming the value.
    """
    value = float(distance_m)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"a jump distance must be a finite number > 0 m, got {distance_m!r}")
    return value


@dataclass
class SolvedGait:
    """One solved gait with its report."""

    gait: Gait
    trajectory: KnotTrajectory
    report: SolveReport


def solve_problem(
    problem: JumpProblem,
    settings: TrajoptSettings,
    model: PlanarModel,
    robot: RobotConfig,
    print_level: int | None = None,
) -> SolvedGait:
    """Solve one problem from the ballistic guess.

    Raises:
        TrajoptFailedError: when IPOPT fails (the message names the problem and status).
    """
    optimizer = JumpTrajectoryOptimizer(problem, settings, model)
    q_guess, f_guess = ballistic_guess(problem, model, robot)
    trajectory, report = optimizer.solve(
        optimizer.pack_guess(q_guess, None, None, f_guess), print_level=print_level
    )
    gait = gait_from_solution(trajectory, report, problem, settings, model, robot)
    return SolvedGait(gait, trajectory, report)


def solve_distance(
    distance_m: float,
    settings: TrajoptSettings,
    model: PlanarModel,
    robot: RobotConfig,
    kinds: Iterable[str] = JUMP_REFERENCE_KINDS,
    print_level: int | None = None,
    on_solved: Callable[[SolvedGait], None] | None = None,
) -> list[SolvedGait]:
    """Solve the periodic gait of ``distance_m`` and, if asked, its start and stop.

    Raises:
        TrajoptFailedError: the first failing solve.
        ValueError: an unknown kind, or a distance that is not finite and > 0 (nothing solved).
    """
    distance_m = check_distance(distance_m)
    kinds = tuple(kinds)
    unknown = sorted(set(kinds) - set(JUMP_REFERENCE_KINDS))
    if unknown:
        raise ValueError(f"unknown gait kinds {unknown}; known: {JUMP_REFERENCE_KINDS}")
    periodic = solve_problem(
        periodic_problem(distance_m, settings, robot, model), settings, model, robot, print_level
    )
    solved = [periodic] if "periodic" in kinds else []
    if on_solved is not None and "periodic" in kinds:
        on_solved(periodic)
    touchdown = (periodic.trajectory.q[0], periodic.trajectory.v[0])
    for kind, make in (("start", start_problem), ("stop", stop_problem)):
        if kind in kinds:
            result = solve_problem(
                make(distance_m, touchdown, settings, robot, model), settings, model, robot,
                print_level,
            )
            solved.append(result)
            if on_solved is not None:
                on_solved(result)
    return solved


def write_gaits(solved: Iterable[SolvedGait], out_dir: str | Path,
                settings_path: Path | None = None) -> list[Path]:
    """Write gaits as ``<kind>_D<d>.npz`` into ``out_dir`` (plus a copy of the settings file)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [save_gait(s.gait, out / gait_file_name(s.gait.kind, s.gait.distance_m))
             for s in solved]
    copy = out / TRAJOPT_CONFIG_FILE
    if settings_path is not None and settings_path.resolve() != copy.resolve():
        shutil.copyfile(settings_path, copy)
    return paths


def remove_stale_gaits(out_dir: str | Path, kinds: Iterable[str], kept: Iterable[Path]
                       ) -> list[Path]:
    """Delete the gait files of ``kinds`` in ``out_dir`` that are not ``kept``; return them.

    A regenerated library whose distances changed must not keep the old distances' files: the
    loader would serve them beside the new ones. Files of other kinds and non-gait files stay.
    """
    regenerated = set(kinds)
    kept_names = {Path(path).name for path in kept}
    stale = []
    for path in sorted(Path(out_dir).iterdir()):
        match = GAIT_FILE_PATTERN.match(path.name)
        if match and match.group(1) in regenerated and path.name not in kept_names:
            path.unlink()
            stale.append(path)
    return stale
