"""The jumping controller's laws: mapping to SDK motors, eq. (10) sign and Jacobian, eq. (8)
composition, the lateral stabilizer's signs, and the refusal of non-finite commands.

Each law on the plain-float path the jump controller calls every tick; a non-finite input
passes through the laws and is refused by the one check of the command (:func:`pair_lowcmd`)."""

import numpy as np
import pytest

from a1_robot.joint_order import SDK_JOINT_NAMES
from a1_robot.planar_model import PlanarModel
from joint_pd_bridge.control_laws import (
    ControlLawError,
    feedforward_nm,
    pair_jacobian_index,
    pair_lowcmd,
    pairs_to_sdk,
    swing_pd_torques,
    yaw_differential_nm,
    yaw_differential_sdk,
)

# A mid-flight-like configuration: trunk pitched, legs bent differently front and rear.
Q = np.array([0.1, 0.35, 0.1, 0.5, -1.3, 0.9, -1.5])
KP = np.array([500.0, 500.0])
KD = np.array([10.0, 10.0])


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


def swing_torques(model: PlanarModel, q: np.ndarray, v: np.ndarray, target: np.ndarray,
                  target_velocity: np.ndarray) -> np.ndarray:
    """Eq. (10)'s (4,) torques as the jump controller evaluates them: the model's ``feet_state``
    at ``(q, v)`` (positions, velocities, then the Jacobian), then :func:`swing_pd_torques`;
    ``target``, ``target_velocity`` (2, 2) rows ``[front, rear]``, columns ``(x, z)``."""
    feet = model.create_data().bind("feet_state").values([*q.tolist(), *v.tolist()])
    return np.array(swing_pd_torques(
        feet[0:4], feet[4:8], [feet[k] for k in pair_jacobian_index(8)],
        np.ravel(target).tolist(), np.ravel(target_velocity).tolist(), KP.tolist(), KD.tolist()))


def lowcmd(q_des=(0.0,) * 4, dq_des=(0.0,) * 4, kp=(0.0,) * 4, kd=(0.0,) * 4, tau_nm=(0.0,) * 4,
           hip_gains=(0.0, 0.0), torque_limit_nm=33.5, extra_tau_sdk_nm=None):
    """:func:`pair_lowcmd` of these values as plain floats (the controller's call)."""
    extra = None if extra_tau_sdk_nm is None else list(extra_tau_sdk_nm)
    return pair_lowcmd(list(q_des), list(dq_des), list(kp), list(kd), list(tau_nm), *hip_gains,
                       torque_limit_nm, extra)


def test_pairs_map_to_both_legs_of_their_pair_and_hips_get_their_value():
    out = pairs_to_sdk(np.array([1.0, 2.0, 3.0, 4.0]), hip_value=-7.0)
    values = dict(zip(SDK_JOINT_NAMES, out, strict=True))
    for leg in ("FR", "FL"):
        assert (values[f"{leg}_thigh_joint"], values[f"{leg}_calf_joint"]) == (1.0, 2.0)
    for leg in ("RR", "RL"):
        assert (values[f"{leg}_thigh_joint"], values[f"{leg}_calf_joint"]) == (3.0, 4.0)
    assert all(values[f"{leg}_hip_joint"] == -7.0 for leg in ("FR", "FL", "RR", "RL"))


def test_cartesian_pd_is_zero_on_target(model):
    target = model.foot_positions(Q)
    tau = swing_torques(model, Q, np.zeros(7), target, np.zeros((2, 2)))
    np.testing.assert_allclose(tau, 0.0, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("pair", [0, 1])
def test_cartesian_pd_moves_the_foot_toward_its_target(model, pair, axis):
    # A foot short of its target gets joint torques whose (gradient) step brings it closer.
    target = model.foot_positions(Q)
    target[pair, axis] += 0.03
    tau = swing_torques(model, Q, np.zeros(7), target, np.zeros((2, 2)))
    step = Q.copy()
    step[3:] += 1e-4 * tau
    before = np.linalg.norm(model.foot_positions(Q)[pair] - target[pair])
    after = np.linalg.norm(model.foot_positions(step)[pair] - target[pair])
    assert after < before


def test_cartesian_pd_is_the_transposed_jacobian_of_the_pd_force(model):
    # J from finite differences of the foot positions, independent of foot_jacobians().
    rng = np.random.default_rng(3)
    target = model.foot_positions(Q) + rng.normal(0.0, 0.02, (2, 2))
    v = rng.normal(0.0, 1.0, 7)
    target_velocity = rng.normal(0.0, 0.5, (2, 2))
    force = KP * (target - model.foot_positions(Q)) + KD * (
        target_velocity - model.foot_velocities(Q, v))
    expected = np.empty(4)
    for pair, columns in enumerate(((3, 4), (5, 6))):
        jacobian = np.empty((2, 2))
        for k, column in enumerate(columns):
            dq = np.zeros(7)
            dq[column] = 1e-6
            jacobian[:, k] = (model.foot_positions(Q + dq)[pair]
                              - model.foot_positions(Q - dq)[pair]) / 2e-6
        expected[2 * pair : 2 * pair + 2] = jacobian.T @ force[pair]
    tau = swing_torques(model, Q, v, target, target_velocity)
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-8)


