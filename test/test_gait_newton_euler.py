"""Physics of the committed gaits judged on the full 3D A1 in Pinocchio, not the planar model.

Left and right legs take the pair's angles, hips 0; each foot of a pair carries half the pair's
force, applied at the foot centre. Only the file's samples at the knots (every ``knot_step_s``)
and Pinocchio are used, never the planar model or the optimizer.

1. Inverse dynamics, torques included (the strong check). At every knot ``k`` with
   ``a_k = (v_{k+1} - v_k) / h`` (the optimizer's semi-implicit step), Pinocchio's RNEA on the 3D
   model minus the feet's generalized forces ``sum J_foot^T f / 2`` must equal the actuation:
   zero on the free-flyer's sagittal rows (x, z force, pitch moment) and the gait's per-motor
   torque on each of the eight thigh and calf joints. The planar accelerations map to
   Pinocchio's local-frame free-flyer acceleration as ``a_lin = R^T a_world - omega x v_local``
   (the derivative of ``v_local = R^T v_world``). Tolerance 1e-4 N / N m: the optimizer's
   dynamics rows hold to IPOPT's ``constr_viol_tol`` (1e-6, unscaled, in N and N m; a pair's row
   carries two motors), measured here at <= 2e-7; 1e-4 leaves margin for the
   URDF-to-planar-to-3D round trip and is ~1e5 times below any torque that matters.

   The out-of-plane base rows (roll, yaw moment) are not zero on the URDF model: its trunk's
   centre of mass sits 4.1 mm left of the sagittal plane (the URDF's only left/right asymmetry),
   which a planar model cannot represent (~0.6 N m at the pushes). With that offset removed
   they vanish like the sagittal rows (checked). The hip rows are what the hip motors must
   apply to hold the legs at 0 (checked against the motor limit).

2. Whole-body Newton-Euler balance (the issue's check, independent of the joint torques):

       m a_com = sum f + m g,        dL_com/dt = sum (p_foot - com) x f

   a_com is the centred second difference of Pinocchio's CoM over the knots; L_com is Pinocchio's
   centroidal angular momentum at the midpoints between knots (configuration and velocity from
   the two knots), differenced. Tolerance: the semi-implicit step evaluates the
   velocity-dependent terms with the velocity at the start of each interval, while the centred
   difference sees the mean velocity of two intervals; they differ by about half the change of
   the legs' centripetal accelerations within one knot, largest at touchdowns where the joint
   velocities change within one knot (an impact absorbed over 5 ms): measured up to ~9 % of the
   weight at one knot for D = 0.9 m and ~1 % RMS. We allow 15 % of m g at any knot and 2.5 % RMS
   (and 2 N m / 0.4 N m RMS for the moment, ~2 % of the contact moments of ~100 N m).

Both checks are shown to fail on corrupted data: torques doubled (the pair-versus-motor
mistake), forces shifted by one knot, forces scaled, a pair missing, a sign flipped, and a robot
of the wrong mass (trunk 10 % heavier, +0.43 kg).
"""

import functools
import itertools
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from a1_robot.planar_model import LEGS, PIN_SIDES, pinocchio_state
from a1_robot.robot_description import pinocchio_model

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
GAIT_FILES = sorted(GAITS_DIR.glob("*.npz"))
GRAVITY = np.array([0.0, -9.81])
MAX_FORCE_FRACTION_OF_WEIGHT = 0.15
RMS_FORCE_FRACTION_OF_WEIGHT = 0.025
MAX_MOMENT_NM = 2.0
RMS_MOMENT_NM = 0.4
INVERSE_DYNAMICS_TOL = 1e-4
"""N (base force rows) and N m (base moment rows, joint torques); see the module docstring."""
SAGITTAL_BASE_ROWS = (0, 2, 4)
"""Free-flyer rows of Pinocchio's local frame: x force, z force, moment about y (pitch)."""
OUT_OF_PLANE_BASE_ROWS = (1, 3, 5)
MOTOR_LIMIT_NM = 33.5
TRUNK_JOINT = 1
"""Pinocchio joint index of the free flyer, whose body is the trunk."""


def nominal_model():
    return pinocchio_model()


def mirrored_model():
    """The nominal model with the trunk's centre of mass moved into the sagittal plane."""
    model = pinocchio_model().copy()  # a copy: pinocchio_model() is shared (cached)
    trunk = model.inertias[TRUNK_JOINT]
    lever = trunk.lever.copy()
    lever[1] = 0.0
    model.inertias[TRUNK_JOINT] = pin.Inertia(trunk.mass, lever, trunk.inertia)
    return model


def heavier_trunk_model(factor=1.1):
    """The nominal model with a trunk ``factor`` times as heavy (a wrong-mass robot)."""
    model = pinocchio_model().copy()
    trunk = model.inertias[TRUNK_JOINT]
    model.inertias[TRUNK_JOINT] = pin.Inertia(trunk.mass * factor, trunk.lever,
                                              trunk.inertia * factor)
    return model


