"""The jumping MPC: horizon, condensed QP, OSQP, and the torque correction of eq. (delta_MPC).

:class:`JumpingMpc` is the pure core the MPC node (and the lockstep harness) calls at its rate:
``solve(table, time_in_reference_s, q, v)`` on the jump reference's :class:`~jump_mpc.
horizon_reference.HorizonTable` with the measured planar state returns a
:class:`MpcResult` holding the optimal forces and the per-motor correction::

    delta_tau = joint_torques_from_forces(q_measured, f* - f_d)     (eq. 7, legs in contact)

``f*`` and ``f_d`` are the first horizon step's optimal and reference forces (``f_d`` the
reference's mean force over that step, the same quantity the QP tracks, so ``delta_tau`` is 0
when the MPC agrees with the reference). Legs not in contact in the first step get 0.

Fallback: a solve that OSQP does not report solved (a cap reached, infeasible, non-finite) is
returned with ``ok = False``, ``forces_n = f_d`` and ``delta_tau_nm = 0``: the robot then runs
on the reference forces (PD + feed-forward), never on a garbage iterate. The next solve then
warm-starts from the reference forces instead of the shifted previous solution.

Warm start: each solve starts OSQP from the previous solution shifted by one horizon step (its
last step repeated), primal and dual, since solves come one step (``1 / rate_hz``) apart.

Payload weights: :meth:`JumpingMpc.reset` (a new run) takes the standing robot's weighing; at or
above ``settings.payload_weights.threshold_kg`` the run is solved with the CoM velocity weights
multiplied (``config/mpc_node.yaml``).

Integral action: each solve measures the previous solve's prediction of now and updates the
disturbance estimate (:mod:`jump_mpc.disturbance`) before it predicts; :meth:`JumpingMpc.reset`
forgets it (a new run), a failed solve only the warm start and the prediction.

Torque rows (``settings.torque_limit.steps`` > 0): the QP keeps each motor's
``tau_d + T(q) (f - f_d)`` within the URDF's limit (the planar model's) minus
``settings.torque_limit.margin_nm`` (:mod:`jump_mpc.condensed_qp`), ``T`` at the measured ``q``
(:meth:`JumpingMpc.torque_map`, which then also maps the correction to ``delta_tau``).

The measured state must be in the reference's coordinates (the caller shifts a course position
into the gait's stone frame) and the time in the reference's clock.
"""

from __future__ import annotations

import enum
import functools
import time
from dataclasses import dataclass

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.planar_model import PlanarModel
from jump_mpc.condensed_qp import (
    ROWS_PER_STEP,
    CondensedQp,
    CondensedQpBuilder,
    project_to_bounds,
)
from jump_mpc.disturbance import DISTURBANCE_SIZE, DisturbanceEstimator, Prediction
from jump_mpc.horizon_reference import Horizon, HorizonTable
from jump_mpc.mpc_settings import MpcSettings
from jump_mpc.osqp_solver import DenseQpSolver, QpStatus
from jump_mpc.srb_model import FORCE_SIZE, GRAVITY_INDEX, STATE_SIZE, SrbParams, srb_state


class MpcInputError(ValueError):
    """Malformed input to a solve; the message names the input and the problem."""


class MpcStatus(enum.Enum):
    """Outcome of one MPC solve."""

    SOLVED = "solved"
    SOLVED_INACCURATE = "solved inaccurate"
    FAILED = "failed"


