"""Planar (sagittal) rigid-body model of the A1 for trajectory optimization and MPC.

Five bodies move in the world x-z plane (REP-103: x forward, z up):

- the trunk body: everything rigid with the floating base when the hips are at 0 (trunk, IMU
  link, the four hip links with their thigh shoulders);
- the front and rear thigh pairs and calf pairs (each calf with its foot). A pair is the left
  and the right link summed: mass and ``Iyy`` add, the pair's CoM is the mass-weighted one.

Every number comes from :func:`a1_robot.robot_description.pinocchio_model`, so the planar model
is the 3D model restricted to left = right and hips at 0 (tested against Pinocchio).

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

The kinematics and dynamics are written once in CasADi SX (:func:`_build_functions`): ``M`` from
the bodies' Jacobians, ``C(q, v) v = sum_i m_i J_i^T (dJ_i/dt v)`` (2D bodies have no gyroscopic
term), ``g`` the gradient of the potential energy. The numeric methods evaluate those same
``ca.Function`` objects through CasADi's low-overhead function buffers.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import threading
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from a1_robot.robot_description import (
    NOMINAL_VARIANT,
    TRUNK_FRAME,
    RobotVariant,
    pinocchio_model,
)
from a1_robot.urdf import a1_urdf_path, foot_collision_radius_m

LEGS: tuple[str, str] = ("front", "rear")
"""Leg pairs in the order of every per-leg row of this module."""

PLANAR_JOINTS: tuple[str, str, str, str] = ("front_thigh", "front_calf", "rear_thigh", "rear_calf")
"""Actuated planar joints, the order of ``tau`` and of ``q[3:]``."""

PIN_SIDES: dict[str, tuple[str, str]] = {"front": ("FL", "FR"), "rear": ("RL", "RR")}
"""URDF leg prefixes making up each planar leg pair (left, right)."""

TRUNK_COLLISION_GEOMETRY = "trunk_0"
"""Name Pinocchio gives the trunk link's collision box."""

_SAME_SIDE_TOLERANCE_M = 1e-12
_IDENTITY_TOLERANCE = 1e-12
_DIGEST_DECIMALS = 12


class PlanarModelError(ValueError):
    """Raised when the 3D robot does not reduce to the planar model, or on malformed input."""


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlanarBody:
    """Sagittal mass properties of one planar body, in the body's own frame.

    Attributes:
        mass_kg: mass.
        com_m: CoM ``(x, z)`` in the body frame.
        iyy_kg_m2: moment of inertia about the axis through the CoM parallel to +y.
    """

    mass_kg: float
    com_m: tuple[float, float]
    iyy_kg_m2: float


@dataclass(frozen=True)
class PlanarLegPair:
    """Geometry and mass properties of one leg pair (left + right summed).

    Frames: the thigh frame sits on the thigh joint axis and turns with the thigh angle, the
    calf frame on the calf joint axis; both coincide with the URDF joint frames projected on
    the sagittal plane.

    Attributes:
        hip_in_trunk_m: thigh joint axis ``(x, z)`` in the trunk frame.
        knee_in_thigh_m: calf joint axis ``(x, z)`` in the thigh frame.
        foot_in_calf_m: foot frame origin (foot sphere centre) ``(x, z)`` in the calf frame.
        thigh: the two thighs.
        calf: the two calves with their feet.
        thigh_armature_kg_m2: rotor inertia on the thigh coordinate (pair sum).
        calf_armature_kg_m2: rotor inertia on the calf coordinate (pair sum).
    """

    hip_in_trunk_m: tuple[float, float]
    knee_in_thigh_m: tuple[float, float]
    foot_in_calf_m: tuple[float, float]
    thigh: PlanarBody
    calf: PlanarBody
    thigh_armature_kg_m2: float
    calf_armature_kg_m2: float


