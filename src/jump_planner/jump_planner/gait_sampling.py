"""Turn an optimizer solution on its knots into a gait sampled for the 1 kHz controller.

Between two knots ``q`` and ``dq`` are interpolated linearly (so at the knots they are exactly
the optimizer's values); ``tau``, ``f`` and ``contact`` are held over each knot interval
``[t_k, t_k+1)`` (the optimizer's interval values); the last sample repeats the last interval's.
"""

from __future__ import annotations

import datetime
from typing import Any

import numpy as np

from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfig
from jump_planner.gait_file import FORMAT_VERSION, Gait
from jump_planner.jump_problem import JumpProblem
from jump_planner.trajopt import KnotTrajectory, SolveReport
from jump_planner.trajopt_settings import TrajoptSettings


def sample_knots(
    trajectory: KnotTrajectory, sample_step_s: float
) -> tuple[np.ndarray, ...]:
    """Return ``(t, q, dq, tau, f, contact)`` sampled every ``sample_step_s``.

    ``sample_step_s`` must divide the knot step (checked by the settings loader).
    """
    step = float(trajectory.t[1] - trajectory.t[0])
    per_knot = round(step / sample_step_s)
    num_intervals = len(trajectory.t) - 1
    num = num_intervals * per_knot + 1
    t = np.arange(num) * sample_step_s
    interval = np.minimum(np.arange(num) // per_knot, num_intervals - 1)
    alpha = (np.arange(num) - interval * per_knot) / per_knot

    def lerp(x: np.ndarray) -> np.ndarray:
        return (1.0 - alpha)[:, None] * x[interval] + alpha[:, None] * x[interval + 1]

    return (
        t,
        lerp(trajectory.q),
        lerp(trajectory.v),
        trajectory.tau[interval],
        trajectory.f[interval],
        trajectory.interval_contacts[interval],
    )


def gait_from_solution(
    trajectory: KnotTrajectory,
    report: SolveReport,
    problem: JumpProblem,
    settings: TrajoptSettings,
    model: PlanarModel,
    robot: RobotConfig,
) -> Gait:
    """Return the :class:`Gait` of a solved problem, with its full provenance in ``meta``."""
    t, q, dq, tau, f, contact = sample_knots(trajectory, settings.sample_step_s)
    bounds = problem.phase_boundaries()
    per_knot = round(problem.knot_step_s / settings.sample_step_s)
    phases = [
        {
            "name": phase.name,
            "start_s": bounds[i] * problem.knot_step_s,
            "duration_s": phase.intervals * problem.knot_step_s,
            "first_sample": bounds[i] * per_knot,
            "front_contact": phase.contacts[0],
            "rear_contact": phase.contacts[1],
        }
        for i, phase in enumerate(problem.phases)
    ]
    meta: dict[str, Any] = {
        "format_version": FORMAT_VERSION,
        "kind": problem.kind,
        "distance_m": problem.distance_m,
        "sample_step_s": settings.sample_step_s,
        "knot_step_s": problem.knot_step_s,
        "num_knots": len(trajectory.t),
        "phases": phases,
        "model_digest": model.params.digest(),
        "model_variant": model.params.variant_name,
        "foot_span_m": robot.foot_span_m,
        "foot_radius_m": model.params.foot_radius_m,
        "footholds_m": problem.footholds_m.tolist(),
        "friction_coefficient": settings.friction_coefficient,
        "normal_force_max_n": settings.normal_force_max_n,
        "joint_reference_rad": problem.joint_reference_rad.tolist(),
        "solver": {
            "name": "ipopt",
            "status": report.status,
            "iterations": report.iterations,
            "solve_time_s": round(report.solve_time_s, 4),
            "build_time_s": round(report.build_time_s, 4),
            "cost": report.cost,
            "max_constraint_violation": report.max_constraint_violation,
            "options": report.ipopt_options,
        },
        "settings": settings.raw,
        "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
    return Gait(t=t, q=q, dq=dq, tau=tau, f=f, contact=contact, distance_m=problem.distance_m,
                meta=meta)

