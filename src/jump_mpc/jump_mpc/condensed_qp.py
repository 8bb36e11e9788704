"""The MPC as a condensed (dense) QP, the paper's eq. (MPC_jumping_to_QP).

Decision variables: ``F = [f_0; ...; f_N-1]`` (4N,), the force of every step (ZOH). The states
are eliminated: ``X = [x_1; ...; x_N] = A_qp x_0 + B_qp F`` (7N,), from the time-varying
``x_k+1 = A_k x_k + B_k f_k``. With ``S`` the diagonal state weights (the last step's times the
terminal multiplier) and ``alpha`` the diagonal force weights, the cost
``(X - X_d)^T S (X - X_d) + (F - F_d)^T alpha (F - F_d)`` is, up to a constant,
``F^T H F / 2 + F^T b`` with::

    H = 2 B_qp^T S B_qp + 2 alpha
    b = 2 B_qp^T S (A_qp x_0 + D - X_d) - 2 alpha F_d

``D = 0`` is the paper's QP. With ``settings.reference_residual_correction`` the prediction is
``X = A_qp x_0 + B_qp F + D``, the model ``x_k+1 = A_k x_k + B_k f_k + d_k`` with the
reference's own residual ``d_k = x_d,k+1 - A_k x_d,k - B_k f_d,k`` (stacked into ``D`` by the same
recursion): the reference is then an exact solution of the model (``x_0 = x_d,0, F = F_d``
gives ``X = X_d``), and the MPC acts on deviations from it through the SRB's sensitivities.
Why: the reference comes from the whole-body model, which the SRB reproduces only in part (the
trunk pitch moves with the legs' own motion, ~0.2 rad over one horizon of the 0.70 m gait under
``f_d``; the optimizer's 5 ms semi-implicit Euler knots offset the CoM by up to ``h dv / 2``, a
few mm). Without the correction the MPC fights those phantom errors even on a robot that tracks
the reference perfectly.

Disturbance (integral action, :mod:`jump_mpc.disturbance`): an estimated constant acceleration
``d`` on ``(com_vx, com_vz, pitch_rate)`` in the steps with a leg in contact adds its response
to the prediction, an affine term like ``D`` (:func:`disturbance_response`); ``H`` does not
change.

Constraints ``c_min <= C F <= c_max``, three rows per leg and step, then four torque rows per
step of the first ``K = settings.torque_limit.steps`` (the friction rows of ``C`` never change,
and the torque rows' sparsity does not: the QP's sparsity never does; the bounds follow the
contact schedule, the torque rows' values the measured configuration):

- ``fx - mu fz <= 0`` and ``fx + mu fz >= 0`` (friction cone) and ``fz_min <= fz <= fz_max``
  for a leg in contact;
- all three rows ``= 0`` for a leg not in contact, i.e. ``fx = fz = 0`` (the variables stay);
- per motor of a leg in contact, ``-L <= tau_d + T (f - f_d) <= L``, with ``T`` (4, 4) the
  massless-leg force-to-torque map at the measured ``q`` (block diagonal: a motor's torque is
  its own leg's force), ``tau_d`` the reference's motor torque over the step and ``L`` the
  motor's limit minus the margin, written ``T f`` within ``[-L, L] - tau_d + T f_d``; a bound
  the reference itself violates is widened to it (``f = f_d`` stays feasible). ``T`` is only
  known at the measured ``q``, so later steps use it too (hence few steps). Each torque row is
  divided by its largest entry (bounds alike), so its entries are at most 1 in size, like the
  placeholders 1 that OSQP's scaling was computed from at setup (:func:`constraint_matrix`;
  OSQP keeps its setup scaling through updates). With the rows, OSQP at eps 1e-5 stops within
  ~1 N m of the exact optimum at the reference (0.1 N m without them; 1e-13 at eps 1e-9).

Cost of a build (once per solve, at 30 Hz; the build, not OSQP, used to be most of a solve):

- :class:`CondensedQpBuilder` keeps what depends only on N, the settings and the SRB parameters
  (``C``, ``S``, the bounds of legs in contact, ``A_c`` and its powers).
- ``A_qp``, ``B_qp`` and ``D`` come in closed form, vectorized over the steps, instead of the
  recursion over them (:func:`prediction_matrices`): every ``A_k`` is ``exp(A_c dt_k)`` of the
  same ``A_c``, so the products of the recursion are exponentials too; and ``D``, the recursion
  of the residuals, is the reference's own prediction error ``X_d - A_qp x_d,0 - B_qp F_d`` (by
  induction over the steps). ``H`` and ``b`` are the recursion's to rounding (~1e-15
  relative); OSQP's solution then agrees to ~1e-8 of the forces (its iterations amplify
  last-bit changes of ``H`` and ``b`` that much, whatever changes them).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from jump_mpc.horizon_reference import Horizon
from jump_mpc.mpc_settings import MpcSettings
from jump_mpc.srb_model import (
    FORCE_SIZE,
    GRAVITY_INDEX,
    POSITION_ROWS,
    STATE_SIZE,
    VELOCITY_ROWS,
    SrbParams,
    ZeroOrderHold,
    continuous_state_matrix,
    input_matrices,
    velocity_input_rows,
)

ROWS_PER_LEG = 3
ROWS_PER_STEP = 2 * ROWS_PER_LEG
"""Friction and normal-force rows of one step."""
TORQUE_ROWS_PER_STEP = 4
"""One per planar motor: front thigh, front calf, rear thigh, rear calf."""
MOTOR_LEG = (0, 0, 1, 1)
"""Leg (front 0, rear 1) of each motor row."""
FORCE_BOUNDS_KEPT = 256
"""Contact schedules whose force bounds a builder keeps (a run sees a few dozen)."""


@dataclass(frozen=True)
class CondensedQp:
    """One solve's QP (dense numpy arrays).

    Attributes:
        hessian: ``H`` (4N, 4N), symmetric positive definite.
        gradient: ``b`` (4N,).
        base_constraints: the builder's ``C`` (6N + 4K, 4N), its torque rows placeholders.
        torque_values: (8K,) the torque rows' entries of this solve (``T``'s blocks, rows
            scaled), in the row-major order of :func:`torque_pattern`'s entries.
        lower: ``c_min`` (6N + 4K,), ``-inf`` where unbounded.
        upper: ``c_max`` (6N + 4K,), ``+inf`` where unbounded.
        a_qp: ``A_qp`` (7N, 7).
        b_qp: ``B_qp`` (7N, 4N).
        free_response: ``A_qp x_0 + D + W d`` (7N,), the prediction under ``F = 0`` (``W d``
            the disturbance's response).
        x0: the current state (7,).
        x_d: ``X_d`` (7N,), the reference at the ends of the steps.
        f_d: ``F_d`` (4N,).
        contact: (N, 2) bool, legs whose force may act per step.
        disturbance_response: ``W d`` (7N,), the disturbance's share of ``free_response``.
    """

    hessian: np.ndarray
    gradient: np.ndarray
    base_constraints: np.ndarray
    torque_values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    a_qp: np.ndarray
    b_qp: np.ndarray
    free_response: np.ndarray
    x0: np.ndarray
    x_d: np.ndarray
    f_d: np.ndarray
    contact: np.ndarray
    disturbance_response: np.ndarray

    @property
    def constraint_matrix(self) -> np.ndarray:
        """``C`` (6N + 4K, 4N) of this solve (assembled on demand; OSQP takes its values)."""
        constraints = self.base_constraints.copy()
        num_steps = constraints.shape[1] // FORCE_SIZE
        torque_steps = (len(constraints) - ROWS_PER_STEP * num_steps) // TORQUE_ROWS_PER_STEP
        constraints[np.nonzero(torque_pattern(num_steps, torque_steps))] = self.torque_values
        return constraints

    @property
    def offset(self) -> np.ndarray:
        """``D`` (7N,), the stacked reference residuals (zeros without the correction).

        Derived on demand: a build keeps the free response, which is what a solve uses.
        """
        return self.free_response - self.a_qp @ self.x0 - self.disturbance_response

    def predicted_states(self, forces: np.ndarray) -> np.ndarray:
        """Return ``X`` (N, 7) for forces ``F`` (4N,): ``A_qp x_0 + B_qp F + D + W d``."""
        return (self.free_response + self.b_qp @ forces).reshape(-1, STATE_SIZE)


def torque_block_pattern() -> np.ndarray:
    """Return the (4, 4) bool entries of ``T`` that can be non-zero: a motor's own leg's force."""
    legs = np.repeat(np.arange(2), 2)
    return np.asarray(MOTOR_LEG)[:, np.newaxis] == legs[np.newaxis, :]


def torque_pattern(num_steps: int, torque_steps: int) -> np.ndarray:
    """Return the (6N + 4K, 4N) bool mask of the torque rows' entries (``T``'s blocks)."""
    mask = np.zeros(
        (ROWS_PER_STEP * num_steps + TORQUE_ROWS_PER_STEP * torque_steps, FORCE_SIZE * num_steps),
        dtype=bool,
    )
    block = torque_block_pattern()
    for k in range(torque_steps):
        row = ROWS_PER_STEP * num_steps + TORQUE_ROWS_PER_STEP * k
        mask[row : row + TORQUE_ROWS_PER_STEP, FORCE_SIZE * k : FORCE_SIZE * (k + 1)] = block
    return mask


def constraint_matrix(
    num_steps: int, friction_coefficient: float, torque_steps: int = 0
) -> np.ndarray:
    """Return ``C`` (6N + 4K, 4N): per step and leg, rows ``fx - mu fz``, ``fx + mu fz``, ``fz``.

    The ``4K`` torque rows after them hold placeholders 1 on :func:`torque_pattern` (their
    values are each solve's ``T``, rows scaled to a largest entry of 1:
    :meth:`CondensedQpBuilder.build`).
    """
    rows = np.zeros(
        (ROWS_PER_STEP * num_steps + TORQUE_ROWS_PER_STEP * torque_steps, FORCE_SIZE * num_steps)
    )
    for k in range(num_steps):
        for leg in range(2):
            row = ROWS_PER_STEP * k + ROWS_PER_LEG * leg
            fx = FORCE_SIZE * k + 2 * leg
            rows[row, fx : fx + 2] = (1.0, -friction_coefficient)
            rows[row + 1, fx : fx + 2] = (1.0, friction_coefficient)
            rows[row + 2, fx + 1] = 1.0
    rows[torque_pattern(num_steps, torque_steps)] = 1.0
    return rows


def step_input_matrices(horizon: Horizon, params: SrbParams) -> np.ndarray:
    """Return the continuous ``B_c`` (N, 7, 4) of every step, zero for legs not in contact.

    A leg's force cannot act when not in contact (it is also bounded to 0), so a step in flight
    is ballistic whatever the solver returns. The QP reads only their
    :func:`~jump_mpc.srb_model.velocity_input_rows` (:func:`step_velocity_rows`).
    """
    return input_matrices(params, horizon.pitch_gains, np.repeat(horizon.contact, 2, axis=1))


def step_velocity_rows(horizon: Horizon, params: SrbParams) -> np.ndarray:
    """Return the non-zero rows (N, 3, 4) of :func:`step_input_matrices`."""
    return velocity_input_rows(params, horizon.pitch_gains, horizon.acting)


def step_matrices(horizon: Horizon, params: SrbParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the discrete ``A_k`` (N, 7, 7) and ``B_k`` (N, 7, 4) of every step.

    ``B_k``'s columns of a leg not in contact are zero (:func:`step_input_matrices`). The QP
    does not need them (:func:`prediction_matrices` is their products in closed form).
    """
    zoh = ZeroOrderHold(continuous_state_matrix())
    return zoh.discretize(step_input_matrices(horizon, params), horizon.step_durations_s)