@dataclass(frozen=True)
class PlanarParams:
    """Every geometry and mass fact of the planar A1 (SI units), derived from Pinocchio.

    Attributes:
        variant_name: the :class:`RobotVariant` the numbers come from.
        gravity_m_s2: magnitude of gravity, acting along world -z.
        trunk: the trunk body (trunk + IMU + hips at 0), in the trunk frame.
        front: the front leg pair.
        rear: the rear leg pair.
        motors_per_pair: motors driving one planar joint (left + right).
        trunk_box_center_m: centre ``(x, z)`` of the trunk collision box in the trunk frame.
        trunk_box_size_m: ``(length along x, height along z)`` of the trunk collision box.
        foot_radius_m: radius of the foot collision spheres.
        joint_lower_rad: lower joint limits, :data:`PLANAR_JOINTS` order.
        joint_upper_rad: upper joint limits, :data:`PLANAR_JOINTS` order.
        joint_torque_limit_nm: per-motor torque limits, :data:`PLANAR_JOINTS` order.
        joint_velocity_limit_rad_s: joint speed limits, :data:`PLANAR_JOINTS` order.
    """

    variant_name: str
    gravity_m_s2: float
    trunk: PlanarBody
    front: PlanarLegPair
    rear: PlanarLegPair
    motors_per_pair: int
    trunk_box_center_m: tuple[float, float]
    trunk_box_size_m: tuple[float, float]
    foot_radius_m: float
    joint_lower_rad: tuple[float, float, float, float]
    joint_upper_rad: tuple[float, float, float, float]
    joint_torque_limit_nm: tuple[float, float, float, float]
    joint_velocity_limit_rad_s: tuple[float, float, float, float]

    def leg(self, name: str) -> PlanarLegPair:
        """Return the leg pair called ``name`` (one of :data:`LEGS`)."""
        return getattr(self, _check_leg(name))

    @property
    def total_mass_kg(self) -> float:
        """Mass of the whole robot."""
        return self.trunk.mass_kg + sum(
            self.leg(n).thigh.mass_kg + self.leg(n).calf.mass_kg for n in LEGS
        )

    def digest(self) -> str:
        """Return a stable 16-hex-digit hash of every value, for gait-file metadata.

        Floats are rounded to 12 decimals first, so last-bit differences between platforms
        (Pinocchio's composite inertias) do not change the digest; any real change does.
        """
        text = json.dumps(_canonical(dataclasses.asdict(self)), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _canonical(value: object) -> object:
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, float):
        return f"{round(value, _DIGEST_DECIMALS) + 0.0:.12g}"
    return value


def _xz(vector: np.ndarray) -> tuple[float, float]:
    return (float(vector[0]), float(vector[2]))


def _planar_body(inertias: Sequence[pin.Inertia]) -> PlanarBody:
    """Sum 3D inertias expressed in one frame whose y axis is the planar rotation axis."""
    total = inertias[0]
    for inertia in inertias[1:]:
        total = total + inertia
    return PlanarBody(
        mass_kg=float(total.mass), com_m=_xz(total.lever), iyy_kg_m2=float(total.inertia[1, 1])
    )


def _check_identity_rotation(what: str, rotation: np.ndarray) -> None:
    if np.max(np.abs(rotation - np.eye(3))) > _IDENTITY_TOLERANCE:
        raise PlanarModelError(f"{what}: rotated joint placement; the planar model needs none")


def _same_for_both_sides(what: str, left: tuple[float, float], right: tuple[float, float]) -> None:
    if max(abs(a - b) for a, b in zip(left, right, strict=True)) > _SAME_SIDE_TOLERANCE_M:
        raise PlanarModelError(f"{what}: left {left} and right {right} differ in the x-z plane")


@functools.cache
def _collision_model() -> pin.GeometryModel:
    return pin.buildGeomFromUrdf(pinocchio_model(), str(a1_urdf_path()), pin.COLLISION)


