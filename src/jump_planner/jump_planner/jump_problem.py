"""What one jump trajectory optimization must achieve: phases, footholds, boundary conditions.

Pure data, built from the settings and the robot facts; :mod:`jump_planner.trajopt` turns a
:class:`JumpProblem` into an NLP. Three kinds share one transcription:

- ``periodic``: the paper's cycle, front-leg touchdown to the next front-leg touchdown, with
  ``q_N = q_0 + D e_x`` and ``v_N = v_0``;
- ``start``: standing still on a stone -> push-off -> flight -> the periodic cycle's touchdown
  state on the next stone (``D`` ahead);
- ``stop``: the periodic cycle's touchdown state -> landing -> standing still.

Coordinates: the stone the robot stands on (or lands on, for ``periodic`` and ``stop``) has its
top at ``z = 0`` and its front foothold at ``x = 0``; the rear foothold is at ``x = -d``. Foot
centres in contact sit one foot radius above the top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from a1_robot.planar_model import LEGS, PlanarModel
from a1_robot.robot_config import RobotConfig
from a1_robot.sagittal_leg import leg_ik_rad
from jump_planner.trajopt_settings import PHASE_CONTACTS, TrajoptSettings

BASE_COORDINATES = PlanarModel.NQ - PlanarModel.NU
"""``x, z, pitch``: the unactuated coordinates, before the joints in ``q``."""
FORCE_COMPONENTS = 2
"""``(fx, fz)``: components of one leg pair's ground force."""
GROUND_FORCE_SIZE = len(LEGS) * FORCE_COMPONENTS
"""Length of ``f``: ``[front fx, fz, rear fx, fz]``."""
GUESS_REACH_FRACTION = 0.98
"""The initial guess holds each foot within this fraction of its leg's full extension
(thigh + calf): at full extension the IK has no knee-backwards solution, and a leg nearly
straight is a poor start for IPOPT (singular foot Jacobian)."""


@dataclass(frozen=True)
class Phase:
    """One contact phase: its name (a key of ``PHASE_CONTACTS``) and number of knot intervals."""

    name: str
    intervals: int

    @property
    def contacts(self) -> tuple[bool, bool]:
        """(front pair, rear pair) in contact during this phase."""
        return PHASE_CONTACTS[self.name]


@dataclass(frozen=True)
class JumpProblem:
    """A fully specified jump optimization (SI units, planar model coordinates).

    Attributes:
        kind: one of :data:`a1_robot.interfaces.JUMP_REFERENCE_KINDS`.
        distance_m: the jump distance ``D`` (stone to stone).
        phases: the phase sequence.
        knot_step_s: time between knots.
        footholds_m: (2, 2) foot-centre positions [front, rear] x [x, z] while in contact.
        initial_state: ``(q, v)`` the first knot must equal, or ``None``.
        final_state: ``(q, v)`` the last knot must equal, or ``None``.
        rest_final_knots: number of final knots with zero velocity (``stop``).
        joint_reference_rad: ``q_J,ref`` of the cost (4,), the standing stance.
    """

    kind: str
    distance_m: float
    phases: tuple[Phase, ...]
    knot_step_s: float
    footholds_m: np.ndarray
    initial_state: tuple[np.ndarray, np.ndarray] | None
    final_state: tuple[np.ndarray, np.ndarray] | None
    rest_final_knots: int
    joint_reference_rad: np.ndarray

    @property
    def num_intervals(self) -> int:
        """Number of knot intervals ``K`` (``K + 1`` knots)."""
        return sum(p.intervals for p in self.phases)

    def phase_boundaries(self) -> list[int]:
        """Return the knot index where each phase starts, plus ``K`` at the end."""
        bounds = [0]
        for phase in self.phases:
            bounds.append(bounds[-1] + phase.intervals)
        return bounds

    def interval_contacts(self) -> np.ndarray:
        """Return (K, 2) bool: which pairs are in contact during each interval."""
        return np.array([p.contacts for p in self.phases for _ in range(p.intervals)], dtype=bool)

    def knot_contacts(self) -> np.ndarray:
        """Return (K + 1, 2) bool: knots where a pair is held at its foothold.

        A pair is held at every knot from its touchdown knot to its lift-off knot inclusive
        (the knots bounding its contact intervals).
        """
        intervals = self.interval_contacts()
        held = np.zeros((len(intervals) + 1, 2), dtype=bool)
        held[:-1] |= intervals
        held[1:] |= intervals
        return held

    def knot_times_s(self) -> np.ndarray:
        """Return the (K + 1,) knot times, starting at 0."""
        return np.arange(self.num_intervals + 1) * self.knot_step_s


