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
  (``C``, ``S``, the bounds of legs in contact and of each contact schedule met, ``A_c``), and
  for the MPC's ``dt`` the :class:`StepTiming`: a horizon's steps last ``dt``, then one lasts
  ``p`` (it reaches the take-off), then 0 s, so ``B_qp = T(p) V`` with ``V`` the steps' input
  rows and ``T`` the timing alone; ``T^T 2S T`` and ``T^T 2S A_qp`` are polynomials in ``p``,
  their coefficients kept per number of full steps. A build is then ``H = V^T M(p) V + 2
  alpha`` and ``b = V^T G(p) (x_0 - x_d,0) - H F_d`` (with the residual correction: ``D``,
  the recursion of the residuals, is the reference's own prediction error
  ``X_d - A_qp x_d,0 - B_qp F_d``, by induction over the steps), about fifteen numpy calls.
- ``A_qp``, ``B_qp`` and the free response are computed when asked for
  (:class:`CondensedQp`), not in a solve.
- ``H`` and ``b`` are the recursion's to rounding (~1e-15 relative; ``test_qp_build_
  equivalence.py`` keeps the previous build to compare); OSQP's solution then agrees to
  ~1e-8 of the forces (its iterations amplify last-bit changes of ``H`` and ``b`` that much,
  whatever changes them).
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


@dataclass(eq=False)
class CondensedQp:
    """One solve's QP (dense numpy arrays); the prediction's matrices on demand.

    Attributes:
        hessian: ``H`` (4N, 4N), symmetric positive definite (OSQP reads its upper triangle).
        gradient: ``b`` (4N,).
        base_constraints: the builder's ``C`` (6N + 4K, 4N), its torque rows placeholders.
        torque_values: (8K,) the torque rows' entries of this solve (``T``'s blocks, rows
            scaled), in the row-major order of :func:`torque_pattern`'s entries.
        lower: ``c_min`` (6N + 4K,), ``-inf`` where unbounded.
        upper: ``c_max`` (6N + 4K,), ``+inf`` where unbounded.
        x0: the current state (7,).
        f_d: ``F_d`` (4N,).
        horizon: the horizon the QP is built on.
        disturbance_response: ``W d`` (7N,), the disturbance's share of ``free_response``.
        reference_start: ``x_d,0`` (7,) with the reference residual correction, else ``None``.
        input_blocks: ``V`` (3N, 4N), block diagonal: each step's ``B_c`` velocity rows.
        partial_step_s: ``p``, the duration of the step reaching the take-off (0 if none).
        time_gains: (3, 7N, 3N) ``T``'s coefficients of ``p^0, p^1, p^2``
            (:class:`StepTiming`): ``B_qp = T(p) V``.
        transitions: (3, 7N, 7) ``A_qp``'s coefficients of ``p^0, p^1, p^2``.
    """

    hessian: np.ndarray
    gradient: np.ndarray
    base_constraints: np.ndarray
    torque_values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    x0: np.ndarray
    f_d: np.ndarray
    horizon: Horizon
    disturbance_response: np.ndarray
    reference_start: np.ndarray | None
    input_blocks: np.ndarray
    partial_step_s: float
    time_gains: np.ndarray
    transitions: np.ndarray

    @property
    def x_d(self) -> np.ndarray:
        """``X_d`` (7N,), the reference at the ends of the steps."""
        return self.horizon.x_d[1:].reshape(-1)

    @property
    def contact(self) -> np.ndarray:
        """(N, 2) bool, legs whose force may act per step."""
        return self.horizon.contact

    @functools.cached_property
    def a_qp(self) -> np.ndarray:
        """``A_qp`` (7N, 7)."""
        return _polynomial_at(self.transitions, self.partial_step_s)

    @functools.cached_property
    def b_qp(self) -> np.ndarray:
        """``B_qp`` (7N, 4N)."""
        return _polynomial_at(self.time_gains, self.partial_step_s) @ self.input_blocks

    @functools.cached_property
    def free_response(self) -> np.ndarray:
        """``A_qp x_0 + D + W d`` (7N,), the prediction under ``F = 0``."""
        if self.reference_start is None:
            free = self.a_qp @ self.x0
        else:  # D = X_d - A_qp x_d,0 - B_qp F_d (module doc)
            free = self.x_d + (self.a_qp @ (self.x0 - self.reference_start)
                               - self.b_qp @ self.f_d)
        return free + self.disturbance_response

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
        """``D`` (7N,), the stacked reference residuals (zeros without the correction)."""
        return self.free_response - self.a_qp @ self.x0 - self.disturbance_response

    def predicted_states(self, forces: np.ndarray) -> np.ndarray:
        """Return ``X`` (N, 7) for forces ``F`` (4N,): ``A_qp x_0 + B_qp F + D + W d``."""
        return (self.free_response + self.b_qp @ forces).reshape(-1, STATE_SIZE)


