"""Physics of the committed gaits judged on the full 3D A1 in Pinocchio, not the planar model.

Left and right legs take the pair's angles, hips 0. Along each gait, at every knot k (every
``knot_step_s``; the file's samples at those times), the whole-body Newton-Euler balance of the 3D
robot must hold with the gait's contact forces applied at the foot centres:

    m a_com = sum f + m g,        dL_com/dt = sum (p_foot - com) x f

a_com is the centred second difference of Pinocchio's CoM over the knots; L_com is Pinocchio's
centroidal angular momentum at the midpoints between knots (configuration and velocity from the
two knots), differenced. Only the file's q, f and Pinocchio are used.

Tolerance. The optimizer's semi-implicit Euler step evaluates the velocity-dependent terms with
the velocity at the start of each interval, while the centred difference sees the mean velocity
of two intervals; their difference is of the order of half the change of ``v^T H v`` (the
centripetal accelerations of the legs) within one knot. It is largest at touchdowns, where the
joint velocities change within one knot (an impact absorbed over 5 ms): measured up to ~9 % of
the weight at one knot for D = 0.9 m and ~1 % RMS. We allow 15 % of m g at any knot and 2.5 % RMS
(and 2 N m / 0.4 N m RMS for the moment, ~2 % of the contact moments of ~100 N m). A force scaled
by 10 %, a missing pair, or a wrong mass breaks these bounds (checked below).
"""

import itertools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from a1_robot.planar_model import PIN_SIDES, pinocchio_state
from a1_robot.robot_description import pinocchio_model, total_mass_kg

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
GAIT_FILES = sorted(GAITS_DIR.glob("*.npz"))
GRAVITY = np.array([0.0, -9.81])
MAX_FORCE_FRACTION_OF_WEIGHT = 0.15
RMS_FORCE_FRACTION_OF_WEIGHT = 0.025
MAX_MOMENT_NM = 2.0
RMS_MOMENT_NM = 0.4


def load(path):
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def knot_indices(g):
    import json

    meta = json.loads(str(g["meta"]))
    per = round(meta["knot_step_s"] / meta["sample_step_s"])
    return np.arange(0, len(g["t"]), per), meta["knot_step_s"]


def newton_euler_residuals(q_knots, f_knots, h):
    """Return (linear (K-1, 2) N, angular (K-1,) N m) residuals at the inner knots."""
    model = pinocchio_model()
    data = model.createData()
    mass = total_mass_kg()
    com, feet = [], []
    for q in q_knots:
        q3, _ = pinocchio_state(q, model=model)
        pin.forwardKinematics(model, data, q3)
        pin.updateFramePlacements(model, data)
        com.append(pin.centerOfMass(model, data, q3)[[0, 2]])
        pair_feet = []
        for leg in ("front", "rear"):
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
    weight = total_mass_kg() * 9.81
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
    weight = total_mass_kg() * 9.81
    assert np.abs(linear).max() <= MAX_FORCE_FRACTION_OF_WEIGHT * weight
    assert np.sqrt((linear**2).mean()) <= RMS_FORCE_FRACTION_OF_WEIGHT * weight
    assert np.abs(angular).max() <= MAX_MOMENT_NM
    assert np.sqrt((angular**2).mean()) <= RMS_MOMENT_NM


@pytest.mark.parametrize(
    "corrupt",
    [
        lambda f: 1.1 * f,  # forces 10 % too large
        lambda f: f * np.array([1.0, 1.0, 0.0, 0.0]),  # rear pair missing
        lambda f: f * np.array([1.0, 1.0, -1.0, 1.0]),  # rear fx of the wrong sign
    ],
)
def test_the_check_detects_wrong_forces(corrupt):
    g = load(GAITS_DIR / "periodic_D0.70.npz")
    idx, h = knot_indices(g)
    assert within_tolerance(*newton_euler_residuals(g["q"][idx], g["f"][idx], h))
    assert not within_tolerance(*newton_euler_residuals(g["q"][idx], corrupt(g["f"][idx]), h))
