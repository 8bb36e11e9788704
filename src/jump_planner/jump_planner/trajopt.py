"""Trajectory optimization of one jump on the planar A1 (CasADi + IPOPT), eq. (2) of the paper.

Transcription (direct, all knots are decision variables, dynamics as equality constraints):

- knots ``k = 0..K`` at a fixed step ``h`` carry ``q_k``, ``v_k``; interval ``k`` carries the
  per-motor torques ``tau_k`` and the ground forces ``f_k`` of the pairs in contact;
- semi-implicit Euler: ``v_{k+1} = v_k + h a_k``, ``q_{k+1} = q_k + h v_{k+1}``, with the full
  nonlinear dynamics ``M(q_k) a_k + h(q_k, v_k) = S tau_k + J(q_k)^T f_k`` (eq. 1). Eq. (1)'s
  joint friction term ``S_fric tau_fric`` is omitted: the URDF gives every joint
  ``<dynamics damping="0" friction="0"/>``, so the model has no friction to distribute;
- contact: a pair's foot centre equals its foothold at every knot from touchdown to lift-off
  (position constraints at knots). With the semi-implicit step this makes the foot's velocity
  zero from the knot after touchdown on: a touchdown is an inelastic impact absorbed over one
  interval by a finite force, which the GRF, friction and torque limits bound like any other.
  (Acceleration-level contact constraints alone would let the foot slide at its touchdown speed,
  and the trapezoidal rule makes the foot's velocity oscillate after an impact.)

Phase durations are FIXED (``config/trajopt.yaml``) and shared by every gait of a library: then
every gait has the same knots, the same contact schedule and the same sample times, eq. (3)
interpolates sample by sample with an exact contact schedule, and the controllers know the phase
timing in advance. Optimizing them would make the NLP more nonlinear (time scaling couples all
knots) and give each gait its own time grid, so interpolated gaits would mix samples of different
phases.

The problem is pure SX (the model's SX functions are inlined), solved by IPOPT with MUMPS.
A solve is accepted when IPOPT reports ``Solve_Succeeded``, or ``Solved_To_Acceptable_Level``
with a maximum constraint violation within the strict ``constr_viol_tol`` (IPOPT's acceptable
level alone would let through a gait violating its constraints by ``acceptable_constr_viol_tol``,
1e-2 by default).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from a1_robot.planar_model import LEGS, PlanarModel
from jump_planner.jump_problem import (
    BASE_COORDINATES,
    FORCE_COMPONENTS,
    GROUND_FORCE_SIZE,
    JumpProblem,
)
from jump_planner.trajopt_settings import TrajoptSettings

IPOPT_DEFAULT_CONSTR_VIOL_TOL = 1e-4
"""IPOPT's default ``constr_viol_tol`` (used when the settings do not set it)."""
SUCCESS_STATUS = "Solve_Succeeded"
ACCEPTABLE_STATUS = "Solved_To_Acceptable_Level"


def _liftoff_ramp(contact: np.ndarray, k: int, ramp_intervals: int) -> float:
    """Return the fraction of the normal-force bound allowed on contact interval ``k``.

    Over the last ``ramp_intervals`` intervals before a lift-off (a contact interval followed
    by a flight one) the bound falls linearly to ``1 / (ramp_intervals + 1)``: a foot's push
    cannot vanish in one knot (a real contact, and MuJoCo's soft one, stay loaded for
    milliseconds and add an angular impulse the plan does not have).
    """
    for remaining in range(ramp_intervals):
        after = k + remaining + 1
        if after < len(contact) and not contact[after]:
            return (remaining + 1) / (ramp_intervals + 1)
    return 1.0


def solve_accepted(status: str, max_constraint_violation: float, strict_tolerance: float) -> bool:
    """Return whether a solve is good enough to become a gait (see the module docstring)."""
    if status == SUCCESS_STATUS:
        return True
    return status == ACCEPTABLE_STATUS and max_constraint_violation <= strict_tolerance