def _phases(
    settings: TrajoptSettings, phases_s: tuple[tuple[str, float], ...]
) -> tuple[Phase, ...]:
    return tuple(Phase(name, n) for name, n in settings.phase_knots(phases_s))


def footholds_m(robot: RobotConfig, model: PlanarModel) -> np.ndarray:
    """Return the (2, 2) foot-centre footholds [front, rear] x [x, z] on a stone."""
    r = model.params.foot_radius_m
    return np.array([[0.0, r], [-robot.foot_span_m, r]])


def standing_state(robot: RobotConfig, model: PlanarModel) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(q, v)`` of the robot standing still in its stance on a stone (feet at footholds).

    The trunk stands level with its hips above the feet: the stance puts each foot under its
    thigh joint (checked by ``robot_config``) and ``d`` equals the hip spacing.
    """
    q = np.array(
        [
            -robot.foot_span_m / 2.0 - (model.params.front.hip_in_trunk_m[0]
                                       + model.params.rear.hip_in_trunk_m[0]) / 2.0,
            robot.stance_trunk_height_m(),
            0.0,
            robot.stance_thigh_rad,
            robot.stance_calf_rad,
            robot.stance_thigh_rad,
            robot.stance_calf_rad,
        ]
    )
    return q, np.zeros(PlanarModel.NQ)


def stance_reference(robot: RobotConfig) -> np.ndarray:
    """Return ``q_J,ref`` (4,), the stance joint angles in planar joint order."""
    return np.array([robot.stance_thigh_rad, robot.stance_calf_rad] * 2)


def periodic_problem(
    distance_m: float, settings: TrajoptSettings, robot: RobotConfig, model: PlanarModel
) -> JumpProblem:
    """Return the periodic jump of ``distance_m`` (eq. 2)."""
    return JumpProblem(
        kind="periodic",
        distance_m=float(distance_m),
        phases=_phases(settings, settings.periodic_phases_s),
        knot_step_s=settings.knot_step_s,
        footholds_m=footholds_m(robot, model),
        initial_state=None,
        final_state=None,
        rest_final_knots=0,
        joint_reference_rad=stance_reference(robot),
    )


def start_problem(
    distance_m: float,
    cycle_touchdown: tuple[np.ndarray, np.ndarray],
    settings: TrajoptSettings,
    robot: RobotConfig,
    model: PlanarModel,
) -> JumpProblem:
    """Return the start: standing -> jump ``distance_m`` -> ``cycle_touchdown`` shifted by it.

    Args:
        distance_m: distance to the next stone.
        cycle_touchdown: ``(q, v)`` at the first knot of the periodic cycle (front feet at the
            landing stone's front foothold ``x = 0``).
        settings: optimizer settings.
        robot: robot choices (``d``, stance).
        model: the planar model.
    """
    q_td, v_td = (np.asarray(x, dtype=float).copy() for x in cycle_touchdown)
    q_td[0] += distance_m
    return JumpProblem(
        kind="start",
        distance_m=float(distance_m),
        phases=_phases(settings, settings.start_phases_s),
        knot_step_s=settings.knot_step_s,
        footholds_m=footholds_m(robot, model),
        initial_state=standing_state(robot, model),
        final_state=(q_td, v_td),
        rest_final_knots=0,
        joint_reference_rad=stance_reference(robot),
    )


def stop_problem(
    distance_m: float,
    cycle_touchdown: tuple[np.ndarray, np.ndarray],
    settings: TrajoptSettings,
    robot: RobotConfig,
    model: PlanarModel,
) -> JumpProblem:
    """Return the stop: ``cycle_touchdown`` (landing from a jump of ``distance_m``) -> standing."""
    return JumpProblem(
        kind="stop",
        distance_m=float(distance_m),
        phases=_phases(settings, settings.stop_phases_s),
        knot_step_s=settings.knot_step_s,
        footholds_m=footholds_m(robot, model),
        initial_state=tuple(np.asarray(x, dtype=float).copy() for x in cycle_touchdown),
        final_state=standing_state(robot, model),
        rest_final_knots=settings.rest_knots,
        joint_reference_rad=stance_reference(robot),
    )


def ballistic_guess(
    problem: JumpProblem, model: PlanarModel, robot: RobotConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Return a cheap initial guess ``(q (K+1, NQ), f (K, GROUND_FORCE_SIZE))`` for a problem.

    The trunk moves at constant forward speed, stays level at stance height on the ground and
    follows a ballistic parabola in the air; the legs reach their footholds by planar IK when in
    contact and keep the stance otherwise; the weight is shared by the pairs in contact.
    """
    times = problem.knot_times_s()
    total = times[-1]
    bounds = problem.phase_boundaries()
    q_stand, _ = standing_state(robot, model)
    z_stand = q_stand[1]
    g = model.params.gravity_m_s2
    if problem.initial_state is not None and problem.final_state is not None:
        x0, x1 = problem.initial_state[0][0], problem.final_state[0][0]
    elif problem.initial_state is not None:
        x0, x1 = problem.initial_state[0][0], q_stand[0]
    elif problem.final_state is not None:
        x0, x1 = problem.final_state[0][0] - problem.distance_m, problem.final_state[0][0]
    else:
        # Periodic: hips centred over the feet in the middle of the double-contact phase.
        names = [p.name for p in problem.phases]
        k_mid = (bounds[names.index("double_contact")] + bounds[names.index("double_contact") + 1])
        t_mid = 0.5 * k_mid * problem.knot_step_s
        x0 = q_stand[0] - problem.distance_m * t_mid / total
        x1 = x0 + problem.distance_m
    q = np.zeros((len(times), PlanarModel.NQ))
    q[:, 0] = x0 + (x1 - x0) * times / total
    q[:, 1] = z_stand
    for i, phase in enumerate(problem.phases):
        if phase.name == "flight":
            tau = times[bounds[i] : bounds[i + 1] + 1] - times[bounds[i]]
            duration = tau[-1]
            q[bounds[i] : bounds[i + 1] + 1, 1] = z_stand + 0.5 * g * tau * (duration - tau)
    held = problem.knot_contacts()
    pairs = [model.params.leg(name) for name in LEGS]
    reaches = [GUESS_REACH_FRACTION * (float(np.hypot(*pair.knee_in_thigh_m))
                                       + float(np.hypot(*pair.foot_in_calf_m)))
               for pair in pairs]
    stance = stance_reference(robot)
    for k in range(len(times)):
        joint_q = q[k, BASE_COORDINATES:]  # a view, PLANAR_JOINTS order
        for leg, (pair, reach) in enumerate(zip(pairs, reaches, strict=True)):
            thigh_and_calf = slice(2 * leg, 2 * leg + 2)
            if held[k, leg]:
                dx = problem.footholds_m[leg, 0] - (q[k, 0] + pair.hip_in_trunk_m[0])
                dz = problem.footholds_m[leg, 1] - (q[k, 1] + pair.hip_in_trunk_m[1])
                norm = float(np.hypot(dx, dz))
                if norm > reach:
                    dx, dz = dx * reach / norm, dz * reach / norm
                joint_q[thigh_and_calf] = leg_ik_rad(dx, dz)
            else:
                joint_q[thigh_and_calf] = stance[thigh_and_calf]
    if problem.initial_state is not None:
        q[0] = problem.initial_state[0]
    if problem.final_state is not None:
        q[-1] = problem.final_state[0]
    contacts = problem.interval_contacts()
    f = np.zeros((len(times) - 1, GROUND_FORCE_SIZE))
    weight = model.total_mass_kg * g
    for k, c in enumerate(contacts):
        n = int(c.sum())
        for leg in range(len(LEGS)):
            if c[leg]:
                f[k, FORCE_COMPONENTS * leg + 1] = weight / n
    return q, f