@dataclass(eq=False)
class MpcResult:
    """One MPC solve (SI units).

    Not frozen, as :class:`~jump_mpc.osqp_solver.QpSolution`: its ``__init__`` runs on every
    solve; nothing writes to it.

    Attributes:
        status: :class:`MpcStatus`; FAILED means the fields below hold the reference fallback.
        solver_status: OSQP's own status text.
        forces_n: ``f*`` (4,) of the first step ``[front fx, fz, rear fx, fz]`` (f_d on failure).
        reference_forces_n: ``f_d`` (4,) of the first step.
        delta_tau_nm: (4,) per-motor correction ``[front thigh, front calf, rear thigh, rear
            calf]`` (zeros on failure).
        contact: (2,) bool, legs in contact in the first step.
        predicted_forces_n: (N, 4) the whole optimal ``F`` (``F_d`` on failure).
        horizon: the reference horizon of this solve.
        solve_time_s: the whole solve, wall clock: from :meth:`JumpingMpc.solve`'s entry
            (its checks and the SRB state) or :meth:`JumpingMpc.solve_srb_state`'s, through
            horizon, build, OSQP, projection and torque map.
        osqp_time_s: OSQP's own run time.
        iterations: OSQP iterations.
        disturbance: (3,) the estimate this solve predicted with (com_vx, com_vz m/s^2,
            pitch_rate rad/s^2).
        qp: the solve's condensed QP.
    """

    status: MpcStatus
    solver_status: str
    forces_n: np.ndarray
    reference_forces_n: np.ndarray
    delta_tau_nm: np.ndarray
    contact: np.ndarray
    predicted_forces_n: np.ndarray
    horizon: Horizon
    solve_time_s: float
    osqp_time_s: float
    iterations: int
    disturbance: np.ndarray
    qp: CondensedQp

    @property
    def ok(self) -> bool:
        """Whether the forces are the MPC's (not the fallback)."""
        return self.status is not MpcStatus.FAILED

    @functools.cached_property
    def predicted_states(self) -> np.ndarray:
        """(N, 7) ``x_1 .. x_N`` predicted under ``predicted_forces_n`` (on demand)."""
        return self.qp.predicted_states(self.predicted_forces_n.reshape(-1))


_STATUS = {
    QpStatus.SOLVED: MpcStatus.SOLVED,
    QpStatus.SOLVED_INACCURATE: MpcStatus.SOLVED_INACCURATE,
}


def _measured(name: str, value: object) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (PlanarModel.NQ,):
        raise MpcInputError(f"measured {name} must have shape ({PlanarModel.NQ},), got "
                            f"{array.shape}")
    if not all_finite(array):
        raise MpcInputError(f"measured {name} is not finite: {array.tolist()}")
    return array


