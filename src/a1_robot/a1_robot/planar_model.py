"""The planar A1's numeric model: its CasADi functions evaluated on numpy arrays.

The three parts of the planar model, as Pinocchio splits a model from its data:

- :mod:`a1_robot.planar_params`: the numbers, extracted from Pinocchio (:func:`planar_params`);
- :mod:`a1_robot.planar_casadi`: the equations, written once in CasADi SX;
- this module: :class:`PlanarModel`, the immutable part (the parameters and the CasADi
  functions, shared by every caller and thread), and :class:`PlanarData`, one caller's
  evaluation buffers (:meth:`PlanarModel.create_data`). The model's own numeric methods
  validate their arguments and return copies, through a data of its own behind a lock; a 1 kHz
  loop creates its own data and evaluates in place (:class:`BoundFunction`).

Conventions:

- ``q = [x, z, pitch, front_thigh, front_calf, rear_thigh, rear_calf]``: ``x, z`` the trunk
  frame origin in the world (m); ``pitch`` the trunk's rotation about world +y (rad), so
  **positive pitch lowers the nose** (the front hips go down); joint angles in the URDF
  convention (rotations about the joint's +y axis, zero = leg straight down).
- ``v = dq/dt``: world-frame ``xdot, zdot`` (m/s), pitch rate and joint rates (rad/s).
- Forces ``f`` are what the ground exerts **on** a foot pair (the pair's total, world frame,
  ``[f_x, f_z]``, N; ``f_z > 0`` pushes the robot up). They enter the equations of motion as
  ``M(q) a + h(q, v) = S tau + J_c(q)^T f``.
- ``tau`` is the torque of **one** motor, ordered ``[front thigh, front calf, rear thigh, rear
  calf]`` (N m); left and right motors of a pair apply the same torque, so the pair's
  generalized force is ``2 tau`` (``S`` = :meth:`PlanarModel.actuation_matrix`).
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np
import pinocchio as pin

from a1_robot.planar_casadi import composed_functions, planar_functions
from a1_robot.planar_params import (
    LEGS,
    PIN_SIDES,
    PLANAR_JOINTS,
    TRUNK_COLLISION_GEOMETRY,
    PlanarBody,
    PlanarLegPair,
    PlanarModelError,
    PlanarParams,
    check_leg,
    planar_params,
)
from a1_robot.robot_description import pinocchio_model

__all__ = [
    "LEGS",
    "PIN_SIDES",
    "PLANAR_JOINTS",
    "TRUNK_COLLISION_GEOMETRY",
    "BoundFunction",
    "PlanarBody",
    "PlanarData",
    "PlanarLegPair",
    "PlanarModel",
    "PlanarModelError",
    "PlanarParams",
    "pinocchio_state",
    "planar_params",
]


class BoundFunction:
    """A dense ``ca.Function`` bound to float64 buffers of its own: evaluated in place.

    CasADi's ``Function.buffer`` binds fixed input and output arrays once. The inputs are
    views into one flat array (:attr:`input_values`, the inputs in order), the outputs into
    another (:attr:`output_values`): write the inputs, :meth:`evaluate`, read the outputs.
    :meth:`__call__` does the three with copies, under a lock (a model's own data is shared
    by its callers' threads).

    Attributes:
        input_values: every input, flattened and concatenated, in order.
        output_values: every output, flattened column-major and concatenated, in order.
        inputs: the views of :attr:`input_values`, one per input.
        outputs: the views of :attr:`output_values`, one per output, each shaped as CasADi's
            (rows, cols) matrix.
    """

    def __init__(self, function: ca.Function) -> None:
        self._function = function
        in_sizes = [function.nnz_in(i) for i in range(function.n_in())]
        out_sizes = [function.nnz_out(i) for i in range(function.n_out())]
        self.input_values = np.zeros(sum(in_sizes))
        self.output_values = np.zeros(sum(out_sizes))
        self._inputs = _split(self.input_values, in_sizes)
        self._outputs = _split(self.output_values, out_sizes)
        shapes = [function.size_out(i) for i in range(function.n_out())]
        # CasADi fills each output column-major: a transposed (cols, rows) view is the
        # (rows, cols) matrix, so one plain copy gives it (``reshape(order="F")`` costs more)
        self.outputs = [out.reshape(cols, rows).T if cols > 1 else out.reshape(rows, cols)
                        for out, (rows, cols) in zip(self._outputs, shapes, strict=True)]
        self.inputs = list(self._inputs)
        self._buffer, self._evaluate = function.buffer()
        for i, array in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(array))
        self._lock = threading.Lock()

    def evaluate(self) -> bool:
        """Evaluate on the current inputs into the outputs; whether CasADi succeeded."""
        self._evaluate()
        return self._buffer.ret() == 0

    def values(self, inputs: list[float] | np.ndarray) -> list[float]:
        """Return :attr:`output_values` as plain floats for ``inputs`` (:attr:`input_values`).

        One assignment in, one list out, no lock and no copies of arrays: for one caller's own
        data (:class:`PlanarData`) on a 1 kHz path. A matrix output is column-major: entry
        ``(row, col)`` of a ``rows``-row output at ``offset + row + rows * col``.

        Raises:
            PlanarModelError: if CasADi's evaluation failed.
        """
        self.input_values[:] = inputs
        if not self.evaluate():
            raise PlanarModelError(f"CasADi evaluation of {self._function.name()} failed")
        return self.output_values.tolist()

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Return the outputs for ``args``, each shaped as CasADi's (rows, cols) matrix (copies).

        Raises:
            PlanarModelError: if CasADi's evaluation failed.
        """
        with self._lock:
            for target, value in zip(self._inputs, args, strict=True):
                target[:] = value
            if not self.evaluate():
                raise PlanarModelError(f"CasADi evaluation of {self._function.name()} failed")
            return [view.copy() for view in self.outputs]


def _split(flat: np.ndarray, sizes: list[int]) -> list[np.ndarray]:
    """Return consecutive views of ``flat`` of the given sizes."""
    views, start = [], 0
    for size in sizes:
        views.append(flat[start : start + size])
        start += size
    return views


class PlanarData:
    """One caller's evaluation buffers of a :class:`PlanarModel` (Pinocchio's ``Data``).

    Not thread-safe: one per thread or loop. :meth:`bind` returns the buffers of one of the
    model's functions (:meth:`PlanarModel.function_names`), bound once and kept.
    """

    def __init__(self, model: PlanarModel) -> None:
        self.model = model
        self._bound: dict[str, BoundFunction] = {}

    def bind(self, name: str) -> BoundFunction:
        """Return the bound buffers of the model's function ``name``.

        Raises:
            PlanarModelError: if the model has no function ``name``.
        """
        bound = self._bound.get(name)
        if bound is None:
            bound = self._bound[name] = BoundFunction(self.model.function(name))
        return bound


def _array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise PlanarModelError(f"{name} must have shape {shape}, got {array.shape}")
    return array


class PlanarModel:
    """The planar A1: kinematics and dynamics, numeric (numpy) and symbolic (CasADi).

    Every numeric method takes ``q`` (7,) and possibly ``v`` (7,) as float64 array-likes and
    returns new float64 numpy arrays; wrong shapes raise :class:`PlanarModelError` (a
    ``ValueError``). NaN inputs give NaN outputs. Per-leg results have one row per leg in
    :data:`LEGS` order and columns ``(x, z)`` in the world frame. Numeric calls take a few
    microseconds (``benchmarks/bench_planar_model.py``) and are thread-safe; a model is not
    picklable (build one per process).

    Attributes:
        params: the :class:`PlanarParams` the model is built from.
        total_mass_kg: the whole robot's mass.
    """

    NQ = 7
    NU = 4

    def __init__(self, params: PlanarParams | None = None) -> None:
        self.params = planar_params() if params is None else params
        self.total_mass_kg = self.params.total_mass_kg
        self._functions = planar_functions(self.params)
        self._evaluable = {**self._functions, **composed_functions(self._functions)}
        self._data = self.create_data()  # the numeric methods' own, each function locked
        self._numeric = {name: self._data.bind(name) for name in self._evaluable}
        self._actuation = self._numeric["actuation_matrix"]()[0]
        self._actuation.setflags(write=False)

    def create_data(self) -> PlanarData:
        """Return new evaluation buffers for one caller (not thread-safe; bind once, reuse)."""
        return PlanarData(self)

    def function_names(self) -> tuple[str, ...]:
        """Return the names :meth:`function` and :meth:`PlanarData.bind` know.

        Those of :meth:`casadi_functions` and the compositions of
        :func:`a1_robot.planar_casadi.composed_functions` (``feet_state``, ``foot_motion``,
        ``centroidal_sample``, ``com_state``).
        """
        return tuple(self._evaluable)

    def function(self, name: str) -> ca.Function:
        """Return the CasADi function ``name`` (one of :meth:`function_names`).

        Raises:
            PlanarModelError: if there is none.
        """
        function = self._evaluable.get(name)
        if function is None:
            raise PlanarModelError(f"the planar model has no function {name!r}; it has "
                                   f"{sorted(self._evaluable)}")
        return function

    # ---- symbolic
    def casadi_functions(self) -> dict[str, ca.Function]:
        """Return the named CasADi functions the numeric methods evaluate (built once, shared).

        Inputs are column vectors: ``q`` (7), ``v`` (7), ``a`` (7) accelerations, ``tau`` (4)
        per-motor torques, ``f`` (4) ground forces on the feet ``[front_x, front_z, rear_x,
        rear_z]``. Per-leg 2D points are flattened row-major the same way. Outputs:

        - ``mass_matrix(q)`` -> (7, 7); ``nonlinear_effects(q, v)``, ``coriolis(q, v)``,
          ``gravity(q)`` -> (7, 1)
        - ``foot_positions(q)``, ``knee_positions(q)``, ``hip_positions(q)`` -> (4, 1)
        - ``foot_jacobians(q)`` -> (4, 7); ``foot_velocities(q, v)``,
          ``foot_jacobian_dot_v(q, v)`` -> (4, 1)
        - ``trunk_corners(q)`` -> (8, 1): corners front-top, front-bottom, rear-bottom,
          rear-top, each ``(x, z)``
        - ``com_position(q)`` -> (2, 1); ``com_jacobian(q)`` -> (2, 7);
          ``com_velocity(q, v)`` -> (2, 1)
        - ``centroidal_angular_momentum(q, v)``, ``kinetic_energy(q, v)``,
          ``potential_energy(q)`` -> (1, 1)
        - ``actuation_matrix()`` -> (7, 4)
        - ``leg_joint_torques_from_force(q, f)`` -> (4, 1): rows ``2i, 2i+1`` are the per-motor
          torques of leg ``i`` from that leg's force ``f[2i:2i+2]`` (both legs at once)
        - ``dynamics_residual(q, v, a, tau, f)`` -> (7, 1): ``M a + h - S tau - J^T f``
        - ``dynamics_terms(q, v)`` -> ``M`` (7, 7), ``h`` (7, 1), ``J_feet`` (4, 7),
          ``Jdot_v_feet`` (4, 1)

        They are SX functions and accept MX arguments, so an ``Opti`` problem can call them.
        """
        return dict(self._functions)

    # ---- dynamics
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Return the (7, 7) symmetric positive definite mass matrix ``M(q)``."""
        return self._numeric["mass_matrix"](_array("q", q, (7,)))[0]

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return ``h = C(q, v) v + g(q)`` (7,), generalized forces (N, N m)."""
        return self._numeric["nonlinear_effects"](_array("q", q, (7,)), _array("v", v, (7,)))[
            0
        ][:, 0]

    def coriolis(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return ``C(q, v) v`` (7,), the Coriolis and centrifugal generalized forces (N, N m).

        Quadratic in ``v``: zero at rest; ``nonlinear_effects(q, v) - gravity(q)``.
        """
        return self._numeric["coriolis"](_array("q", q, (7,)), _array("v", v, (7,)))[0][:, 0]

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Return ``g(q)`` (7,), the gradient of the potential energy."""
        return self._numeric["gravity"](_array("q", q, (7,)))[0][:, 0]

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Return ``v^T M v / 2`` (J)."""
        out = self._numeric["kinetic_energy"](_array("q", q, (7,)), _array("v", v, (7,)))
        return float(out[0][0, 0])

    def potential_energy(self, q: np.ndarray) -> float:
        """Return the gravitational potential energy (J), zero with every CoM at z = 0."""
        return float(self._numeric["potential_energy"](_array("q", q, (7,)))[0][0, 0])

    def actuation_matrix(self) -> np.ndarray:
        """Return ``S`` (7, 4): generalized force ``S tau`` from per-motor torques ``tau``.

        ``tau`` is ``[front thigh, front calf, rear thigh, rear calf]`` for one motor; both
        motors of a pair apply it, so each nonzero entry is ``motors_per_pair`` (2).
        """
        return self._actuation.copy()

    def dynamics_residual(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau: np.ndarray, f: np.ndarray
    ) -> np.ndarray:
        """Return ``M a + h - S tau - J^T f`` (7,); ``f`` (2, 2) ground forces on the feet."""
        return self._numeric["dynamics_residual"](
            _array("q", q, (7,)),
            _array("v", v, (7,)),
            _array("a", a, (7,)),
            _array("tau", tau, (4,)),
            _array("f", f, (2, 2)).reshape(4),
        )[0][:, 0]

    def forward_dynamics_with_contacts(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, contact: tuple[bool, bool]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Solve eq. (1) of the paper: accelerations with the contacting feet held still.

        Solves ``[[M, -Jc^T], [-Jc, 0]] [a; f_c] = [S tau - h; Jc_dot v]``, i.e.
        ``M a + h = S tau + Jc^T f_c`` and ``Jc a + Jc_dot v = 0``.

        Args:
            q: configuration (7,).
            v: velocity (7,).
            tau: per-motor torques (4,), :data:`PLANAR_JOINTS` order.
            contact: ``(front, rear)``, which foot pairs are held fixed.

        Returns:
            ``a`` (7,) and ``f`` (2, 2): world-frame force of the ground on each foot pair
            (zero rows for legs not in contact; unilateral limits are not enforced).

        Raises:
            PlanarModelError: on malformed input or a singular contact Jacobian.
        """
        if len(contact) != len(LEGS):
            raise PlanarModelError(f"contact must be one flag per leg {LEGS}, got {contact!r}")
        mass_matrix, h, jac, jdot_v = self._numeric["dynamics_terms"](
            _array("q", q, (7,)), _array("v", v, (7,))
        )
        rows = [r for i, c in enumerate(contact) if c for r in (2 * i, 2 * i + 1)]
        jc = jac[rows]
        nc = len(rows)
        kkt = np.zeros((7 + nc, 7 + nc))
        kkt[:7, :7] = mass_matrix
        kkt[:7, 7:] = -jc.T
        kkt[7:, :7] = -jc
        generalized_force = self._actuation @ _array("tau", tau, (4,)) - h[:, 0]
        rhs = np.concatenate((generalized_force, jdot_v[rows, 0]))
        try:
            solution = np.linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError as error:
            raise PlanarModelError(f"singular contact dynamics at q={q}: {error}") from error
        forces = np.zeros(4)
        forces[rows] = solution[7:]
        return solution[:7], forces.reshape(2, 2)

    # ---- kinematics
    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """Return the foot frame origins (foot sphere centres) (2, 2): rows front, rear."""
        return self._numeric["foot_positions"](_array("q", q, (7,)))[0].reshape(2, 2)

    def foot_jacobians(self, q: np.ndarray) -> np.ndarray:
        """Return ``d p_leg / d q`` (2, 2, 7): [leg, (x, z), coordinate]."""
        return self._numeric["foot_jacobians"](_array("q", q, (7,)))[0].reshape(2, 2, 7)

    def foot_jacobian_dot_v(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return ``Jdot v`` (2, 2), the feet's acceleration when ``a = 0``."""
        out = self._numeric["foot_jacobian_dot_v"](_array("q", q, (7,)), _array("v", v, (7,)))
        return out[0].reshape(2, 2)

    def foot_velocities(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return the feet's world-frame velocities ``J v`` (2, 2)."""
        out = self._numeric["foot_velocities"](_array("q", q, (7,)), _array("v", v, (7,)))
        return out[0].reshape(2, 2)

    def feet_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return :meth:`foot_positions`, :meth:`foot_velocities` and :meth:`foot_jacobians`.

        One CasADi evaluation of the three (the same values): the 1 kHz swing law needs all
        three, and each numeric call costs more than its evaluation.
        """
        positions, velocities, jacobians = self._numeric["feet_state"](
            _array("q", q, (7,)), _array("v", v, (7,))
        )
        return positions.reshape(2, 2), velocities.reshape(2, 2), jacobians.reshape(2, 2, 7)

    def knee_positions(self, q: np.ndarray) -> np.ndarray:
        """Return the calf joint axes (2, 2)."""
        return self._numeric["knee_positions"](_array("q", q, (7,)))[0].reshape(2, 2)

    def hip_positions(self, q: np.ndarray) -> np.ndarray:
        """Return the thigh joint axes (2, 2)."""
        return self._numeric["hip_positions"](_array("q", q, (7,)))[0].reshape(2, 2)

    def trunk_corners(self, q: np.ndarray) -> np.ndarray:
        """Return the trunk collision box's sagittal rectangle (4, 2) in the world.

        Rows: front-top, front-bottom, rear-bottom, rear-top (corners in the trunk frame).
        """
        return self._numeric["trunk_corners"](_array("q", q, (7,)))[0].reshape(4, 2)

    def com_position(self, q: np.ndarray) -> np.ndarray:
        """Return the whole robot's CoM ``(x, z)`` (2,) in the world."""
        return self._numeric["com_position"](_array("q", q, (7,)))[0][:, 0]

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Return ``d com / d q`` (2, 7)."""
        return self._numeric["com_jacobian"](_array("q", q, (7,)))[0]

    def com_velocity(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return the CoM velocity (2,) in the world."""
        out = self._numeric["com_velocity"](_array("q", q, (7,)), _array("v", v, (7,)))
        return out[0][:, 0]

    def centroidal_angular_momentum(self, q: np.ndarray, v: np.ndarray) -> float:
        """Return the angular momentum about the CoM, component along world +y (kg m^2/s)."""
        out = self._numeric["centroidal_angular_momentum"](
            _array("q", q, (7,)), _array("v", v, (7,))
        )
        return float(out[0][0, 0])

    # ---- forces to torques
    def leg_joint_torques_from_force(
        self, q: np.ndarray, leg: str, f_world: np.ndarray
    ) -> np.ndarray:
        """Return the per-motor torques (2,) [thigh, calf] of ``leg`` for a foot force.

        ``f_world`` (2,) is the force the ground exerts on the pair's feet (the pair's total,
        world frame; the TO's and the MPC's ``f``). The returned torque, applied by each motor
        of the pair, balances it on a massless leg: ``S_leg tau + J_leg^T f = 0``, so

            ``tau = -(1 / motors_per_pair) J_leg,joints(q)^T f_world``

        with ``J_leg,joints`` the world-frame foot Jacobian's joint columns (``= R J_body``).
        The paper's eq. (7), ``dtau = J^T R^T (f* - f_d)``, is this map applied to
        ``f* - f_d``; the minus sign is explicit here because ``f`` acts on the robot (the leg
        pushes the ground with ``-f``).
        """
        index = LEGS.index(check_leg(leg))
        f = np.zeros(4)
        f[2 * index : 2 * index + 2] = _array("f_world", f_world, (2,))
        out = self._numeric["leg_joint_torques_from_force"](_array("q", q, (7,)), f)[0][:, 0]
        return out[2 * index : 2 * index + 2]

    def joint_torques_from_forces(self, q: np.ndarray, f_world: np.ndarray) -> np.ndarray:
        """Return per-motor torques (4,) for both legs' foot forces ``f_world`` (2, 2)."""
        out = self._numeric["leg_joint_torques_from_force"](
            _array("q", q, (7,)), _array("f_world", f_world, (2, 2)).reshape(4)
        )
        return out[0][:, 0]


def pinocchio_state(
    q: np.ndarray, v: np.ndarray | None = None, model: pin.Model | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Return the 3D free-flyer state ``(q3 (19,), v3 (18,))`` of a planar state.

    Left and right legs get the pair's angles, the hips 0, y = 0. ``v3`` follows Pinocchio's
    convention (base linear and angular velocity in the trunk frame); ``v = None`` means 0.
    """
    model = pinocchio_model() if model is None else model
    q = _array("q", q, (7,))
    v = np.zeros(7) if v is None else _array("v", v, (7,))
    c, s = np.cos(q[2]), np.sin(q[2])
    q3 = pin.neutral(model)
    q3[[0, 2]] = q[0:2]
    q3[3:7] = (0.0, np.sin(q[2] / 2), 0.0, np.cos(q[2] / 2))
    v3 = np.zeros(model.nv)
    v3[[0, 2]] = (c * v[0] - s * v[1], s * v[0] + c * v[1])
    v3[4] = v[2]
    for i, leg in enumerate(LEGS):
        for side in PIN_SIDES[leg]:
            for k, part in enumerate(("thigh", "calf")):
                joint = model.joints[model.getJointId(f"{side}_{part}_joint")]
                q3[joint.idx_q] = q[3 + 2 * i + k]
                v3[joint.idx_v] = v[3 + 2 * i + k]
    return q3, v3