@functools.cache
def load(path):
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def knot_indices(g):
    meta = json.loads(str(g["meta"]))
    per = round(meta["knot_step_s"] / meta["sample_step_s"])
    return np.arange(0, len(g["t"]), per), meta["knot_step_s"]


def joint_velocity_index(model, name):
    return model.joints[model.getJointId(name)].idx_v


# ---- 1. inverse dynamics ------------------------------------------------------------------


def inverse_dynamics_residuals(q_knots, v_knots, tau_knots, f_knots, h, model):
    """Return per interval ``(base (K, 6), motors (K, 8), hips (K, 4))``.

    ``base``: RNEA minus the feet's generalized forces on the free-flyer rows (should be 0);
    ``motors``: the same on each thigh/calf joint minus the gait's per-motor torque (should
    be 0), in the order ``[front left thigh, calf, front right ..., rear left ..., rear right]``;
    ``hips``: the hip torques needed to hold the hips at 0.
    """
    data = model.createData()
    feet = {side: model.getFrameId(f"{side}_foot") for leg in LEGS for side in PIN_SIDES[leg]}
    base, motors, hips = [], [], []
    for k in range(len(q_knots) - 1):
        q, v = q_knots[k], v_knots[k]
        acc = (v_knots[k + 1] - v) / h
        q3, v3 = pinocchio_state(q, v, model=model)
        # pinocchio_state rotates the world-frame linear part into the trunk frame: R^T a_world.
        _, a3 = pinocchio_state(q, acc, model=model)
        omega = np.array([0.0, v[2], 0.0])  # pitch rate about y, the same in trunk and world
        a3[0:3] -= np.cross(omega, v3[0:3])
        tau3 = pin.rnea(model, data, q3, v3, a3).copy()
        pin.computeJointJacobians(model, data, q3)
        pin.updateFramePlacements(model, data)
        f = f_knots[k].reshape(2, 2)
        for i, leg in enumerate(LEGS):
            force = np.array([f[i, 0], 0.0, f[i, 1]]) / len(PIN_SIDES[leg])
            for side in PIN_SIDES[leg]:
                jac = pin.getFrameJacobian(model, data, feet[side], pin.LOCAL_WORLD_ALIGNED)[:3]
                tau3 -= jac.T @ force
        base.append(tau3[:6])
        row_motors, row_hips = [], []
        for i, leg in enumerate(LEGS):
            for side in PIN_SIDES[leg]:
                row_hips.append(tau3[joint_velocity_index(model, f"{side}_hip_joint")])
                for j, part in enumerate(("thigh", "calf")):
                    index = joint_velocity_index(model, f"{side}_{part}_joint")
                    row_motors.append(tau3[index] - tau_knots[k, 2 * i + j])
        motors.append(row_motors)
        hips.append(row_hips)
    return np.array(base), np.array(motors), np.array(hips)


def residuals_of(path, model=None, tau_factor=1.0, force_shift=0):
    g = load(path)
    idx, h = knot_indices(g)
    f = np.roll(g["f"][idx], force_shift, axis=0)
    return inverse_dynamics_residuals(g["q"][idx], g["dq"][idx], tau_factor * g["tau"][idx], f,
                                      h, nominal_model() if model is None else model)


def inverse_dynamics_hold(base, motors):
    return (np.abs(base[:, SAGITTAL_BASE_ROWS]).max() <= INVERSE_DYNAMICS_TOL
            and np.abs(motors).max() <= INVERSE_DYNAMICS_TOL)


@pytest.mark.parametrize("path", GAIT_FILES, ids=[p.name for p in GAIT_FILES])
def test_rnea_on_the_3d_robot_gives_the_gait_torques(path):
    base, motors, _ = residuals_of(path)
    assert np.abs(base[:, SAGITTAL_BASE_ROWS]).max() <= INVERSE_DYNAMICS_TOL
    assert np.abs(motors).max() <= INVERSE_DYNAMICS_TOL
    assert np.abs(base[:, 1]).max() <= INVERSE_DYNAMICS_TOL  # no lateral force
    # The out-of-plane moments come from the trunk's lateral CoM offset alone ...
    roll_yaw = np.abs(base[:, [3, 5]]).max()
    assert 0.05 < roll_yaw < 2.0
    mirrored, _, _ = residuals_of(path, mirrored_model())
    assert np.abs(mirrored[:, OUT_OF_PLANE_BASE_ROWS]).max() <= INVERSE_DYNAMICS_TOL


@pytest.mark.parametrize("path", GAIT_FILES, ids=[p.name for p in GAIT_FILES])
def test_the_hips_can_hold_the_legs(path):
    _, _, hips = residuals_of(path)
    assert np.abs(hips).max() <= MOTOR_LIMIT_NM
    np.testing.assert_allclose(hips[:, 0], -hips[:, 1], atol=1e-9)  # left mirrors right
    np.testing.assert_allclose(hips[:, 2], -hips[:, 3], atol=1e-9)