def _trunk_box() -> tuple[tuple[float, float], tuple[float, float]]:
    geometry = _collision_model()
    if not geometry.existGeometryName(TRUNK_COLLISION_GEOMETRY):
        raise PlanarModelError(f"the URDF has no collision geometry {TRUNK_COLLISION_GEOMETRY}")
    box = geometry.geometryObjects[geometry.getGeometryId(TRUNK_COLLISION_GEOMETRY)]
    if box.parentJoint != 1 or not hasattr(box.geometry, "halfSide"):
        raise PlanarModelError("the trunk collision geometry is not a box on the floating base")
    _check_identity_rotation("trunk collision box", box.placement.rotation)
    half = np.asarray(box.geometry.halfSide)
    return _xz(box.placement.translation), (float(2 * half[0]), float(2 * half[2]))


@functools.cache
def planar_params(variant: RobotVariant = NOMINAL_VARIANT) -> PlanarParams:
    """Derive the planar parameters of ``variant`` from its Pinocchio model.

    Raises:
        PlanarModelError: if the 3D model does not reduce to the planar one (a rotated joint
            placement, an axis other than x for hips and y for thighs and calves, left and
            right legs differing in the x-z plane, or gravity not along -z).
    """
    model = pinocchio_model(variant)
    gravity = np.asarray(model.gravity.linear)
    if abs(gravity[0]) > 0.0 or abs(gravity[1]) > 0.0 or gravity[2] >= 0.0:
        raise PlanarModelError(f"gravity {gravity} is not along world -z")
    trunk_frame = model.frames[model.getFrameId(TRUNK_FRAME)]
    if trunk_frame.parentJoint != 1 or not trunk_frame.placement.isIdentity():
        raise PlanarModelError("the trunk frame is not the floating-base joint frame")

    def joint(name: str, shortname: str) -> int:
        if not model.existJointName(name):
            raise PlanarModelError(f"the Pinocchio model has no joint {name}")
        jid = model.getJointId(name)
        if model.joints[jid].shortname() != shortname:
            raise PlanarModelError(f"{name} is a {model.joints[jid].shortname()}, not {shortname}")
        _check_identity_rotation(name, model.jointPlacements[jid].rotation)
        return jid

    trunk_parts = [model.inertias[1]]
    pairs: dict[str, PlanarLegPair] = {}
    lower, upper, effort, velocity = [], [], [], []
    for leg in LEGS:
        per_side: dict[str, list] = {k: [] for k in ("hip", "knee", "foot", "thigh", "calf")}
        armature = {"thigh": 0.0, "calf": 0.0}
        limits: dict[str, list[tuple[float, float, float, float]]] = {"thigh": [], "calf": []}
        for side in PIN_SIDES[leg]:
            hip = joint(f"{side}_hip_joint", "JointModelRX")
            thigh = joint(f"{side}_thigh_joint", "JointModelRY")
            calf = joint(f"{side}_calf_joint", "JointModelRY")
            if model.parents[thigh] != hip or model.parents[calf] != thigh:
                raise PlanarModelError(f"{side} leg joints are not chained hip -> thigh -> calf")
            trunk_parts.append(model.jointPlacements[hip].act(model.inertias[hip]))
            hip_to_thigh = model.jointPlacements[hip] * model.jointPlacements[thigh]
            per_side["hip"].append(_xz(hip_to_thigh.translation))
            per_side["knee"].append(_xz(model.jointPlacements[calf].translation))
            foot = model.frames[model.getFrameId(f"{side}_foot")]
            if foot.parentJoint != calf:
                raise PlanarModelError(f"{side}_foot is not attached to {side}_calf_joint")
            per_side["foot"].append(_xz(foot.placement.translation))
            per_side["thigh"].append(model.inertias[thigh])
            per_side["calf"].append(model.inertias[calf])
            for part, jid in (("thigh", thigh), ("calf", calf)):
                iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
                armature[part] += float(model.armature[iv])
                limits[part].append(
                    (
                        float(model.lowerPositionLimit[iq]),
                        float(model.upperPositionLimit[iq]),
                        float(model.effortLimit[iv]),
                        float(model.velocityLimit[iv]),
                    )
                )
        for key in ("hip", "knee", "foot"):
            _same_for_both_sides(f"{leg} {key}", per_side[key][0], per_side[key][1])
        for part in ("thigh", "calf"):
            left, right = limits[part]
            if left != right:
                raise PlanarModelError(f"{leg} {part}: left limits {left} != right {right}")
            lower.append(left[0])
            upper.append(left[1])
            effort.append(left[2])
            velocity.append(left[3])
        pairs[leg] = PlanarLegPair(
            hip_in_trunk_m=per_side["hip"][0],
            knee_in_thigh_m=per_side["knee"][0],
            foot_in_calf_m=per_side["foot"][0],
            thigh=_planar_body(per_side["thigh"]),
            calf=_planar_body(per_side["calf"]),
            thigh_armature_kg_m2=armature["thigh"],
            calf_armature_kg_m2=armature["calf"],
        )
    box_center, box_size = _trunk_box()
    return PlanarParams(
        variant_name=variant.name,
        gravity_m_s2=float(-gravity[2]),
        trunk=_planar_body(trunk_parts),
        front=pairs["front"],
        rear=pairs["rear"],
        motors_per_pair=len(PIN_SIDES["front"]),
        trunk_box_center_m=box_center,
        trunk_box_size_m=box_size,
        foot_radius_m=foot_collision_radius_m(),
        joint_lower_rad=tuple(lower),
        joint_upper_rad=tuple(upper),
        joint_torque_limit_nm=tuple(effort),
        joint_velocity_limit_rad_s=tuple(velocity),
    )


