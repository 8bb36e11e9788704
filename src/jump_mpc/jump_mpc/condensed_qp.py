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

Constraints ``c_min <= C F <= c_max``, three rows per leg and step (``C`` never changes, so the
QP's sparsity never does; only the bounds follow the contact schedule):

- ``fx - mu fz <= 0`` and ``fx + mu fz >= 0`` (friction cone) and ``fz_min <= fz <= fz_max``
  for a leg in contact;
- all three rows ``= 0`` for a leg not in contact, i.e. ``fx = fz = 0`` (the variables stay).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jump_mpc.horizon_reference import Horizon
from jump_mpc.mpc_settings import MpcSettings
from jump_mpc.srb_model import (
    FORCE_SIZE,
    GRAVITY_INDEX,
    STATE_SIZE,
    SrbParams,
    continuous_input_matrix,
    continuous_state_matrix,
    discretize,
)

ROWS_PER_LEG = 3
ROWS_PER_STEP = 2 * ROWS_PER_LEG


@dataclass(frozen=True)
class CondensedQp:
    """One solve's QP (dense numpy arrays).

    Attributes:
        hessian: ``H`` (4N, 4N), symmetric positive definite.
        gradient: ``b`` (4N,).
        constraint_matrix: ``C`` (6N, 4N), the same for every solve of a horizon length and mu.
        lower: ``c_min`` (6N,), ``-inf`` where unbounded.
        upper: ``c_max`` (6N,), ``+inf`` where unbounded.
        a_qp: ``A_qp`` (7N, 7).
        b_qp: ``B_qp`` (7N, 4N).
        offset: ``D`` (7N,), the stacked reference residuals (zeros without the correction).
        x0: the current state (7,).
        x_d: ``X_d`` (7N,), the reference at the ends of the steps.
        f_d: ``F_d`` (4N,).
        contact: (N, 2) bool, legs whose force may act per step.
    """

    hessian: np.ndarray
    gradient: np.ndarray
    constraint_matrix: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    a_qp: np.ndarray
    b_qp: np.ndarray
    offset: np.ndarray
    x0: np.ndarray
    x_d: np.ndarray
    f_d: np.ndarray
    contact: np.ndarray

    def predicted_states(self, forces: np.ndarray) -> np.ndarray:
        """Return ``X`` (N, 7) for forces ``F`` (4N,): ``A_qp x_0 + B_qp F + D``."""
        return (self.a_qp @ self.x0 + self.b_qp @ forces + self.offset).reshape(-1, STATE_SIZE)


def constraint_matrix(num_steps: int, friction_coefficient: float) -> np.ndarray:
    """Return ``C`` (6N, 4N): per step and leg, rows ``fx - mu fz``, ``fx + mu fz``, ``fz``."""
    rows = np.zeros((ROWS_PER_STEP * num_steps, FORCE_SIZE * num_steps))
    for k in range(num_steps):
        for leg in range(2):
            row = ROWS_PER_STEP * k + ROWS_PER_LEG * leg
            fx = FORCE_SIZE * k + 2 * leg
            rows[row, fx : fx + 2] = (1.0, -friction_coefficient)
            rows[row + 1, fx : fx + 2] = (1.0, friction_coefficient)
            rows[row + 2, fx + 1] = 1.0
    return rows


def force_bounds(
    contact: np.ndarray, normal_force_min_n: float, normal_force_max_n: float
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(c_min, c_max)`` (6N,) for the contact schedule ``contact`` (N, 2) bool."""
    in_contact = np.repeat(np.asarray(contact, dtype=bool).reshape(-1), ROWS_PER_LEG)
    lower = np.tile([-np.inf, 0.0, normal_force_min_n], 2 * len(contact))
    upper = np.tile([0.0, np.inf, normal_force_max_n], 2 * len(contact))
    lower[~in_contact] = 0.0
    upper[~in_contact] = 0.0
    return lower, upper


def step_matrices(horizon: Horizon, params: SrbParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the discrete ``A_k`` (N, 7, 7) and ``B_k`` (N, 7, 4) of every step.

    ``B_k``'s columns of a leg not in contact are zero: its force cannot act (it is also
    bounded to 0), so a step in flight is ballistic whatever the solver returns.
    """
    num_steps = len(horizon.step_durations_s)
    a_c = continuous_state_matrix()
    a_k = np.empty((num_steps, STATE_SIZE, STATE_SIZE))
    b_k = np.empty((num_steps, STATE_SIZE, FORCE_SIZE))
    for k in range(num_steps):
        b_c = continuous_input_matrix(params, horizon.r_world_m[k], horizon.inertia_kg_m2[k])
        b_c[:, np.repeat(~horizon.contact[k], 2)] = 0.0
        a_k[k], b_k[k] = discretize(a_c, b_c, float(horizon.step_durations_s[k]))
    return a_k, b_k


def prediction_matrices(a_k: np.ndarray, b_k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``A_qp`` (7N, 7) and ``B_qp`` (7N, 4N) such that ``X = A_qp x_0 + B_qp F``."""
    num_steps = len(a_k)
    n, m = STATE_SIZE, FORCE_SIZE
    a_qp = np.empty((n * num_steps, n))
    b_qp = np.zeros((n * num_steps, m * num_steps))
    a_qp[0:n] = a_k[0]
    b_qp[0:n, 0:m] = b_k[0]
    for k in range(1, num_steps):
        rows, previous = slice(n * k, n * k + n), slice(n * (k - 1), n * k)
        a_qp[rows] = a_k[k] @ a_qp[previous]
        b_qp[rows, : m * k] = a_k[k] @ b_qp[previous, : m * k]
        b_qp[rows, m * k : m * k + m] = b_k[k]
    return a_qp, b_qp


def reference_residuals(
    a_k: np.ndarray, b_k: np.ndarray, x_d: np.ndarray, f_d: np.ndarray
) -> np.ndarray:
    """Return ``d_k = x_d,k+1 - A_k x_d,k - B_k f_d,k`` (N, 7).

    Args:
        a_k: (N, 7, 7) step matrices.
        b_k: (N, 7, 4) step input matrices.
        x_d: (N + 1, 7) state reference at the step boundaries.
        f_d: (N, 4) force reference.
    """
    predicted = np.einsum("kij,kj->ki", a_k, x_d[:-1]) + np.einsum("kij,kj->ki", b_k, f_d)
    return x_d[1:] - predicted


def stacked_offset(a_k: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """Return ``D`` (7N,): ``D_0 = d_0``, ``D_k = A_k D_k-1 + d_k``."""
    offset = np.empty_like(residuals)
    offset[0] = residuals[0]
    for k in range(1, len(residuals)):
        offset[k] = a_k[k] @ offset[k - 1] + residuals[k]
    return offset.reshape(-1)


def state_weight_diagonal(settings: MpcSettings, num_steps: int) -> np.ndarray:
    """Return the diagonal of ``S`` (7N,): the state weights, the last step's multiplied."""
    per_step = np.zeros(STATE_SIZE)
    per_step[:GRAVITY_INDEX] = settings.state_weights
    weights = np.tile(per_step, (num_steps, 1))
    weights[-1] *= settings.terminal_weight_multiplier
    return weights.reshape(-1)


def build_qp(
    horizon: Horizon,
    x0: np.ndarray,
    params: SrbParams,
    settings: MpcSettings,
    constraints: np.ndarray | None = None,
) -> CondensedQp:
    """Return the condensed QP of ``horizon`` from the current SRB state ``x0`` (7,).

    Args:
        horizon: the reference horizon (steps, contacts, lever arms, inertias).
        x0: current SRB state.
        params: SRB mass and gravity.
        settings: weights and force limits.
        constraints: ``C`` if the caller keeps it (it depends only on N and mu), else built.
    """
    num_steps = len(horizon.step_durations_s)
    a_k, b_k = step_matrices(horizon, params)
    a_qp, b_qp = prediction_matrices(a_k, b_k)
    if settings.reference_residual_correction:
        offset = stacked_offset(a_k, reference_residuals(a_k, b_k, horizon.x_d, horizon.f_d))
    else:
        offset = np.zeros(STATE_SIZE * num_steps)
    s_diag = state_weight_diagonal(settings, num_steps)
    x_d = horizon.x_d[1:].reshape(-1)
    f_d = horizon.f_d.reshape(-1)
    weighted_b = b_qp.T * s_diag
    hessian = 2.0 * weighted_b @ b_qp
    hessian[np.diag_indices_from(hessian)] += 2.0 * settings.force_weight
    gradient = 2.0 * weighted_b @ (a_qp @ x0 + offset - x_d) - 2.0 * settings.force_weight * f_d
    if constraints is None:
        constraints = constraint_matrix(num_steps, settings.friction_coefficient)
    lower, upper = force_bounds(
        horizon.contact, settings.normal_force_min_n, settings.normal_force_max_n
    )
    return CondensedQp(
        hessian=hessian,
        gradient=gradient,
        constraint_matrix=constraints,
        lower=lower,
        upper=upper,
        a_qp=a_qp,
        b_qp=b_qp,
        offset=offset,
        x0=np.asarray(x0, dtype=np.float64).copy(),
        x_d=x_d,
        f_d=f_d,
        contact=horizon.contact.copy(),
    )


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
    robot is commanded from forces that meet them exactly.
    """
    out = np.asarray(forces, dtype=np.float64).reshape(-1, 2, 2).copy()
    mask = np.asarray(contact, dtype=bool)
    out[~mask] = 0.0
    fz = np.clip(out[..., 1], normal_force_min_n, normal_force_max_n)
    limit = friction_coefficient * fz
    out[..., 1] = np.where(mask, fz, 0.0)
    out[..., 0] = np.where(mask, np.clip(out[..., 0], -limit, limit), 0.0)
    return out.reshape(-1)