class TrajoptFailedError(RuntimeError):
    """IPOPT did not find a feasible optimum; carries the solver's status."""

    def __init__(self, message: str, status: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class KnotTrajectory:
    """The optimizer's solution on its knots (SI units, planar model coordinates).

    Attributes:
        t: (K+1,) knot times from 0.
        q: (K+1, NQ) configurations.
        v: (K+1, NQ) velocities (``v_k`` is the velocity reached at knot ``k``).
        tau: (K, NU) per-motor torques of each interval.
        f: (K, GROUND_FORCE_SIZE) ground forces on the pairs [front x, z, rear x, z] of each
            interval.
        interval_contacts: (K, 2) bool, pairs in contact during each interval.
        knot_contacts: (K+1, 2) bool, pairs held at their footholds at each knot.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    interval_contacts: np.ndarray
    knot_contacts: np.ndarray


@dataclass
class SolveReport:
    """How a solve went."""

    status: str
    success: bool
    solve_time_s: float
    """IPOPT's run (function evaluations and linear algebra)."""
    build_time_s: float
    """Building the symbolic NLP and the solver (derivatives, expansion to SX)."""
    iterations: int
    cost: float
    max_constraint_violation: float
    ipopt_options: dict[str, Any] = field(default_factory=dict)


class JumpTrajectoryOptimizer:
    """Builds the NLP of a :class:`JumpProblem` once; :meth:`solve` runs IPOPT on it."""

    def __init__(
        self, problem: JumpProblem, settings: TrajoptSettings, model: PlanarModel
    ) -> None:
        build_start = time.perf_counter()
        self.problem = problem
        self.settings = settings
        self.model = model
        self._force_scale_n = model.total_mass_kg * model.params.gravity_m_s2
        self._w: list[ca.SX] = []
        self._w_lb: list[np.ndarray] = []
        self._w_ub: list[np.ndarray] = []
        self._g: list[ca.SX] = []
        self._g_lb: list[np.ndarray] = []
        self._g_ub: list[np.ndarray] = []
        self._build()
        self.build_time_s = time.perf_counter() - build_start

    # ---- helpers -------------------------------------------------------------------------
    def _var(self, name: str, n: int, lb: np.ndarray | float, ub: np.ndarray | float) -> ca.SX:
        sym = ca.SX.sym(name, n)
        self._w.append(sym)
        self._w_lb.append(np.broadcast_to(np.asarray(lb, dtype=float), (n,)).copy())
        self._w_ub.append(np.broadcast_to(np.asarray(ub, dtype=float), (n,)).copy())
        return sym

    def _constraint(self, expr: ca.SX, lb: np.ndarray | float, ub: np.ndarray | float) -> None:
        n = expr.numel()
        self._g.append(ca.reshape(expr, n, 1))
        self._g_lb.append(np.broadcast_to(np.asarray(lb, dtype=float), (n,)).copy())
        self._g_ub.append(np.broadcast_to(np.asarray(ub, dtype=float), (n,)).copy())

    # ---- the NLP ---------------------------------------------------------------------------
    def _build(self) -> None:
        problem, settings, params = self.problem, self.settings, self.model.params
        fns = self.model.casadi_functions()
        mass_matrix, nle = fns["mass_matrix"], fns["nonlinear_effects"]
        feet, jac = fns["foot_positions"], fns["foot_jacobians"]
        knees, corners = fns["knee_positions"], fns["trunk_corners"]
        actuation = ca.DM(self.model.actuation_matrix())
        h = problem.knot_step_s
        num = problem.num_intervals
        free_base = np.full(BASE_COORDINATES, np.inf)
        q_lo = np.concatenate((-free_base, params.joint_lower_rad))
        q_hi = np.concatenate((free_base, params.joint_upper_rad))
        v_max = np.concatenate((free_base, params.joint_velocity_limit_rad_s))
        # planned below the motors' limit: the rest is the feedback's (MPC, PD) headroom
        tau_max = settings.torque_limit_fraction * np.asarray(params.joint_torque_limit_nm)
        interval_contacts = problem.interval_contacts()
        knot_contacts = problem.knot_contacts()
        radius = params.foot_radius_m

        nq, nu = PlanarModel.NQ, PlanarModel.NU
        q = [self._var(f"q{k}", nq, q_lo, q_hi) for k in range(num + 1)]
        v = [self._var(f"v{k}", nq, -v_max, v_max) for k in range(num + 1)]
        tau = [self._var(f"tau{k}", nu, -tau_max, tau_max) for k in range(num)]
        # Forces in units of body weight (conditioning); zero-bounded when not in contact.
        f_scaled = []
        fz_lo = settings.normal_force_min_n / self._force_scale_n
        fz_hi = settings.normal_force_max_n / self._force_scale_n
        ramp_intervals = round(settings.liftoff_ramp_s / h)
        for k in range(num):
            lb, ub = np.zeros(GROUND_FORCE_SIZE), np.zeros(GROUND_FORCE_SIZE)
            for leg in range(len(LEGS)):
                if interval_contacts[k, leg]:
                    pair = slice(FORCE_COMPONENTS * leg, FORCE_COMPONENTS * (leg + 1))
                    fz_max = fz_hi * _liftoff_ramp(interval_contacts[:, leg], k, ramp_intervals)
                    lb[pair] = (-fz_max, min(fz_lo, fz_max))
                    ub[pair] = (fz_max, fz_max)
            f_scaled.append(self._var(f"f{k}", GROUND_FORCE_SIZE, lb, ub))
        self._q, self._v, self._tau, self._f_scaled = q, v, tau, f_scaled

        # ---- dynamics (eq. 1) and integration
        for k in range(num):
            a_k = (v[k + 1] - v[k]) / h
            f_k = self._force_scale_n * f_scaled[k]
            residual = (
                mass_matrix(q[k]) @ a_k + nle(q[k], v[k]) - actuation @ tau[k] - jac(q[k]).T @ f_k
            )
            self._constraint(residual, 0.0, 0.0)
            self._constraint(q[k + 1] - q[k] - h * v[k + 1], 0.0, 0.0)

        # ---- friction cone |fx| <= mu fz (linear)
        mu = settings.friction_coefficient
        for k in range(num):
            for leg in range(len(LEGS)):
                if interval_contacts[k, leg]:
                    fx = f_scaled[k][FORCE_COMPONENTS * leg]
                    fz = f_scaled[k][FORCE_COMPONENTS * leg + 1]
                    self._constraint(ca.vertcat(mu * fz - fx, mu * fz + fx), 0.0, np.inf)

        # ---- foot positions: footholds in contact, never below the stone top otherwise
        for k in range(num + 1):
            p = feet(q[k])
            for leg in range(len(LEGS)):
                if knot_contacts[k, leg]:
                    self._constraint(p[2 * leg : 2 * leg + 2], problem.footholds_m[leg],
                                     problem.footholds_m[leg])
                else:
                    self._constraint(p[2 * leg + 1], radius, np.inf)

        # ---- geometric constraints: trunk and knees clear of the stones, legs do not cross,
        # feet stay below the trunk.
        for k in range(num + 1):
            c = corners(q[k])
            self._constraint(c[1::2], settings.trunk_clearance_m, np.inf)
            kn = knees(q[k])
            self._constraint(kn[1::2], settings.knee_clearance_m, np.inf)
            body = ca.vertcat(ca.DM.zeros(BASE_COORDINATES), q[k][BASE_COORDINATES:])
            feet_body, knees_body = feet(body), knees(body)
            self._constraint(
                ca.vertcat(feet_body[0] - feet_body[2], knees_body[0] - knees_body[2]),
                settings.leg_separation_m,
                np.inf,
            )
            self._constraint(feet_body[1::2], -np.inf, -settings.foot_below_trunk_m)

        # ---- pre-landing configuration: zero joint velocity over the last knots of a flight
        bounds = problem.phase_boundaries()
        n_pre = settings.prelanding_knots
        for i, phase in enumerate(problem.phases):
            if phase.name == "flight":
                end = bounds[i + 1]
                for k in range(max(bounds[i], end - n_pre + 1), end + 1):
                    self._constraint(v[k][BASE_COORDINATES:], 0.0, 0.0)

        # ---- boundary conditions
        if problem.kind == "periodic":
            shift = ca.DM.zeros(nq)
            shift[0] = problem.distance_m
            self._constraint(q[num] - q[0] - shift, 0.0, 0.0)
            self._constraint(v[num] - v[0], 0.0, 0.0)
        if problem.initial_state is not None:
            self._constraint(q[0] - problem.initial_state[0], 0.0, 0.0)
            self._constraint(v[0] - problem.initial_state[1], 0.0, 0.0)
        if problem.final_state is not None:
            self._constraint(q[num] - problem.final_state[0], 0.0, 0.0)
            self._constraint(v[num] - problem.final_state[1], 0.0, 0.0)
        for k in range(num + 1 - problem.rest_final_knots, num + 1):
            if k < num:
                self._constraint(v[k], 0.0, 0.0)

        # ---- cost of eq. (2)
        q_ref = ca.DM(problem.joint_reference_rad)
        cost_knots = num if problem.kind == "periodic" else num + 1
        cost = 0
        for k in range(cost_knots):
            cost += settings.joint_position_weight * ca.sumsqr(q[k][BASE_COORDINATES:] - q_ref)
        for k in range(num):
            cost += settings.torque_weight * ca.sumsqr(tau[k])
        self._cost = cost

        self._nlp = {"x": ca.vertcat(*self._w), "f": cost, "g": ca.vertcat(*self._g)}
        self.lbx = np.concatenate(self._w_lb)
        self.ubx = np.concatenate(self._w_ub)
        self.lbg = np.concatenate(self._g_lb)
        self.ubg = np.concatenate(self._g_ub)
        self._unpack = ca.Function(
            "unpack",
            [self._nlp["x"]],
            [ca.horzcat(*q).T, ca.horzcat(*v).T, ca.horzcat(*tau).T, ca.horzcat(*f_scaled).T],
        )
        self._pack = ca.Function(
            "pack",
            [ca.horzcat(*q).T, ca.horzcat(*v).T, ca.horzcat(*tau).T, ca.horzcat(*f_scaled).T],
            [self._nlp["x"]],
        )

    def pack_guess(
        self, q: np.ndarray, v: np.ndarray | None, tau: np.ndarray | None, f: np.ndarray
    ) -> np.ndarray:
        """Return a decision vector from knot arrays (``v`` from finite differences if None)."""
        h = self.problem.knot_step_s
        if v is None:
            v = np.zeros_like(q)
            v[1:] = np.diff(q, axis=0) / h
            v[0] = v[-1] if self.problem.kind == "periodic" else v[1]
        tau = np.zeros((len(q) - 1, PlanarModel.NU)) if tau is None else tau
        return np.asarray(self._pack(q, v, tau, f / self._force_scale_n)).ravel()

    def solve(self, x0: np.ndarray, print_level: int | None = None) -> tuple[KnotTrajectory,
                                                                              SolveReport]:
        """Run IPOPT from ``x0`` (see :meth:`pack_guess`).

        Args:
            x0: initial decision vector.
            print_level: overrides ``ipopt.print_level``; 0 silences IPOPT entirely (also its
                banner, option ``sb``).

        Raises:
            TrajoptFailedError: when IPOPT stops without a (locally) optimal feasible point,
                naming its status; also at the acceptable level with a constraint violation
                above the strict ``constr_viol_tol``.
        """
        options = dict(self.settings.ipopt_options)
        if print_level is not None:
            options["print_level"] = print_level
        if options.get("print_level") == 0:
            options["sb"] = "yes"
        setup_start = time.perf_counter()
        solver = ca.nlpsol(
            "jump_trajopt",
            "ipopt",
            self._nlp,
            {"ipopt": options, "print_time": False, "error_on_fail": False},
        )
        setup_time = time.perf_counter() - setup_start
        start = time.perf_counter()
        sol = solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        solve_time = time.perf_counter() - start
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        g = np.asarray(sol["g"]).ravel()
        x = np.asarray(sol["x"]).ravel()
        violation = float(
            max(
                np.max(np.maximum(self.lbg - g, 0.0), initial=0.0),
                np.max(np.maximum(g - self.ubg, 0.0), initial=0.0),
                np.max(np.maximum(self.lbx - x, 0.0), initial=0.0),
                np.max(np.maximum(x - self.ubx, 0.0), initial=0.0),
            )
        )
        report = SolveReport(
            status=status,
            success=bool(stats.get("success", False)),
            solve_time_s=solve_time,
            build_time_s=self.build_time_s + setup_time,
            iterations=int(stats.get("iter_count", -1)),
            cost=float(sol["f"]),
            max_constraint_violation=violation,
            ipopt_options=options,
        )
        strict = float(options.get("constr_viol_tol", IPOPT_DEFAULT_CONSTR_VIOL_TOL))
        if not solve_accepted(status, violation, strict):
            why = (f" above constr_viol_tol {strict:.0e}" if status == ACCEPTABLE_STATUS else "")
            raise TrajoptFailedError(
                f"IPOPT failed on the {self.problem.kind} jump of D = {self.problem.distance_m} m: "
                f"status {status} after {report.iterations} iterations "
                f"({solve_time:.1f} s, max constraint violation {violation:.2e}{why})",
                status,
            )
        q, v, tau, f_scaled = (np.asarray(a) for a in self._unpack(x))
        trajectory = KnotTrajectory(
            t=self.problem.knot_times_s(),
            q=q,
            v=v,
            tau=tau,
            f=f_scaled * self._force_scale_n,
            interval_contacts=self.problem.interval_contacts(),
            knot_contacts=self.problem.knot_contacts(),
        )
        return trajectory, report