def test_a_nan_target_reaches_no_command(model):
    target = model.foot_positions(Q)
    target[0, 0] = np.nan
    tau = swing_torques(model, Q, np.zeros(7), target, np.zeros((2, 2)))
    with pytest.raises(ControlLawError, match="tau_nm is not finite"):
        lowcmd(tau_nm=tau.tolist())


def test_feedforward_is_tau_d_plus_the_clipped_correction():
    tau_d = [1.0, -2.0, 3.0, -4.0]
    without = feedforward_nm(tau_d, None, 5.0)
    assert without == tau_d and without is not tau_d
    assert feedforward_nm(tau_d, [0.5, -20.0, 20.0, 0.0], 5.0) == [1.5, -7.0, 8.0, -4.0]


def test_a_nan_correction_reaches_no_command():
    tau = feedforward_nm([0.0] * 4, [0.0, np.nan, 0.0, 0.0], 5.0)
    with pytest.raises(ControlLawError, match="tau_nm is not finite"):
        lowcmd(tau_nm=tau)


def test_lowcmd_carries_targets_gains_and_feedforward_with_hips_held_at_zero():
    cmd = lowcmd([0.1, -1.0, 0.2, -1.1], [1.0, 2.0, 3.0, 4.0], [100.0] * 4, [2.0] * 4,
                 [5.0, 6.0, 7.0, 8.0], hip_gains=(40.0, 1.0), torque_limit_nm=33.5,
                 extra_tau_sdk_nm=np.arange(12.0).tolist())
    hips = [0, 3, 6, 9]
    np.testing.assert_array_equal(cmd.q[hips], 0.0)
    np.testing.assert_array_equal(cmd.kp[hips], 40.0)
    np.testing.assert_array_equal(cmd.kd[hips], 1.0)
    np.testing.assert_array_equal(cmd.tau[hips], np.arange(12.0)[hips])
    assert cmd.q[1] == 0.1 and cmd.q[8] == -1.1  # FR thigh, RR calf
    assert cmd.tau[4] == 5.0 + 4.0 and cmd.tau[11] == 8.0 + 11.0  # FL thigh, RL calf + extra
    np.testing.assert_array_equal(cmd.kp[12:], 0.0)  # unused slots keep the no-torque default


@pytest.mark.parametrize("field", ["q_des", "dq_des", "kp", "kd", "tau_nm"])
def test_lowcmd_refuses_non_finite_values(field):
    with pytest.raises(ControlLawError, match=f"{field} is not finite"):
        lowcmd(**{field: [0.0, np.inf, 0.0, 0.0]}, hip_gains=(10.0, 1.0))


def test_lowcmd_clips_every_feedforward_to_the_motor_limit():
    # Neither the motors nor the SDK limit tau: a feed-forward beyond 33.5 N m must not leave.
    cmd = lowcmd(tau_nm=[40.0, -50.0, 33.0, -20.0], extra_tau_sdk_nm=[5.0] * 12)
    assert cmd.tau[1] == 33.5 and cmd.tau[2] == -33.5  # FR thigh 45 -> 33.5, calf -45 -> -33.5
    assert cmd.tau[7] == 33.5 and cmd.tau[8] == -15.0  # RR thigh 38 -> 33.5, calf -15 kept
    assert cmd.tau[0] == 5.0  # hips: the extra alone
    with pytest.raises(ControlLawError, match="torque_limit_nm"):
        lowcmd(torque_limit_nm=0.0)


def test_yaw_differential_turns_back_toward_the_course_line():
    gains = dict(yaw_kp_nm_per_rad=10.0, yaw_kd_nm_s_per_rad=8.0, lateral_to_yaw_rad_per_m=0.5,
                 max_yaw_target_rad=0.15, max_differential_nm=6.0)
    assert yaw_differential_nm(0.0, 0.1, 0.0, **gains) < 0.0  # turned left: push it right
    assert yaw_differential_nm(0.0, 0.0, 0.2, **gains) < 0.0  # turning left: brake
    assert yaw_differential_nm(-0.1, 0.0, 0.0, **gains) > 0.0  # drifted right: head left
    assert yaw_differential_nm(0.0, -5.0, 0.0, **gains) == 6.0  # clipped
    with pytest.raises(ControlLawError):
        yaw_differential_nm(np.nan, 0.0, 0.0, **gains)


def test_yaw_differential_goes_on_the_thighs_of_contact_pairs_only():
    out = dict(zip(SDK_JOINT_NAMES, yaw_differential_sdk((False, True), 2.0),
                   strict=True))
    assert out["RR_thigh_joint"] == 2.0 and out["RL_thigh_joint"] == -2.0
    assert sum(abs(v) for v in out.values()) == 4.0
