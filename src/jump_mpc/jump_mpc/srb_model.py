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
CoM (``Iyy``) at a given configuration, :func:`composite_pitch_inertia`; the horizon takes it
from the reference configuration of each step, so the legs' changing lever arms are accounted
for, while the legs' own motion relative to the trunk (which makes the trunk pitch rate differ
from ``L / I``) is the SRB model's approximation. The CoM rows are exact for the whole body.

Discretization: exact zero-order hold. The augmented matrix ``M = [[A_c, B_c], [0, 0]]`` is
nilpotent (``M^3 = 0``: forces and gravity change velocities, velocities positions, nothing
more), so ``expm(M dt) = I + M dt + M^2 dt^2 / 2`` exactly; :func:`discretize` uses that closed
form (checked against ``scipy.linalg.expm`` in the tests) and falls back to ``expm`` for a
matrix that is not nilpotent of order 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from a1_robot.planar_model import PlanarModel

STATE_SIZE = 7
FORCE_SIZE = 4
STATE_NAMES: tuple[str, ...] = (
    "com_x", "com_z", "pitch", "com_vx", "com_vz", "pitch_rate", "gravity",
)
"""Components of the SRB state, in order."""
GRAVITY_INDEX = 6
PITCH_AXIS_VELOCITY = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
"""Planar velocity ``v`` rotating the whole (locked) robot about +y at 1 rad/s."""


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


def composite_pitch_inertia(model: PlanarModel, q: np.ndarray) -> float:
    """Return the locked-joint composite inertia ``Iyy`` about the CoM at ``q`` (kg m^2).

    With every joint locked the robot is one rigid body; rotating it about +y at 1 rad/s
    (``v`` = :data:`PITCH_AXIS_VELOCITY`, which also moves the CoM, but the angular momentum
    about the CoM does not depend on the CoM's velocity) gives ``L_y = I * 1``.
    """
    return model.centroidal_angular_momentum(q, PITCH_AXIS_VELOCITY)


def continuous_state_matrix() -> np.ndarray:
    """Return ``A_c`` (7, 7): positions integrate velocities, gravity pulls ``com_vz``."""
    a_c = np.zeros((STATE_SIZE, STATE_SIZE))
    a_c[0:3, 3:6] = np.eye(3)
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
    r = np.asarray(r_world_m, dtype=np.float64)
    if r.shape != (2, 2):
        raise SrbModelError(f"r_world_m must have shape (2, 2), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise SrbModelError(f"r_world_m must be finite, got {r.tolist()}")
    if not (np.isfinite(inertia_kg_m2) and inertia_kg_m2 > 0.0):
        raise SrbModelError(f"inertia_kg_m2 must be finite and > 0, got {inertia_kg_m2}")
    b_c = np.zeros((STATE_SIZE, FORCE_SIZE))
    for leg in range(2):
        b_c[3:5, 2 * leg : 2 * leg + 2] = np.eye(2) / params.mass_kg
        # moment about +y: r_z f_x - r_x f_z
        b_c[5, 2 * leg] = r[leg, 1] / inertia_kg_m2
        b_c[5, 2 * leg + 1] = -r[leg, 0] / inertia_kg_m2
    return b_c


def discretize(a_c: np.ndarray, b_c: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the exact zero-order-hold ``(A_d, B_d)`` of ``x_dot = A_c x + B_c f`` over ``dt_s``.

    ``f`` is held constant over the step. ``dt_s = 0`` gives ``(I, 0)``.

    Raises:
        SrbModelError: negative or non-finite ``dt_s``, or mismatched shapes.
    """
    if not (np.isfinite(dt_s) and dt_s >= 0.0):
        raise SrbModelError(f"dt_s must be finite and >= 0, got {dt_s}")
    n, m = b_c.shape
    if a_c.shape != (n, n):
        raise SrbModelError(f"a_c must have shape ({n}, {n}), got {a_c.shape}")
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = a_c
    augmented[:n, n:] = b_c
    squared = augmented @ augmented
    if np.any(squared @ augmented):
        exponential = scipy.linalg.expm(augmented * dt_s)
    else:
        exponential = np.eye(n + m) + augmented * dt_s + squared * (dt_s * dt_s / 2.0)
    return exponential[:n, :n], exponential[:n, n:]


def srb_state(model: PlanarModel, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Return the SRB state (7,) of a planar configuration ``q`` (7,) and velocity ``v`` (7,).

    CoM position and velocity through the planar model, pitch and pitch rate of the trunk.
    """
    x = np.empty(STATE_SIZE)
    x[0:2] = model.com_position(q)
    x[2] = q[2]
    x[3:5] = model.com_velocity(q, v)
    x[5] = v[2]
    x[GRAVITY_INDEX] = model.params.gravity_m_s2
    return x
