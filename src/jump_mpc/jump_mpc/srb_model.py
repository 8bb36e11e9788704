"""The paper's 2D single-rigid-body (SRB) model of the jump, in this project's conventions.

State ``x = [com_x, com_z, pitch, com_vx, com_vz, pitch_rate, g]`` (7,): the whole robot's CoM
in the world (m), the trunk pitch (rad, rotation about world +y, **positive nose-down**, as
:mod:`a1_robot.planar_model`), their rates, and the magnitude of gravity (m/s^2) carried as a
constant state so the dynamics are linear, ``x_dot = A_c x + B_c(r) f``.

Input ``f = [front fx, fz, rear fx, fz]`` (4,): the ground force on each leg pair (the pair's
total, world frame, N, ``fz > 0`` pushes the robot up), the gait files' ``f``.

Dynamics (paper eq. "simplified dynamics")::

    m p_ddot     = f_front + f_rear - m g e_z
    I pitch_ddot = sum_i (r_i x f_i)_y = sum_i (r_iz f_ix - r_ix f_iz)

with ``r_i`` the foot pair's position minus the CoM (world). The moment's sign follows from the
pitch axis (+y): ``(r x f)_y = r_z f_x - r_x f_z``, so an upward push ahead of the CoM
(``r_x > 0``, ``f_z > 0``) gives a negative moment: the pitch rate decreases, the nose goes up.
(The paper writes ``[r]_x = [-r_z, r_x]`` for its own pitch sign; ours is the negative.)

Mass and inertia: ``m`` is the planar model's total mass (the nominal 12 kg robot; the MPC
knows nothing of payloads). ``I`` is the whole robot's locked-joint composite inertia about its
CoM (``Iyy``) at a given configuration: its angular momentum about the CoM when the locked robot
turns about +y at 1 rad/s (:data:`PITCH_AXIS_VELOCITY`), which
:class:`jump_mpc.horizon_reference.HorizonTable` evaluates at each reference sample, so the
legs' changing lever arms are accounted for, while the legs' own motion relative to the trunk
(which makes the trunk pitch rate differ from ``L / I``) is the SRB model's approximation. The
CoM rows are exact for the whole body.

Discretization: exact zero-order hold. The augmented matrix ``M = [[A_c, B_c], [0, 0]]`` is
nilpotent (``M^3 = 0``: forces and gravity change velocities, velocities positions, nothing
more), so ``expm(M dt) = I + M dt + M^2 dt^2 / 2`` exactly; :class:`ZeroOrderHold` uses that
closed form (checked against ``scipy.linalg.expm`` in the tests) for a whole horizon of steps at
once, and falls back to ``expm`` per step for a matrix that is not nilpotent of order 3;
:func:`discretize` is its one-step form.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from a1_robot.planar_model import PlanarData, PlanarModel, PlanarModelError

STATE_SIZE = 7
FORCE_SIZE = 4
STATE_NAMES: tuple[str, ...] = (
    "com_x", "com_z", "pitch", "com_vx", "com_vz", "pitch_rate", "gravity",
)
"""Components of the SRB state, in order."""
PITCH_RATE_INDEX = 5
GRAVITY_INDEX = 6
POSITION_ROWS = slice(0, 3)
"""com_x, com_z, pitch: ``A_c`` integrates the velocity rows into them."""
VELOCITY_ROWS = slice(3, 6)
"""com_vx, com_vz, pitch_rate: the only rows of ``B_c`` that a force moves."""
PITCH_AXIS_VELOCITY = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
"""Planar velocity ``v`` rotating the whole (locked) robot about +y at 1 rad/s: the angular
momentum about the CoM at it is ``L_y = Iyy * 1``, the pitch inertia (the motion also moves the
CoM, but the angular momentum about the CoM does not depend on the CoM's velocity)."""


class SrbModelError(ValueError):
    """Malformed input to the SRB model (the message names the input and its shape)."""


@dataclass(frozen=True)
class SrbParams:
    """Constants of the SRB model.

    Attributes:
        mass_kg: the whole robot's mass.
        gravity_m_s2: magnitude of gravity (along world -z).
    """

    mass_kg: float
    gravity_m_s2: float

    @classmethod
    def from_planar_model(cls, model: PlanarModel) -> SrbParams:
        """Return the nominal robot's mass and gravity (the planar model's)."""
        return cls(mass_kg=float(model.total_mass_kg), gravity_m_s2=model.params.gravity_m_s2)


def continuous_state_matrix() -> np.ndarray:
    """Return ``A_c`` (7, 7): positions integrate velocities, gravity pulls ``com_vz``."""
    a_c = np.zeros((STATE_SIZE, STATE_SIZE))
    a_c[POSITION_ROWS, VELOCITY_ROWS] = np.eye(3)
    a_c[4, GRAVITY_INDEX] = -1.0
    return a_c


def continuous_input_matrix(
    params: SrbParams, r_world_m: np.ndarray, inertia_kg_m2: float
) -> np.ndarray:
    """Return ``B_c`` (7, 4) for foot positions relative to the CoM ``r_world_m``.

    Args:
        params: mass of the SRB.
        r_world_m: (2, 2) rows ``[front, rear]``, columns ``(x, z)``: foot pair minus CoM.
        inertia_kg_m2: pitch inertia about the CoM, > 0.

    Raises:
        SrbModelError: wrong shape, non-finite values or a non-positive inertia.
    """
    gains = pitch_input_gains(r_world_m, inertia_kg_m2)[np.newaxis]
    return input_matrices(params, gains, np.ones((1, FORCE_SIZE), dtype=bool))[0]


def pitch_input_gains(r_world_m: np.ndarray, inertia_kg_m2: float) -> np.ndarray:
    """Return ``B_c``'s pitch-rate row (4,): each force component's moment about +y over ``I``.

    The moment about +y is ``r_z f_x - r_x f_z`` per leg, so the row is ``[r_z, -r_x]`` of
    each leg over the inertia (1 / (kg m)).

    Args:
        r_world_m: (2, 2) rows ``[front, rear]``, columns ``(x, z)``: foot pair minus CoM.
        inertia_kg_m2: pitch inertia about the CoM, > 0.

    Raises:
        SrbModelError: wrong shape, non-finite values or a non-positive inertia.
    """
    r = np.asarray(r_world_m, dtype=np.float64)
    if r.shape != (2, 2):
        raise SrbModelError(f"r_world_m must have shape (2, 2), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise SrbModelError(f"r_world_m must be finite, got {r.tolist()}")
    if not (np.isfinite(inertia_kg_m2) and inertia_kg_m2 > 0.0):
        raise SrbModelError(f"inertia_kg_m2 must be finite and > 0, got {inertia_kg_m2}")
    return np.array(pitch_gains_of_lever_arms(*r.reshape(-1).tolist(), float(inertia_kg_m2)))


def pitch_gains_of_lever_arms(
    front_x_m: float, front_z_m: float, rear_x_m: float, rear_z_m: float, inertia_kg_m2: float
) -> tuple[float, float, float, float]:
    """Return :func:`pitch_input_gains` of plain floats, unchecked (the caller checked them).

    For a caller that has the lever arms as Python floats (a horizon step): the same IEEE
    divisions as numpy's, without its per-call cost.
    """
    return (front_z_m / inertia_kg_m2, -front_x_m / inertia_kg_m2,
            rear_z_m / inertia_kg_m2, -rear_x_m / inertia_kg_m2)


@functools.cache
def _translation_rates(params: SrbParams) -> np.ndarray:
    """Return the CoM rows of ``B_c`` (2, 4): each force accelerates the CoM by f / m."""
    rates = np.zeros((2, FORCE_SIZE))
    rates[0, 0::2] = 1.0 / params.mass_kg
    rates[1, 1::2] = 1.0 / params.mass_kg
    rates.flags.writeable = False
    return rates


def velocity_input_rows(
    params: SrbParams, pitch_gains: np.ndarray, acting: np.ndarray
) -> np.ndarray:
    """Return ``B_c``'s :data:`VELOCITY_ROWS` (K, 3, 4) of K steps, only ``acting`` forces.

    ``B_c`` is zero elsewhere, so these 12 numbers per step are all of it (the condensed QP is
    built from them, :func:`input_matrices` embeds them). A force not acting (its leg not in
    contact) gets a zero column.

    Args:
        params: mass of the SRB.
        pitch_gains: (K, 4) :func:`pitch_input_gains` of each step.
        acting: (K, 4) bool or 0 / 1, force components ``[front fx, fz, rear fx, fz]`` that act.
    """
    rows = np.empty((len(pitch_gains), 3, FORCE_SIZE))
    rows[:, :2] = _translation_rates(params)
    rows[:, 2] = pitch_gains
    rows *= np.asarray(acting, dtype=np.float64)[:, np.newaxis, :]
    return rows


def input_matrices(params: SrbParams, pitch_gains: np.ndarray, acting: np.ndarray) -> np.ndarray:
    """Return ``B_c`` (K, 7, 4) of K steps from their pitch-rate rows, only ``acting`` forces.

    The horizon computes a step's :func:`pitch_input_gains` once per reference sample range;
    :func:`velocity_input_rows` are the non-zero rows.

    Args:
        params: mass of the SRB.
        pitch_gains: (K, 4) :func:`pitch_input_gains` of each step.
        acting: (K, 4) bool, force components ``[front fx, fz, rear fx, fz]`` that act.
    """
    b_c = np.zeros((len(pitch_gains), STATE_SIZE, FORCE_SIZE))
    b_c[:, VELOCITY_ROWS] = velocity_input_rows(params, pitch_gains, acting)
    return b_c


class ZeroOrderHold:
    """Exact zero-order hold of ``x_dot = A_c x + B_c f`` for many ``(B_c, dt)`` of one ``A_c``.

    ``A_c`` is the same for every step of every horizon, so what depends on it alone (``A_c^2``,
    whether ``A_c^3 = 0``, the rows of ``B_c`` that ``A_c^2`` reads) is computed once here, and a
    horizon's steps are discretized in one vectorized pass: ``expm`` of ``M = [[A_c, B_c], [0,
    0]]`` is ``I + M dt + M^2 dt^2 / 2`` when ``M^3 = [[A_c^3, A_c^2 B_c], [0, 0]] = 0``.

    Args:
        a_c: ``A_c`` (n, n).

    Raises:
        SrbModelError: ``a_c`` not square.
    """

    def __init__(self, a_c: np.ndarray) -> None:
        self.a_c = np.array(a_c, dtype=np.float64)
        n = len(self.a_c)
        if self.a_c.shape != (n, n):
            raise SrbModelError(f"a_c must be square, got {self.a_c.shape}")
        self._a_squared = self.a_c @ self.a_c
        self._a_nilpotent = not np.any(self._a_squared @ self.a_c)
        self._taylor_terms = np.stack((np.eye(n), self.a_c, self._a_squared / 2.0)).reshape(3, -1)
        """``exp(A_c t) = [1, t, t^2] @ [I, A_c, A_c^2 / 2]``, flattened: one product per batch."""
        self._rows_read_by_a_squared = np.flatnonzero(np.any(self._a_squared, axis=0))
        """``A_c^2 B_c = 0`` for sure when ``B_c`` is zero on these rows."""

    def is_nilpotent_with(self, b_c: np.ndarray) -> bool:
        """Return whether ``M^3 = 0`` for every ``B_c`` of ``b_c`` (K, n, m) (closed forms hold)."""
        return self._a_nilpotent and not np.any(b_c[:, self._rows_read_by_a_squared])

    def transition(self, dt_s: np.ndarray) -> np.ndarray:
        """Return ``exp(A_c dt)`` (K, n, n) of the times ``dt_s`` (K,), given ``A_c^3 = 0``.

        Raises:
            SrbModelError: ``A_c^3 != 0`` (the closed form does not hold).
        """
        if not self._a_nilpotent:
            raise SrbModelError("transition needs A_c^3 = 0")
        powers = np.array([(1.0, t, t * t) for t in np.asarray(dt_s, dtype=np.float64).tolist()])
        return (powers @ self._taylor_terms).reshape(-1, *self.a_c.shape)

    def transition_coefficients(self, offsets_s: np.ndarray, rates: np.ndarray) -> np.ndarray:
        """Return ``exp(A_c (s0 + s1 p))`` (3, K, n, n) as the coefficients of ``p^0, p^1, p^2``.

        For K times linear in a parameter ``p``: ``s0 = offsets_s``, ``s1 = rates`` (K,). The
        Taylor terms ``I, A_c t, A_c^2 t^2 / 2`` of the exponential, expanded in ``p``.

        Raises:
            SrbModelError: ``A_c^3 != 0`` (the closed form does not hold).
        """
        if not self._a_nilpotent:
            raise SrbModelError("transition needs A_c^3 = 0")
        s0 = np.asarray(offsets_s, dtype=np.float64)
        s1 = np.asarray(rates, dtype=np.float64)
        ones, zeros = np.ones_like(s0), np.zeros_like(s0)
        powers = np.array((  # [power of p, Taylor term, k]
            (ones, s0, s0 * s0),
            (zeros, s1, 2.0 * s0 * s1),
            (zeros, zeros, s1 * s1),
        ))
        coefficients = np.einsum("ptk,tx->pkx", powers, self._taylor_terms)
        return coefficients.reshape(3, len(s0), *self.a_c.shape)

    def discretize(self, b_c: np.ndarray, dt_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(A_d, B_d)`` (K, n, n), (K, n, m) of K steps: ``B_c`` (K, n, m), ``dt_s`` (K,).

        ``f`` is held constant over each step. ``dt_s = 0`` gives ``(I, 0)``.

        Raises:
            SrbModelError: a negative or non-finite ``dt_s``, or mismatched shapes.
        """
        dt = np.asarray(dt_s, dtype=np.float64)
        n = len(self.a_c)
        if b_c.ndim != 3 or b_c.shape[1] != n or dt.shape != b_c.shape[:1]:
            raise SrbModelError(
                f"b_c (K, {n}, m) and dt_s (K,) must agree, got {b_c.shape} and {dt.shape}"
            )
        if not (np.all(np.isfinite(dt)) and np.all(dt >= 0.0)):
            raise SrbModelError(f"dt_s must be finite and >= 0, got {dt.tolist()}")
        if not self.is_nilpotent_with(b_c):
            return self._discretize_by_expm(b_c, dt)
        step = dt[:, np.newaxis, np.newaxis]
        b_d = b_c * step + (self.a_c @ b_c) * (step * step / 2.0)
        return self.transition(dt), b_d

    def _discretize_by_expm(
        self, b_c: np.ndarray, dt: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the ZOH of each step through ``scipy.linalg.expm`` (``M`` not nilpotent)."""
        n, m = b_c.shape[1:]
        augmented = np.zeros((n + m, n + m))
        augmented[:n, :n] = self.a_c
        a_d = np.empty((len(dt), n, n))
        b_d = np.empty((len(dt), n, m))
        for k, (b_step, dt_step) in enumerate(zip(b_c, dt, strict=True)):
            augmented[:n, n:] = b_step
            exponential = scipy.linalg.expm(augmented * dt_step)
            a_d[k], b_d[k] = exponential[:n, :n], exponential[:n, n:]
        return a_d, b_d


def discretize(a_c: np.ndarray, b_c: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the exact zero-order-hold ``(A_d, B_d)`` of ``x_dot = A_c x + B_c f`` over ``dt_s``.

    ``f`` is held constant over the step. ``dt_s = 0`` gives ``(I, 0)``.

    Raises:
        SrbModelError: negative or non-finite ``dt_s``, or mismatched shapes.
    """
    if not (np.isfinite(dt_s) and dt_s >= 0.0):
        raise SrbModelError(f"dt_s must be finite and >= 0, got {dt_s}")
    b = np.asarray(b_c, dtype=np.float64)
    n = b.shape[0]
    if b.ndim != 2 or np.shape(a_c) != (n, n):
        raise SrbModelError(f"a_c must have shape ({n}, {n}), got {np.shape(a_c)}")
    a_d, b_d = ZeroOrderHold(a_c).discretize(b[np.newaxis], np.array([dt_s]))
    return a_d[0], b_d[0]


def srb_state(
    model: PlanarModel, q: np.ndarray, v: np.ndarray, data: PlanarData | None = None
) -> np.ndarray:
    """Return the SRB state (7,) of a planar configuration ``q`` (7,) and velocity ``v`` (7,).

    CoM position and velocity through the planar model, pitch and pitch rate of the trunk.
    ``data``: the caller's own evaluation buffers (:meth:`PlanarModel.create_data`), for a
    caller on a rate (the MPC): the same expressions in one evaluation (the composed
    ``com_state``), without the model's shared-buffer lock and copies, only the shapes checked
    (the caller checks finiteness).

    Raises:
        PlanarModelError: ``q`` or ``v`` not of shape (7,).
    """
    x = np.empty(STATE_SIZE)
    if data is None:
        x[0:2] = model.com_position(q)
        x[3:5] = model.com_velocity(q, v)
    else:
        q, v = np.asarray(q), np.asarray(v)  # (np.shape dispatches: several times the cost)
        if q.shape != (PlanarModel.NQ,) or v.shape != (PlanarModel.NQ,):
            raise PlanarModelError(f"q and v must have shape ({PlanarModel.NQ},), got "
                                   f"{q.shape} and {v.shape}")
        com = data.bind("com_state").values([*q.tolist(), *v.tolist()])
        x[0:2] = com[0:2]
        x[3:5] = com[2:4]
    x[2] = q[2]
    x[5] = v[2]
    x[GRAVITY_INDEX] = model.params.gravity_m_s2
    return x