def _polynomial_at(coefficients: np.ndarray, p: float) -> np.ndarray:
    """Return ``sum_i p^i coefficients[i]`` of quadratic ``coefficients`` (3, ...)."""
    return np.dot((1.0, p, p * p), coefficients.reshape(3, -1)).reshape(coefficients.shape[1:])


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
    is ballistic whatever the solver returns. The QP assembles only their
    :func:`~jump_mpc.srb_model.velocity_input_rows` (:class:`StepTiming`).
    """
    return input_matrices(params, horizon.pitch_gains, np.repeat(horizon.contact, 2, axis=1))


def step_matrices(horizon: Horizon, params: SrbParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the discrete ``A_k`` (N, 7, 7) and ``B_k`` (N, 7, 4) of every step.

    ``B_k``'s columns of a leg not in contact are zero (:func:`step_input_matrices`). The QP
    does not need them (:func:`prediction_matrices` is their products in closed form).
    """
    zoh = ZeroOrderHold(continuous_state_matrix())
    return zoh.discretize(step_input_matrices(horizon, params), horizon.step_durations_s)


PARTIAL_POWERS = 5
"""Powers ``p^0 .. p^4`` of the partial step's duration in ``H`` (products of quadratics)."""


@dataclass(frozen=True)
class StepTiming:
    """What the steps' durations alone give the condensed QP, for every horizon of one ``dt``.

    A horizon's steps last ``dt`` (its first ``m`` = ``full_steps``), then one lasts ``p``
    (the step reaching the take-off), then 0 s (:class:`~jump_mpc.horizon_reference.Horizon`).
    Closed form of the recursion ``x_k+1 = A_k x_k + B_k f_k`` (``A_k = exp(A_c dt_k)``, ``B_k``
    the ZOH of ``B_c,k``): with ``S_k = dt_0 + ... + dt_k`` the end of step k,
    ``A_k ... A_0 = exp(A_c S_k)``, and the force held over step ``j <= k`` acts on ``x_k+1``
    through ``exp(A_c (S_k - S_j)) B_j = dt_j (B_c,j + (S_k - M_j) A_c B_c,j)``, with
    ``M_j = S_j - dt_j / 2`` the middle of step j (expand the exponentials; ``A_c^2 B_c = 0``):
    the impulse changes the velocities, which move the positions from mid-step on. For the SRB
    ``B_c,j`` is its velocity rows ``V_j`` (3, 4) and ``A_c B_c,j`` those rows moved up into
    the position rows, so ``B_qp = T V``: ``V`` block diagonal (3N, 4N), and ``T`` (7N, 3N) the
    timing alone, the lever ``dt_j (S_k - M_j)`` in block ``(k, j)``'s position rows and the
    impulse ``dt_j`` in its velocity rows. Hence ``H = V^T (T^T 2S T) V + 2 alpha`` and, with
    the residual correction, ``b = V^T (T^T 2S A_qp) (x_0 - x_d,0) - H F_d``.

    ``T`` and ``A_qp`` are polynomials in ``p`` of degree 2, so the metric ``T^T 2S T`` and the
    state gain ``T^T 2S A_qp`` are of degree 4: their coefficients per ``m`` are computed here
    once (exact products of ``dt``; every coefficient has one sign, so their sum at ``p`` has
    no cancellation), and a build evaluates them at its ``p`` in one product. The full steps
    take ``dt`` itself, not their boundaries' difference (``dt`` to a few 1e-17 s).

    Attributes:
        step_s: ``dt``.
        time_gains: (N + 1, 3, 7N, 3N) ``T``'s coefficients of ``p^0 .. p^2`` per ``m``.
        transitions: (N + 1, 3, 7N, 7) ``A_qp``'s coefficients per ``m``.
        weighted_time_gains: (N + 1, 3, 7N, 3N) ``2 S T``'s coefficients per ``m``.
        metric_and_state_gain: (N + 1, 5, 9N^2 + 21N) ``[T^T 2S T | T^T 2S A_qp]``'s
            coefficients of ``p^0 .. p^4``, each matrix flattened, per ``m``.
    """

    step_s: float
    time_gains: np.ndarray
    transitions: np.ndarray
    weighted_time_gains: np.ndarray
    metric_and_state_gain: np.ndarray