def prediction_matrices(
    zoh: ZeroOrderHold, velocity_rows: np.ndarray, durations_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``A_qp`` (7N, 7) and ``B_qp`` (7N, 4N) such that ``X = A_qp x_0 + B_qp F``.

    Closed form of the recursion ``x_k+1 = A_k x_k + B_k f_k`` (``A_k = exp(A_c dt_k)``, ``B_k``
    the ZOH of ``B_c,k``), vectorized over the steps. With ``S_k = dt_0 + ... + dt_k`` the end
    of step k, ``A_k ... A_0 = exp(A_c S_k)``, and the force held over step ``j <= k`` acts on
    ``x_k+1`` through ``exp(A_c (S_k - S_j)) B_j = dt_j (B_c,j + (S_k - M_j) A_c B_c,j)``, with
    ``M_j = S_j - dt_j / 2`` the middle of step j (expand the exponentials; ``A_c^2 B_c = 0``):
    the impulse changes the velocities, which move the positions from mid-step on
    (:func:`input_response`).

    Args:
        zoh: the ZOH of the SRB's ``A_c`` (:func:`input_response`).
        velocity_rows: (N, 3, 4) the steps' :func:`~jump_mpc.srb_model.velocity_input_rows`.
        durations_s: (N,) the steps' durations.
    """
    ends = np.cumsum(durations_s)
    return (
        zoh.transition(ends).reshape(-1, STATE_SIZE),
        input_response(velocity_rows, durations_s, ends, ends - durations_s / 2.0),
    )


def input_response(
    velocity_rows: np.ndarray, durations_s: np.ndarray, ends_s: np.ndarray, middles_s: np.ndarray
) -> np.ndarray:
    """Return ``B_qp`` (7N, 4N) of :func:`prediction_matrices`.

    For the SRB ``B_c,j`` is its velocity rows ``V_j`` and ``A_c B_c,j`` those rows moved up
    into the position rows, so block ``(k, j <= k)`` is ``V_j`` times the impulse ``dt_j`` in
    the velocity rows and times the lever ``dt_j (S_k - M_j)`` in the position rows: two
    broadcast products over the whole matrix. (:class:`CondensedQpBuilder` checks that
    structure of ``A_c`` and ``B_c`` once.)

    Args:
        velocity_rows: (N, 3, 4) the steps' ``V_j``.
        durations_s: (N,) ``dt_j``.
        ends_s: (N,) ``S_k``, the running sum of the durations.
        middles_s: (N,) ``M_j = S_j - dt_j / 2``.
    """
    num_steps = len(durations_s)
    columns = FORCE_SIZE * num_steps
    # per column (j, force) of B_qp, so that each product runs along whole block rows
    column_durations, column_middles = np.repeat((durations_s, middles_s), FORCE_SIZE, axis=1)
    gains = np.empty((num_steps, 2, columns))  # [k, (lever, impulse), (j, force)]
    impulse = np.multiply(_lower_block_triangle(num_steps), column_durations, out=gains[:, 1])
    np.multiply(impulse, ends_s[:, np.newaxis] - column_middles, out=gains[:, 0])
    b_qp = np.empty((num_steps, STATE_SIZE, columns))  # [k, state, (j, force)]
    b_qp[:, GRAVITY_INDEX] = 0.0
    rows_by_state = velocity_rows.transpose(1, 0, 2).reshape(-1, columns)  # V_j's row i
    # position rows, then velocity rows (srb_model's layout): a (2, 3) view of the six rows
    moved = b_qp[:, POSITION_ROWS.start : VELOCITY_ROWS.stop].reshape(num_steps, 2, -1, columns)
    np.multiply(gains[:, :, np.newaxis, :], rows_by_state, out=moved)
    return b_qp.reshape(STATE_SIZE * num_steps, columns)


def disturbance_response(
    durations_s: np.ndarray, in_contact: np.ndarray, disturbance: np.ndarray
) -> np.ndarray:
    """Return ``W d`` (7N,): the prediction's response to ``d`` held in the contact steps.

    ``d`` (3,) accelerates ``(com_vx, com_vz, pitch_rate)`` (m/s^2, m/s^2, rad/s^2) over each
    step ``j`` with ``in_contact[j]``; as a force column of :func:`prediction_matrices`, it
    changes the velocities at ``x_k+1`` (``j <= k``) by ``dt_j d`` and the positions by
    ``dt_j (S_k - M_j) d``.
    """
    durations = np.asarray(durations_s, dtype=np.float64)
    num_steps = len(durations)
    ends = np.cumsum(durations)
    held = np.where(in_contact, durations, 0.0)
    below = np.tri(num_steps)
    velocity_gain = below @ held
    position_gain = (below * (ends[:, np.newaxis] - (ends - durations / 2.0))) @ held
    response = np.zeros((num_steps, STATE_SIZE))
    response[:, POSITION_ROWS] = position_gain[:, np.newaxis] * disturbance
    response[:, VELOCITY_ROWS] = velocity_gain[:, np.newaxis] * disturbance
    return response.reshape(-1)


@functools.cache
def _lower_block_triangle(num_steps: int) -> np.ndarray:
    """Return the (N, 4N) ones of the columns of steps ``j <= k`` in block row ``k``.

    Kept: the same for every build.
    """
    ones = np.repeat(np.tri(num_steps), FORCE_SIZE, axis=1)
    ones.flags.writeable = False
    return ones


def state_weight_diagonal(settings: MpcSettings, num_steps: int) -> np.ndarray:
    """Return the diagonal of ``S`` (7N,): the state weights, the last step's multiplied."""
    per_step = np.zeros(STATE_SIZE)
    per_step[:GRAVITY_INDEX] = settings.state_weights
    weights = np.tile(per_step, (num_steps, 1))
    weights[-1] *= settings.terminal_weight_multiplier
    return weights.reshape(-1)


_LOWER_UPPER = np.array([-1.0, 1.0])[:, np.newaxis, np.newaxis]
"""Signs of ``(c_min, c_max)``, stacked along a first axis."""
_NO_VALUES = np.zeros(0)
_NO_VALUES.flags.writeable = False


class CondensedQpBuilder:
    """Builds the condensed QP of each solve of one MPC (N, settings and SRB parameters fixed).

    What depends only on those (``C``, ``2 S``, ``2 alpha``, the bounds of legs in contact, the
    ZOH of ``A_c``) is computed here once, so a build does only what the horizon and ``x0``
    change.

    Args:
        num_steps: N.
        params: SRB mass and gravity.
        settings: weights, force limits, torque rows ``K``.
        constraints: ``C`` if the caller keeps it (it depends only on N, mu and K), else built.
        torque_limit_nm: (4,) each motor's limit ``L`` (the URDF's minus the margin), needed
            when ``K > 0``.

    Raises:
        ValueError: ``K`` > N, or ``K > 0`` without a positive ``torque_limit_nm``.
    """

    def __init__(
        self,
        num_steps: int,
        params: SrbParams,
        settings: MpcSettings,
        constraints: np.ndarray | None = None,
        torque_limit_nm: np.ndarray | None = None,
    ) -> None:
        self.num_steps = num_steps
        self.params = params
        self.settings = settings
        self.torque_steps = settings.torque_limit.steps
        if self.torque_steps > num_steps:
            raise ValueError(
                f"torque_limit.steps {self.torque_steps} exceeds the horizon's {num_steps}"
            )
        if self.torque_steps and (
            torque_limit_nm is None or np.shape(torque_limit_nm) != (TORQUE_ROWS_PER_STEP,)
            or not np.all(np.asarray(torque_limit_nm) > 0.0)
        ):
            raise ValueError(f"torque rows need a positive (4,) torque_limit_nm, got "
                             f"{torque_limit_nm}")
        self._torque_limit_nm = (
            None if torque_limit_nm is None else np.asarray(torque_limit_nm, dtype=np.float64)
        )
        if constraints is None:
            constraints = constraint_matrix(
                num_steps, settings.friction_coefficient, self.torque_steps
            )
        self.constraint_matrix = constraints
        self.torque_pattern = torque_pattern(num_steps, self.torque_steps)
        block_rows, block_cols = np.nonzero(torque_block_pattern())
        self._torque_block_entries = block_rows * TORQUE_ROWS_PER_STEP + block_cols
        """Flat indices of ``T``'s block entries in a (4, 4) ``T``, row-major."""
        self._torque_block_rows = block_rows
        self._torque_entry_of_value = np.tile(np.arange(len(block_rows)), self.torque_steps)
        """For each of the 8K torque values, its block entry (every step has the same ``T``)."""
        self._motor_leg = np.asarray(MOTOR_LEG)
        self._zoh = ZeroOrderHold(continuous_state_matrix())
        every_input = input_matrices(params, np.ones((1, FORCE_SIZE)), np.ones((1, FORCE_SIZE)))
        moved_up = np.zeros_like(every_input)
        moved_up[:, POSITION_ROWS] = every_input[:, VELOCITY_ROWS]
        if not (self._zoh.is_nilpotent_with(every_input)
                and np.array_equal(self._zoh.a_c @ every_input, moved_up)
                and POSITION_ROWS.stop == VELOCITY_ROWS.start
                and VELOCITY_ROWS.stop == GRAVITY_INDEX == STATE_SIZE - 1):
            raise ValueError("the SRB's M = [[A_c, B_c], [0, 0]] must be nilpotent, A_c moving "
                             "B_c's velocity rows into the position rows (prediction_matrices)")
        self._twice_state_weights = 2.0 * state_weight_diagonal(settings, num_steps)
        self._twice_force_weight = 2.0 * settings.force_weight
        self._twice_force_weight_identity = np.diag(
            np.full(FORCE_SIZE * num_steps, self._twice_force_weight)
        )
        legs = 2 * num_steps
        self._bounds_in_contact = np.stack((
            np.tile([-np.inf, 0.0, settings.normal_force_min_n], legs),
            np.tile([0.0, np.inf, settings.normal_force_max_n], legs),
        ))
        """``(c_min, c_max)`` of every leg in contact (2, 6N)."""
        self._force_bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        """:meth:`force_bounds` by contact code (:class:`~jump_mpc.horizon_reference.Horizon`):
        a horizon's schedule is one of a few dozen (the gaits' few contact changes)."""
        self._no_response = np.zeros(STATE_SIZE * num_steps)
        self._no_response.flags.writeable = False

    def force_bounds(
        self, contact: np.ndarray, contact_code: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(c_min, c_max)`` (6N,) for the contact schedule ``contact`` (N, 2) bool.

        Read-only arrays; with the schedule's ``contact_code`` they are kept for the next
        build of that schedule (at most :data:`FORCE_BOUNDS_KEPT` schedules).
        """
        in_contact = np.repeat(np.asarray(contact, dtype=bool).reshape(-1), ROWS_PER_LEG)
        bounds = np.where(in_contact, self._bounds_in_contact, 0.0)
        bounds.flags.writeable = False
        lower, upper = bounds
        if contact_code is not None:
            if len(self._force_bounds) >= FORCE_BOUNDS_KEPT:
                self._force_bounds.clear()
            self._force_bounds[contact_code] = (lower, upper)
        return lower, upper

    def torque_rows(
        self, horizon: Horizon, torque_map: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the torque rows' values (8K,) and ``(c_min, c_max)`` (4K,) (module doc).

        Each row divided by the largest entry of its row of ``T``, values and bounds alike;
        ``inf`` bounds for a motor of a leg not in contact.
        """
        k = self.torque_steps
        row_max = np.abs(torque_map).max(axis=1)
        values = torque_map.take(self._torque_block_entries) / row_max[self._torque_block_rows]
        tau_d = horizon.tau_d[:k]
        limit = np.where(horizon.contact[:k, self._motor_leg], self._torque_limit_nm, np.inf)
        # (c_min, c_max) = (-max(L, -tau_d), max(L, tau_d)) - tau_d + T f_d, both at once
        bounds = _LOWER_UPPER * np.maximum(limit, _LOWER_UPPER * tau_d)
        bounds += horizon.f_d[:k] @ torque_map.T - tau_d
        bounds /= row_max
        return values[self._torque_entry_of_value], bounds[0].reshape(-1), bounds[1].reshape(-1)

    def build(
        self,
        horizon: Horizon,
        x0: np.ndarray,
        disturbance: np.ndarray | None = None,
        torque_map: np.ndarray | None = None,
    ) -> CondensedQp:
        """Return the condensed QP of ``horizon`` from the current SRB state ``x0`` (7,).

        Args:
            horizon: the reference horizon.
            x0: the measured SRB state.
            disturbance: ``d`` (3,) (:mod:`jump_mpc.disturbance`); ``None``: 0.
            torque_map: ``T`` (4, 4) at the measured ``q``, motor torques per force
                ``[front fx, fz, rear fx, fz]``; needed with torque rows.

        Raises:
            ValueError: a horizon of another length than N, or torque rows without a map.
        """
        num_steps = len(horizon.step_durations_s)
        if num_steps != self.num_steps:
            raise ValueError(f"horizon of {num_steps} steps for a QP of {self.num_steps}")
        durations = horizon.step_durations_s
        a_qp = self._zoh.transition(horizon.step_ends_s).reshape(-1, STATE_SIZE)
        b_qp = input_response(step_velocity_rows(horizon, self.params), durations,
                              horizon.step_ends_s, horizon.step_middles_s)
        x_d = horizon.x_d[1:].reshape(-1)
        f_d = horizon.f_d.reshape(-1)
        if self.settings.reference_residual_correction:
            # A_qp x_0 + D - X_d with D = X_d - A_qp x_d,0 - B_qp F_d (module doc)
            error = a_qp @ (x0 - horizon.x_d[0]) - b_qp @ f_d
            free_response = x_d + error
        else:
            free_response = a_qp @ x0
            error = free_response - x_d
        response = self._no_response
        if disturbance is not None:
            response = disturbance_response(durations, horizon.contact.any(axis=1), disturbance)
            free_response = free_response + response
            error = error + response
        weighted_b = b_qp.T * self._twice_state_weights
        hessian = weighted_b @ b_qp
        hessian += self._twice_force_weight_identity
        gradient = weighted_b @ error - self._twice_force_weight * f_d
        lower, upper = self._force_bounds.get(horizon.contact_code) or self.force_bounds(
            horizon.contact, horizon.contact_code
        )
        torque_values = _NO_VALUES
        if self.torque_steps:
            if torque_map is None:
                raise ValueError("torque rows need the torque map at the measured q")
            torque_values, torque_lower, torque_upper = self.torque_rows(horizon, torque_map)
            lower = np.concatenate((lower, torque_lower))
            upper = np.concatenate((upper, torque_upper))
        return CondensedQp(
            hessian=hessian,
            gradient=gradient,
            base_constraints=self.constraint_matrix,
            torque_values=torque_values,
            lower=lower,
            upper=upper,
            a_qp=a_qp,
            b_qp=b_qp,
            free_response=free_response,
            x0=np.array(x0, dtype=np.float64),
            x_d=x_d,
            f_d=f_d,
            contact=horizon.contact,
            disturbance_response=response,
        )


def build_qp(
    horizon: Horizon,
    x0: np.ndarray,
    params: SrbParams,
    settings: MpcSettings,
    constraints: np.ndarray | None = None,
    *,
    torque_limit_nm: np.ndarray | None = None,
    torque_map: np.ndarray | None = None,
    disturbance: np.ndarray | None = None,
) -> CondensedQp:
    """Return the condensed QP of ``horizon`` from the current SRB state ``x0`` (7,).

    A one-off :class:`CondensedQpBuilder`; a caller that builds repeatedly keeps one instead.

    Args:
        horizon: the reference horizon (steps, contacts, lever arms, inertias).
        x0: current SRB state.
        params: SRB mass and gravity.
        settings: weights and force limits.
        constraints: ``C`` if the caller keeps it (it depends only on N, mu and K), else built.
        torque_limit_nm: the torque rows' limits (:class:`CondensedQpBuilder`).
        torque_map: ``T`` at the measured ``q`` (:meth:`CondensedQpBuilder.build`).
        disturbance: ``d`` (3,) (:meth:`CondensedQpBuilder.build`).
    """
    builder = CondensedQpBuilder(
        len(horizon.step_durations_s), params, settings, constraints, torque_limit_nm
    )
    return builder.build(horizon, x0, disturbance, torque_map)


def project_to_bounds(
    forces: np.ndarray,
    contact: np.ndarray,
    friction_coefficient: float,
    normal_force_min_n: float,
    normal_force_max_n: float,
) -> np.ndarray:
    """Return ``forces`` (4N,) made exactly feasible: a copy, no more than solver tolerance moved.

    Legs not in contact get exactly 0; a leg in contact gets ``fz`` clipped to its bounds, then
    ``fx`` to the cone ``|fx| <= mu fz``. OSQP meets the bounds only to its tolerance; the
    robot is commanded from forces that meet them exactly. (Plain Python over the 2N legs: at
    this size cheaper than numpy's per-call cost; ``forces`` must be finite.)
    """
    values = np.asarray(forces, dtype=np.float64).tolist()
    projected: list[float] = []
    for leg, in_contact in enumerate(np.asarray(contact, dtype=bool).reshape(-1).tolist()):
        if not in_contact:
            projected += (0.0, 0.0)
            continue
        fx, fz = values[2 * leg], values[2 * leg + 1]
        fz = min(max(fz, normal_force_min_n), normal_force_max_n)
        limit = friction_coefficient * fz
        projected += (min(max(fx, -limit), limit), fz)
    return np.array(projected)