# --------------------------------------------------------------------------------------------
# Symbolic definitions (the one place the physics is written)
# --------------------------------------------------------------------------------------------


def _rotate(angle: ca.SX, point: Sequence[float] | ca.SX) -> ca.SX:
    """Rotate ``(x, z)`` by ``angle`` about +y: positive angles move +x points down."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(c * point[0] + s * point[1], -s * point[0] + c * point[1])


def _flat(rows: Sequence[ca.SX]) -> ca.SX:
    """Stack (2,) points row-major into one column: ``[p0x, p0z, p1x, p1z, ...]``."""
    return ca.vertcat(*rows)


@functools.cache
def _build_functions(params: PlanarParams) -> dict[str, ca.Function]:
    """Build every named ``ca.Function`` of the model (see :meth:`PlanarModel.casadi_functions`)."""
    q = ca.SX.sym("q", 7)
    v = ca.SX.sym("v", 7)
    a = ca.SX.sym("a", 7)
    tau = ca.SX.sym("tau", 4)
    f = ca.SX.sym("f", 4)

    # ---- kinematics
    base = q[0:2]
    pitch = q[2]
    hips, knees, feet = [], [], []
    bodies = [(params.trunk, base + _rotate(pitch, params.trunk.com_m), pitch)]
    for i, leg in enumerate(LEGS):
        pair = params.leg(leg)
        thigh_angle = pitch + q[3 + 2 * i]
        calf_angle = thigh_angle + q[4 + 2 * i]
        hip = base + _rotate(pitch, pair.hip_in_trunk_m)
        knee = hip + _rotate(thigh_angle, pair.knee_in_thigh_m)
        hips.append(hip)
        knees.append(knee)
        feet.append(knee + _rotate(calf_angle, pair.foot_in_calf_m))
        bodies.append((pair.thigh, hip + _rotate(thigh_angle, pair.thigh.com_m), thigh_angle))
        bodies.append((pair.calf, knee + _rotate(calf_angle, pair.calf.com_m), calf_angle))
    cx, cz = params.trunk_box_center_m
    half_l, half_h = params.trunk_box_size_m[0] / 2, params.trunk_box_size_m[1] / 2
    corners_in_trunk = [
        (cx + half_l, cz + half_h),  # front top
        (cx + half_l, cz - half_h),  # front bottom
        (cx - half_l, cz - half_h),  # rear bottom
        (cx - half_l, cz + half_h),  # rear top
    ]
    corners = [base + _rotate(pitch, c) for c in corners_in_trunk]

    foot_pos = _flat(feet)
    foot_jac = ca.jacobian(foot_pos, q)
    foot_vel = foot_jac @ v
    foot_jdot_v = ca.jacobian(foot_vel, q) @ v

    total_mass = params.total_mass_kg
    com = sum((b.mass_kg * p for b, p, _ in bodies), ca.SX.zeros(2)) / total_mass
    com_jac = ca.jacobian(com, q)
    com_vel = com_jac @ v

    # ---- dynamics
    armature = [0.0, 0.0, 0.0]
    for leg in LEGS:
        armature += [params.leg(leg).thigh_armature_kg_m2, params.leg(leg).calf_armature_kg_m2]
    mass_matrix = ca.diag(ca.SX(armature))
    coriolis = ca.SX.zeros(7)
    potential = ca.SX(0.0)
    angular_momentum = ca.SX(0.0)
    for body, p, angle in bodies:
        jv = ca.jacobian(p, q)
        jw = ca.jacobian(angle, q)
        mass_matrix += body.mass_kg * (jv.T @ jv) + body.iyy_kg_m2 * (jw.T @ jw)
        body_vel = jv @ v
        coriolis += body.mass_kg * (jv.T @ (ca.jacobian(body_vel, q) @ v))
        potential += body.mass_kg * params.gravity_m_s2 * p[1]
        r, dr = p - com, body_vel - com_vel
        angular_momentum += body.mass_kg * (r[1] * dr[0] - r[0] * dr[1]) + body.iyy_kg_m2 * (
            jw @ v
        )
    gravity = ca.gradient(potential, q)
    nonlinear = coriolis + gravity
    kinetic = 0.5 * ca.dot(v, mass_matrix @ v)

    actuation = np.zeros((7, 4))
    for k in range(4):
        actuation[3 + k, k] = params.motors_per_pair
    actuation_sx = ca.SX(actuation)
    torques = []
    for i in range(len(LEGS)):
        leg_jac = foot_jac[2 * i : 2 * i + 2, 3 + 2 * i : 5 + 2 * i]
        torques.append(-(leg_jac.T @ f[2 * i : 2 * i + 2]) / params.motors_per_pair)
    residual = mass_matrix @ a + nonlinear - actuation_sx @ tau - foot_jac.T @ f

    specs: list[tuple[str, list[ca.SX], list[str], list[ca.SX], list[str]]] = [
        ("mass_matrix", [q], ["q"], [mass_matrix], ["M"]),
        ("nonlinear_effects", [q, v], ["q", "v"], [nonlinear], ["h"]),
        ("coriolis", [q, v], ["q", "v"], [coriolis], ["Cv"]),
        ("gravity", [q], ["q"], [gravity], ["g"]),
        ("foot_positions", [q], ["q"], [foot_pos], ["p_feet"]),
        ("foot_jacobians", [q], ["q"], [foot_jac], ["J_feet"]),
        ("foot_jacobian_dot_v", [q, v], ["q", "v"], [foot_jdot_v], ["Jdot_v_feet"]),
        ("foot_velocities", [q, v], ["q", "v"], [foot_vel], ["v_feet"]),
        ("knee_positions", [q], ["q"], [_flat(knees)], ["p_knees"]),
        ("hip_positions", [q], ["q"], [_flat(hips)], ["p_hips"]),
        ("trunk_corners", [q], ["q"], [_flat(corners)], ["p_corners"]),
        ("com_position", [q], ["q"], [com], ["p_com"]),
        ("com_jacobian", [q], ["q"], [com_jac], ["J_com"]),
        ("com_velocity", [q, v], ["q", "v"], [com_vel], ["v_com"]),
        ("centroidal_angular_momentum", [q, v], ["q", "v"], [angular_momentum], ["L_y"]),
        ("kinetic_energy", [q, v], ["q", "v"], [kinetic], ["T"]),
        ("potential_energy", [q], ["q"], [potential], ["V"]),
        ("actuation_matrix", [], [], [actuation_sx], ["S"]),
        ("leg_joint_torques_from_force", [q, f], ["q", "f"], [ca.vertcat(*torques)], ["tau"]),
        (
            "dynamics_residual",
            [q, v, a, tau, f],
            ["q", "v", "a", "tau", "f"],
            [residual],
            ["residual"],
        ),
        (
            "dynamics_terms",
            [q, v],
            ["q", "v"],
            [mass_matrix, nonlinear, foot_jac, foot_jdot_v],
            ["M", "h", "J_feet", "Jdot_v_feet"],
        ),
    ]
    return {
        name: ca.Function(
            name, inputs, [ca.densify(o) for o in outputs], in_names, out_names, {"cse": True}
        )
        for name, inputs, in_names, outputs, out_names in specs
    }


# --------------------------------------------------------------------------------------------
# Numeric evaluation
# --------------------------------------------------------------------------------------------


def _feet_state_function(functions: dict[str, ca.Function]) -> ca.Function:
    """``(q, v) -> (foot_positions, foot_velocities, foot_jacobians)``, composed (one graph)."""
    q = ca.SX.sym("q", 7)
    v = ca.SX.sym("v", 7)
    return ca.Function("feet_state", [q, v], [
        functions["foot_positions"](q), functions["foot_velocities"](q, v),
        functions["foot_jacobians"](q),
    ])


class _BufferedFunction:
    """Evaluates a dense ``ca.Function`` on float64 numpy arrays with little overhead.

    CasADi's ``Function.buffer`` binds fixed input and output arrays once; a call copies the
    inputs in, runs the compiled SX graph and copies the outputs out (the lock keeps the shared
    buffers consistent when several threads use one model).
    """

    def __init__(self, function: ca.Function) -> None:
        self._function = function
        self._inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._shapes = [function.size_out(i) for i in range(function.n_out())]
        # CasADi fills each output column-major: a transposed (cols, rows) view is the
        # (rows, cols) matrix, so one plain copy gives it (``reshape(order="F")`` costs more)
        self._views = [out.reshape(cols, rows).T if cols > 1 else out.reshape(rows, cols)
                       for out, (rows, cols) in zip(self._outputs, self._shapes, strict=True)]
        self._buffer, self._evaluate = function.buffer()
        for i, array in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self._outputs):
            self._buffer.set_res(i, memoryview(array))
        self._lock = threading.Lock()

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Return the outputs, each shaped as CasADi's (rows, cols) matrix (copies)."""
        with self._lock:
            for target, value in zip(self._inputs, args, strict=True):
                target[:] = value
            self._evaluate()
            if self._buffer.ret() != 0:
                raise PlanarModelError(f"CasADi evaluation of {self._function.name()} failed")
            return [view.copy() for view in self._views]


def _check_leg(leg: str) -> str:
    if leg not in LEGS:
        raise PlanarModelError(f"unknown leg {leg!r}; expected one of {LEGS}")
    return leg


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
        self._functions = _build_functions(self.params)
        self._numeric = {name: _BufferedFunction(fn) for name, fn in self._functions.items()}
        self._feet_state = _BufferedFunction(_feet_state_function(self._functions))
        self._actuation = self._numeric["actuation_matrix"]()[0]
        self._actuation.setflags(write=False)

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
        positions, velocities, jacobians = self._feet_state(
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
        index = LEGS.index(_check_leg(leg))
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