class JumpingMpc:
    """Single-rigid-body MPC of the jump, one instance per control loop (not thread-safe).

    Args:
        model: the planar model (nominal robot: mass, CoM, inertia, force-to-torque map).
        settings: weights, force limits, OSQP options (``config/mpc_node.yaml``).
        rate_hz: solve rate; one horizon step lasts ``1 / rate_hz``.
        horizon_steps: N, fixes the QP's size.

    Raises:
        ValueError: ``rate_hz`` not finite and > 0, ``horizon_steps`` < 1, more torque rows'
            steps than ``horizon_steps`` or a torque margin not below every motor's limit.
    """

    def __init__(
        self, model: PlanarModel, settings: MpcSettings, rate_hz: float, horizon_steps: int
    ) -> None:
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be finite and > 0, got {rate_hz}")
        if isinstance(horizon_steps, bool) or int(horizon_steps) != horizon_steps or (
            horizon_steps < 1
        ):
            raise ValueError(f"horizon_steps must be an integer >= 1, got {horizon_steps}")
        self.model = model
        self.settings = settings
        self.step_s = 1.0 / float(rate_hz)
        self.horizon_steps = int(horizon_steps)
        self.params = SrbParams.from_planar_model(model)
        self.torque_limit_nm = (
            np.asarray(model.params.joint_torque_limit_nm) - settings.torque_limit.margin_nm
        )
        """(4,) each motor's limit on the MPC's feed-forward: the URDF's minus the margin."""
        if settings.torque_limit.steps and not np.all(self.torque_limit_nm > 0.0):
            raise ValueError(
                f"torque_limit.margin_nm {settings.torque_limit.margin_nm} leaves no torque "
                f"under the motors' limits {model.params.joint_torque_limit_nm}"
            )
        weight_sets = {False: settings}
        if settings.payload_weights.com_velocity_multiplier != 1.0:
            weight_sets[True] = settings.with_payload_weights()
        self._builders = {
            loaded: CondensedQpBuilder(
                self.horizon_steps, self.params, weights, torque_limit_nm=self.torque_limit_nm,
                step_s=self.step_s,
            )
            for loaded, weights in weight_sets.items()
        }
        """The QP builders of the nominal weights (False) and a payload's (True, if they
        differ): the weights are in each one's precomputed products."""
        self._builder = self._builders[False]
        self.payload_weights = False
        """Whether this run is solved with the payload weights (:meth:`reset`)."""
        self._constraints = self._builder.constraint_matrix
        self._torque_rows = self._builder.torque_steps > 0
        self._solver = DenseQpSolver(
            self._constraints, settings.osqp, variable_entries=self._builder.torque_pattern
        )
        self._motor_share = 1.0 / model.params.motors_per_pair
        self._data = model.create_data()
        """This MPC's own evaluation buffers (the state's CoM, eq. 7's map): no model lock."""
        self._torques_of_forces = self._data.bind("leg_joint_torques_from_force")
        self.disturbance = DisturbanceEstimator(settings.disturbance)
        self._estimating = settings.disturbance.enabled
        """Whether solves predict for the estimate (off: no prediction is measured or kept)."""
        self._no_disturbance = np.zeros(DISTURBANCE_SIZE)
        self._no_disturbance.flags.writeable = False
        self._prediction: Prediction | None = None
        self._warm_x: np.ndarray | None = None
        self._warm_y: np.ndarray | None = None

    def reset(self, payload_kg: float | None = None) -> None:
        """Forget the previous solution and the disturbance estimate (a new run).

        The run is solved with the payload weights if ``payload_kg`` (the standing robot's
        weighing; ``None``: none) reaches ``settings.payload_weights.threshold_kg``.
        """
        self._forget_previous_solve()
        self.disturbance.reset()
        self.payload_weights = (
            payload_kg is not None and True in self._builders
            and payload_kg >= self.settings.payload_weights.threshold_kg
        )
        self._builder = self._builders[self.payload_weights]

    def _forget_previous_solve(self) -> None:
        """The next solve warm-starts from the reference and measures no prediction."""
        self._warm_x = self._warm_y = None
        self._prediction = None

    def torque_map(self, q: np.ndarray) -> np.ndarray:
        """Return ``T`` (4, 4) at ``q``: motor torques per force ``[front fx, fz, rear fx, fz]``.

        The massless-leg map of :meth:`~a1_robot.planar_model.PlanarModel.
        joint_torques_from_forces` (``-J_leg,joints^T / motors_per_pair``), block diagonal.
        """
        jacobians = self.model.foot_jacobians(q)
        torque_map = np.zeros((4, 4))
        for leg in range(2):
            joints = slice(3 + 2 * leg, 5 + 2 * leg)
            block = slice(2 * leg, 2 * leg + 2)
            torque_map[block, block] = -self._motor_share * jacobians[leg][:, joints].T
        return torque_map

    def solve(
        self,
        table: HorizonTable,
        time_in_reference_s: float,
        q_measured: np.ndarray,
        v_measured: np.ndarray,
    ) -> MpcResult:
        """Solve the MPC from the measured planar state (see the module docstring).

        Args:
            table: the current jump reference, prepared.
            time_in_reference_s: now, in the reference's clock.
            q_measured: (7,) planar coordinates, in the reference's coordinates.
            v_measured: (7,) their rates.

        Raises:
            MpcInputError: a measured state of the wrong shape or not finite, or a table
                that is not a :class:`HorizonTable`.
            HorizonError: a time outside the reference.
        """
        started = time.perf_counter()
        q = _measured("q", q_measured)
        v = _measured("v", v_measured)
        x = srb_state(self.model, q, v, self._data)
        return self._solve(table, time_in_reference_s, x, q, started)

    def solve_srb_state(
        self,
        table: HorizonTable,
        time_in_reference_s: float,
        x_measured: np.ndarray,
        q_for_torques: np.ndarray,
    ) -> MpcResult:
        """Solve from an SRB state ``x_measured`` (7,); torques use ``q_for_torques`` (7,).

        Raises:
            MpcInputError: not a :class:`HorizonTable`, a state of the wrong shape, not
                finite or with a gravity entry other than the model's.
            HorizonError: a time outside the reference.
        """
        started = time.perf_counter()
        return self._solve(table, time_in_reference_s, x_measured,
                           _measured("q", q_for_torques), started)

    def _solve(
        self,
        table: HorizonTable,
        time_in_reference_s: float,
        x_measured: np.ndarray,
        q: np.ndarray,
        started: float,
    ) -> MpcResult:
        """:meth:`solve_srb_state`, ``q`` checked; ``started``: the clock of ``solve_time_s``."""
        if not isinstance(table, HorizonTable):
            raise MpcInputError(
                f"table must be a HorizonTable (built once per jump reference), got "
                f"{type(table).__name__}"
            )
        x0 = np.asarray(x_measured, dtype=np.float64)
        if x0.shape != (STATE_SIZE,) or not all_finite(x0):
            raise MpcInputError(f"measured SRB state must be finite (7,), got {x0.tolist()}")
        if x0[GRAVITY_INDEX] != self.params.gravity_m_s2:
            raise MpcInputError(
                f"measured SRB state's gravity entry must be {self.params.gravity_m_s2}, got "
                f"{x0[GRAVITY_INDEX]}"
            )
        t0 = table.check_time(time_in_reference_s)
        horizon = table.horizon(t0, self.step_s, self.horizon_steps)
        estimator = self.disturbance
        disturbance = self._no_disturbance
        if self._estimating:
            estimator.update(self._prediction, table, t0, x0 - horizon.x_start)
            disturbance = estimator.acceleration.copy()
        torque_map = self.torque_map(q) if self._torque_rows else None
        qp = self._builder.build(
            horizon, x0, disturbance if self._estimating else None, torque_map
        )
        warm_x, warm_y = self._warm_x, self._warm_y
        if warm_x is None:
            warm_x, warm_y = qp.f_d, None
        solution = self._solver.solve(
            qp.hessian, qp.gradient, qp.lower, qp.upper, warm_x=warm_x, warm_y=warm_y,
            variable_values=qp.torque_values if self._torque_rows else None,
        )
        settings = self.settings
        if solution.ok:
            forces = project_to_bounds(
                solution.x, horizon.contact, settings.friction_coefficient,
                settings.normal_force_min_n, settings.normal_force_max_n,
            )
            self._warm_x = np.concatenate((forces[FORCE_SIZE:], forces[-FORCE_SIZE:]))
            self._warm_y = np.concatenate(
                (solution.y[ROWS_PER_STEP:], solution.y[-ROWS_PER_STEP:])
            )
            status = _STATUS[solution.status]
        else:
            forces = qp.f_d.copy()
            self._forget_previous_solve()
            status = MpcStatus.FAILED
        first = forces[:FORCE_SIZE]
        reference_first = horizon.f_d[0].copy()
        contact = horizon.contact[0].copy()
        if solution.ok:
            # (f - f_d) of the forces that act, in plain floats: numpy's operations on them,
            # without its per-call cost
            correction = [(f - f_d) * acting for f, f_d, acting in zip(
                first.tolist(), reference_first.tolist(), horizon.acting[0].tolist(),
                strict=True)]
            delta_tau = (  # the rows' map when there is one, else the model's (one call each)
                torque_map @ np.array(correction) if torque_map is not None
                else np.array(self._torques_of_forces.values([*q.tolist(), *correction]))
            )
        else:
            delta_tau = np.zeros(4)
        first_step_s = float(horizon.step_durations_s[0])
        if self._estimating and solution.ok and first_step_s > 0.0 and contact.any():
            self._prediction = Prediction(
                table=table, time_s=t0 + first_step_s, step_s=first_step_s,
                deviation=qp.predicted_states(forces)[0] - horizon.x_d[1],
            )
        else:
            self._prediction = None
        return MpcResult(
            status=status,
            solver_status=solution.solver_status,
            forces_n=first.copy(),
            reference_forces_n=reference_first,
            delta_tau_nm=delta_tau,
            contact=contact,
            predicted_forces_n=forces.reshape(-1, FORCE_SIZE),
            horizon=horizon,
            solve_time_s=time.perf_counter() - started,
            osqp_time_s=solution.solve_time_s,
            iterations=solution.iterations,
            disturbance=disturbance,
            qp=qp,
        )