@pytest.mark.parametrize(
    ("corruption", "kwargs"),
    [
        ("torques doubled", {"tau_factor": 2.0}),
        ("torques 1 % high", {"tau_factor": 1.01}),
        ("forces one knot late", {"force_shift": 1}),
        ("forces one knot early", {"force_shift": -1}),
        ("trunk 10 % heavier", {"model": heavier_trunk_model()}),
    ],
)
def test_the_inverse_dynamics_check_detects(corruption, kwargs):
    path = GAITS_DIR / "periodic_D0.70.npz"
    assert inverse_dynamics_hold(*residuals_of(path)[:2])
    assert not inverse_dynamics_hold(*residuals_of(path, **kwargs)[:2]), corruption


# ---- 2. whole-body Newton-Euler balance ----------------------------------------------------


def newton_euler_residuals(q_knots, f_knots, h, model=None):
    """Return (linear (K-1, 2) N, angular (K-1,) N m) residuals at the inner knots."""
    model = nominal_model() if model is None else model
    data = model.createData()
    mass = pin.computeTotalMass(model)
    com, feet = [], []
    for q in q_knots:
        q3, _ = pinocchio_state(q, model=model)
        pin.forwardKinematics(model, data, q3)
        pin.updateFramePlacements(model, data)
        com.append(pin.centerOfMass(model, data, q3)[[0, 2]])
        pair_feet = []
        for leg in LEGS:
            points = [data.oMf[model.getFrameId(f"{side}_foot")].translation for side in
                      PIN_SIDES[leg]]
            pair_feet.append(np.mean(points, axis=0)[[0, 2]])
        feet.append(pair_feet)
    com, feet = np.array(com), np.array(feet)
    momentum = []
    for a, b in itertools.pairwise(q_knots):
        q3, v3 = pinocchio_state(0.5 * (a + b), (b - a) / h, model=model)
        momentum.append(pin.computeCentroidalMomentum(model, data, q3, v3).angular[1])
    momentum = np.array(momentum)
    linear, angular = [], []
    for k in range(1, len(q_knots) - 1):
        f = f_knots[k].reshape(2, 2)
        acc = (com[k + 1] - 2 * com[k] + com[k - 1]) / h**2
        linear.append(mass * acc - f.sum(axis=0) - mass * GRAVITY)
        # y-component of r x f in the x-z plane (+y into the page for x forward, z up).
        moment = sum((feet[k, i, 1] - com[k, 1]) * f[i, 0] - (feet[k, i, 0] - com[k, 0]) * f[i, 1]
                     for i in range(2))
        angular.append((momentum[k] - momentum[k - 1]) / h - moment)
    return np.array(linear), np.array(angular)


def within_tolerance(linear, angular):
    weight = pin.computeTotalMass(nominal_model()) * 9.81
    return (
        np.abs(linear).max() <= MAX_FORCE_FRACTION_OF_WEIGHT * weight
        and np.sqrt((linear**2).mean()) <= RMS_FORCE_FRACTION_OF_WEIGHT * weight
        and np.abs(angular).max() <= MAX_MOMENT_NM
        and np.sqrt((angular**2).mean()) <= RMS_MOMENT_NM
    )


@pytest.mark.parametrize("path", GAIT_FILES, ids=[p.name for p in GAIT_FILES])
def test_newton_euler_balance_on_the_3d_robot(path):
    g = load(path)
    idx, h = knot_indices(g)
    linear, angular = newton_euler_residuals(g["q"][idx], g["f"][idx], h)
    weight = pin.computeTotalMass(nominal_model()) * 9.81
    assert np.abs(linear).max() <= MAX_FORCE_FRACTION_OF_WEIGHT * weight
    assert np.sqrt((linear**2).mean()) <= RMS_FORCE_FRACTION_OF_WEIGHT * weight
    assert np.abs(angular).max() <= MAX_MOMENT_NM
    assert np.sqrt((angular**2).mean()) <= RMS_MOMENT_NM


@pytest.mark.parametrize(
    ("corrupt", "model"),
    [
        (lambda f: 1.1 * f, None),  # forces 10 % too large
        (lambda f: f * np.array([1.0, 1.0, 0.0, 0.0]), None),  # rear pair missing
        (lambda f: f * np.array([1.0, 1.0, -1.0, 1.0]), None),  # rear fx of the wrong sign
        (lambda f: np.roll(f, 1, axis=0), None),  # forces one knot late
        (lambda f: f, heavier_trunk_model()),  # a robot of the wrong mass
    ],
    ids=["forces_10_percent_high", "rear_pair_missing", "rear_fx_sign", "forces_one_knot_late",
         "trunk_10_percent_heavier"],
)
def test_the_newton_euler_check_detects(corrupt, model):
    g = load(GAITS_DIR / "periodic_D0.70.npz")
    idx, h = knot_indices(g)
    assert within_tolerance(*newton_euler_residuals(g["q"][idx], g["f"][idx], h))
    assert not within_tolerance(*newton_euler_residuals(g["q"][idx], corrupt(g["f"][idx]), h,
                                                        model))
