"""The planar A1's kinematics and dynamics in CasADi SX: the one place its physics is written.

:func:`planar_functions` builds, once per :class:`~a1_robot.planar_params.PlanarParams`, the
named ``ca.Function`` objects every user evaluates (the trajectory optimizer symbolically, the
controllers and the MPC numerically through :mod:`a1_robot.planar_model`): ``M`` from the
bodies' Jacobians, ``C(q, v) v = sum_i m_i J_i^T (dJ_i/dt v)`` (2D bodies have no gyroscopic
term), ``g`` the gradient of the potential energy. :func:`composed_functions` adds the
compositions a 1 kHz caller evaluates at once. The conventions of ``q``, ``v``, ``f`` and
``tau`` are :mod:`a1_robot.planar_model`'s.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import casadi as ca
import numpy as np

from a1_robot.planar_params import LEGS, PlanarParams


def _rotate(angle: ca.SX, point: Sequence[float] | ca.SX) -> ca.SX:
    """Rotate ``(x, z)`` by ``angle`` about +y: positive angles move +x points down."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(c * point[0] + s * point[1], -s * point[0] + c * point[1])


def _flat(rows: Sequence[ca.SX]) -> ca.SX:
    """Stack (2,) points row-major into one column: ``[p0x, p0z, p1x, p1z, ...]``."""
    return ca.vertcat(*rows)


@functools.cache
def planar_functions(params: PlanarParams) -> dict[str, ca.Function]:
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


def composed_functions(functions: dict[str, ca.Function]) -> dict[str, ca.Function]:
    """Return compositions of :func:`planar_functions`' ``functions``, each one SX graph.

    - ``feet_state(q, v)`` -> ``foot_positions`` (4, 1), ``foot_velocities`` (4, 1),
      ``foot_jacobians`` (4, 7): the 1 kHz swing law's three at once;
    - ``foot_motion(q, v)`` -> ``foot_positions`` (4, 1), ``foot_velocities`` (4, 1): the
      state estimator's leg kinematics;
    - ``centroidal_sample(q, v, w)`` -> ``com_position`` (2, 1), ``com_velocity(q, v)`` (2, 1),
      ``foot_positions`` (4, 1), ``centroidal_angular_momentum(q, w)`` (1, 1): what the MPC's
      reference prepares per sample (``w`` the velocity whose angular momentum is the locked
      robot's pitch inertia);
    - ``com_state(q, v)`` -> ``com_position`` (2, 1), ``com_velocity`` (2, 1): the SRB state's
      CoM rows, which the MPC reads at each solve.
    """
    q = ca.SX.sym("q", 7)
    v = ca.SX.sym("v", 7)
    w = ca.SX.sym("w", 7)
    positions, velocities = functions["foot_positions"](q), functions["foot_velocities"](q, v)
    return {
        "feet_state": ca.Function("feet_state", [q, v], [
            positions, velocities, functions["foot_jacobians"](q)]),
        "foot_motion": ca.Function("foot_motion", [q, v], [positions, velocities]),
        "centroidal_sample": ca.Function("centroidal_sample", [q, v, w], [
            functions["com_position"](q), functions["com_velocity"](q, v), positions,
            functions["centroidal_angular_momentum"](q, w)]),
        "com_state": ca.Function("com_state", [q, v], [
            functions["com_position"](q), functions["com_velocity"](q, v)]),
    }