def step_timing(
    step_s: float, num_steps: int, twice_state_weights: np.ndarray, zoh: ZeroOrderHold
) -> StepTiming:
    """Return the :class:`StepTiming` of ``dt = step_s``, N steps and the weights ``2 S``.

    Args:
        step_s: ``dt`` > 0.
        num_steps: N.
        twice_state_weights: ``2 S``'s diagonal (7N,).
        zoh: the ZOH of the SRB's ``A_c`` (nilpotent with its ``B_c``, which it moves up into
            the position rows: :class:`CondensedQpBuilder` checks that once).
    """
    n = num_steps
    below = np.tri(n)[:, :, np.newaxis]  # [k, j, 1]: j <= k
    time_gains, transitions = [], []
    for full in range(n + 1):
        durations = np.zeros((n, 3))  # [j, power of p]: dt_j = dt before, p at, 0 after m
        durations[:full, 0] = step_s
        if full < n:
            durations[full, 1] = 1.0
        ends = np.cumsum(durations, axis=0)
        lever_arms = ends[:, np.newaxis, :] - (ends - durations / 2.0)  # [k, j, power]
        levers = np.zeros((n, n, 3))
        for a in range(2):  # dt_j and S_k - M_j are of degree 1: their product of degree 2
            for b in range(2):
                levers[:, :, a + b] += durations[np.newaxis, :, a] * lever_arms[:, :, b]
        rates = VELOCITY_ROWS.stop - VELOCITY_ROWS.start
        gains = np.zeros((3, n, STATE_SIZE, n, rates))  # [power of p, k, state, j, rate]
        for r, (position, velocity) in enumerate(zip(
            range(POSITION_ROWS.start, POSITION_ROWS.stop),
            range(VELOCITY_ROWS.start, VELOCITY_ROWS.stop), strict=True,
        )):
            gains[:, :, position, :, r] = (below * levers).transpose(2, 0, 1)
            gains[:, :, velocity, :, r] = (below * durations[np.newaxis]).transpose(2, 0, 1)
        time_gains.append(gains.reshape(3, STATE_SIZE * n, -1))
        transitions.append(
            zoh.transition_coefficients(ends[:, 0], ends[:, 1]).reshape(3, STATE_SIZE * n, -1)
        )
    time_gains, transitions = np.array(time_gains), np.array(transitions)
    weighted = twice_state_weights[:, np.newaxis] * time_gains
    metric = np.zeros((n + 1, PARTIAL_POWERS) + time_gains.shape[-1:] * 2)
    state_gain = np.zeros((n + 1, PARTIAL_POWERS, time_gains.shape[-1], STATE_SIZE))
    for a in range(3):
        for b in range(3):
            metric[:, a + b] += np.swapaxes(time_gains[:, a], 1, 2) @ weighted[:, b]
            state_gain[:, a + b] += np.swapaxes(weighted[:, a], 1, 2) @ transitions[:, b]
    metric = (metric + np.swapaxes(metric, 2, 3)) / 2.0  # symmetric to the last bit
    timing = StepTiming(
        step_s=float(step_s),
        time_gains=time_gains,
        transitions=transitions,
        weighted_time_gains=weighted,
        metric_and_state_gain=np.concatenate(
            (metric.reshape(n + 1, PARTIAL_POWERS, -1),
             state_gain.reshape(n + 1, PARTIAL_POWERS, -1)), axis=2
        ),
    )
    for array in (timing.time_gains, timing.transitions, timing.weighted_time_gains,
                  timing.metric_and_state_gain):
        array.flags.writeable = False
    return timing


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


def state_weight_diagonal(settings: MpcSettings, num_steps: int) -> np.ndarray:
    """Return the diagonal of ``S`` (7N,): the state weights, the last step's multiplied."""
    per_step = np.zeros(STATE_SIZE)
    per_step[:GRAVITY_INDEX] = settings.state_weights
    weights = np.tile(per_step, (num_steps, 1))
    weights[-1] *= settings.terminal_weight_multiplier
    return weights.reshape(-1)


def _input_entries(params: SrbParams, num_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Return where ``V`` (3N, 4N, C-ordered, flat) takes each step's ``acting_and_pitch_gains``.

    :func:`~jump_mpc.srb_model.velocity_input_rows` puts each acting force's ``1 / m`` in one
    CoM row and its acting pitch gain in the pitch-rate row; so ``V`` is those 8 numbers per
    step, times ``(1 / m, ..., 1, ...)``, scattered. Returns the (N, 8) flat indices and the
    (8,) scales, read off ``velocity_input_rows`` and checked against it.

    Raises:
        ValueError: ``velocity_input_rows`` no longer has that structure.
    """
    ones = np.ones((1, FORCE_SIZE))
    translation = velocity_input_rows(params, np.zeros((1, FORCE_SIZE)), ones)[0]
    pitch = velocity_input_rows(params, ones, ones)[0] - translation
    rates = len(translation)
    translation_rows = np.argmax(translation != 0.0, axis=0)
    pitch_rows = np.argmax(pitch != 0.0, axis=0)
    columns = np.arange(FORCE_SIZE)
    scales = np.concatenate((translation[translation_rows, columns], pitch[pitch_rows, columns]))
    steps = np.arange(num_steps)[:, np.newaxis]
    rows = rates * steps + np.concatenate((translation_rows, pitch_rows))
    entries = rows * FORCE_SIZE * num_steps + FORCE_SIZE * steps + np.tile(columns, 2)
    rng = np.random.default_rng(0)
    gains = rng.normal(size=(num_steps, FORCE_SIZE))
    acting = rng.random((num_steps, FORCE_SIZE)) > 0.5
    expected = np.zeros((num_steps * rates, FORCE_SIZE * num_steps))
    for j, block in enumerate(velocity_input_rows(params, gains, acting)):
        expected[rates * j : rates * (j + 1), FORCE_SIZE * j : FORCE_SIZE * (j + 1)] = block
    scattered = np.zeros_like(expected)
    scattered.reshape(-1)[entries] = np.concatenate((acting, gains * acting), axis=1) * scales
    if not np.array_equal(scattered, expected):
        raise ValueError("velocity_input_rows is no longer a 1 / m per acting force and its "
                         "pitch gain: the condensed QP's V needs another scatter")
    return entries, scales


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
        step_s: the horizons' ``dt`` if known: its :class:`StepTiming` is then computed here
            (a few ms), not in the first build (any other ``dt`` is at its first build).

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
        step_s: float | None = None,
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
        self._timings: dict[float, StepTiming] = {}
        """:func:`step_timing` by ``dt`` (an MPC has one)."""
        if step_s is not None:
            self._timing(float(step_s))
        rates = VELOCITY_ROWS.stop - VELOCITY_ROWS.start
        self._input_rows = rates * num_steps
        """Rows of ``V`` (:class:`StepTiming`): 3 per step."""
        self._input_entries, self._input_scales = _input_entries(params, num_steps)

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
        timing = self._timings.get(horizon.step_s) or self._timing(horizon.step_s)
        full = horizon.full_steps
        p = float(horizon.step_durations_s[full]) if full < num_steps else 0.0
        p2 = p * p
        factors = np.dot((1.0, p, p2, p2 * p, p2 * p2), timing.metric_and_state_gain[full])
        rows = self._input_rows
        metric = factors[: rows * rows].reshape(rows, rows)
        state_gain = factors[rows * rows :].reshape(rows, STATE_SIZE)
        inputs = np.zeros((rows, FORCE_SIZE * num_steps))
        factors_of_inputs = horizon.acting_and_pitch_gains * self._input_scales
        inputs.reshape(-1)[self._input_entries] = factors_of_inputs
        hessian = inputs.T @ (metric @ inputs)
        hessian += self._twice_force_weight_identity
        f_d = horizon.f_d.reshape(-1)
        response = self._no_response
        weighted_time_gains = None
        reference_start = None
        if self.settings.reference_residual_correction:
            reference_start = horizon.x_start
            # b = 2 B^T S (A_qp (x_0 - x_d,0) - B_qp F_d) - 2 alpha F_d (module doc)
            gradient = inputs.T @ (state_gain @ (x0 - reference_start)) - hessian @ f_d
        else:
            weighted_time_gains = _polynomial_at(timing.weighted_time_gains[full], p)
            x_d = horizon.x_d[1:].reshape(-1)
            gradient = (inputs.T @ (state_gain @ x0 - weighted_time_gains.T @ x_d)
                        - self._twice_force_weight * f_d)
        if disturbance is not None:
            response = disturbance_response(
                horizon.step_durations_s, horizon.contact.any(axis=1), disturbance
            )
            if weighted_time_gains is None:
                weighted_time_gains = _polynomial_at(timing.weighted_time_gains[full], p)
            gradient += inputs.T @ (weighted_time_gains.T @ response)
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
            x0=np.array(x0, dtype=np.float64),
            f_d=f_d,
            horizon=horizon,
            disturbance_response=response,
            reference_start=reference_start,
            input_blocks=inputs,
            partial_step_s=p,
            time_gains=timing.time_gains[full],
            transitions=timing.transitions[full],
        )

    def _timing(self, step_s: float) -> StepTiming:
        """Return (and keep) the :func:`step_timing` of ``step_s``."""
        timing = self._timings[step_s] = step_timing(
            step_s, self.num_steps, self._twice_state_weights, self._zoh
        )
        return timing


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
    robot is commanded from forces that meet them exactly. (Plain Python over the 2N legs, in
    conditional expressions: at this size a third of numpy's per-call cost and half of
    ``min``/``max``'s; ``forces`` must be finite.)
    """
    values = np.asarray(forces, dtype=np.float64).tolist()
    low, high, mu = normal_force_min_n, normal_force_max_n, friction_coefficient
    legs = np.asarray(contact, dtype=bool).reshape(-1).tolist()
    if 2 * len(legs) != len(values):
        raise ValueError(f"{len(values)} forces for {len(legs)} legs' contacts")
    projected = [0.0] * len(values)  # a leg not in contact keeps its zeros
    fx_index = 0
    for in_contact in legs:
        if in_contact:
            fz = values[fx_index + 1]
            fz = low if fz < low else high if fz > high else fz
            limit = mu * fz
            fx = values[fx_index]
            projected[fx_index] = -limit if fx < -limit else limit if fx > limit else fx
            projected[fx_index + 1] = fz
        fx_index += 2
    return np.array(projected)
