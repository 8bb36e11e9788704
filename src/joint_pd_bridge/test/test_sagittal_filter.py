"""The estimator's Kalman filter steps against the textbook equations, written out by hand."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from joint_pd_bridge.sagittal_filter import (
    NX,
    SagittalFilter,
    foothold_relative_variance,
    measurement_matrix,
)

DT_S = 0.001


@pytest.fixture
def kf(estimator_settings) -> SagittalFilter:
    return SagittalFilter(estimator_settings)


def random_covariance(seed: int) -> np.ndarray:
    a = np.random.default_rng(seed).normal(size=(NX, NX)) * 0.01
    return a @ a.T + 1e-4 * np.eye(NX)


def random_state(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=NX) * 0.1


def test_the_prediction_is_constant_acceleration_with_white_acceleration_noise(kf):
    x, p = random_state(1), random_covariance(1)
    acc = (0.5, -9.0)
    x_new, p_new = kf.predict(x, p, acc, DT_S, (True, False))
    f = np.eye(NX)
    f[0, 2] = f[1, 3] = DT_S
    s = kf.settings
    qa = s.acceleration_noise_m_s2_per_sqrt_hz**2
    q = np.zeros((NX, NX))
    for k in (0, 1):  # the discretized white-acceleration block of each axis
        q[k, k], q[k, k + 2], q[k + 2, k + 2] = qa * DT_S**3 / 3, qa * DT_S**2 / 2, qa * DT_S
        q[k + 2, k] = q[k, k + 2]
        q[4 + k, 4 + k] = s.foothold_drift_m_per_sqrt_s**2 * DT_S  # front in stance only
    b = np.zeros((NX, 2))
    b[0, 0] = b[1, 1] = DT_S**2 / 2
    b[2, 0] = b[3, 1] = DT_S
    np.testing.assert_allclose(x_new, f @ x + b @ np.array(acc), rtol=0, atol=1e-15)
    np.testing.assert_allclose(p_new, f @ p @ f.T + q, rtol=0, atol=1e-15)


@pytest.mark.parametrize("used", [(True, True), (True, False), (False, True)])
@pytest.mark.parametrize("expected", [None, (True, True), (False, True)])
def test_the_update_is_the_kalman_update(kf, used, expected):
    x, p = random_state(2), random_covariance(2)
    r = [0.18, -0.27, -0.19, -0.28]
    r_dot = [0.01, -0.02, 0.03, 0.0]
    x_new, p_new = kf.correct(x, p, used, expected, r, r_dot)
    # by hand: H maps the state to [foothold - trunk, trunk velocity] per used pair
    s = kf.settings
    h_rows, y, noise = [], [], []
    for leg in (0, 1):
        if not used[leg]:
            continue
        scale = s.unexpected_contact_noise_scale if expected and not expected[leg] else 1.0
        for k in (0, 1):
            row = np.zeros(NX)
            row[k], row[4 + 2 * leg + k] = -1.0, 1.0
            h_rows.append(row)
            y.append(r[2 * leg + k])
            noise.append((scale * s.leg_position_noise_m) ** 2)
        for k in (0, 1):
            row = np.zeros(NX)
            row[2 + k] = 1.0
            h_rows.append(row)
            y.append(-r_dot[2 * leg + k])
            noise.append((scale * s.leg_velocity_noise_m_s) ** 2)
    h = np.array(h_rows)
    gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + np.diag(noise))
    np.testing.assert_allclose(x_new, x + gain @ (np.array(y) - h @ x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(p_new, (np.eye(NX) - gain @ h) @ p, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(p_new, p_new.T)


def test_no_pair_no_update(kf):
    x, p = random_state(3), random_covariance(3)
    x_new, p_new = kf.correct(x, p, (False, False), None, [0.0] * 4, [0.0] * 4)
    assert x_new is x and p_new is p
    assert measurement_matrix((False, False))[0].shape == (0, NX)


def test_a_new_stance_latches_its_foothold_by_state_augmentation(kf):
    x, p = random_state(4), random_covariance(4)
    r = [0.18, -0.27, -0.19, -0.28]
    x_new, p_new = kf.latch(x, p, (False, True), (True, False), r)  # the rear pair lands
    np.testing.assert_array_equal(x_new[6:8], x[0:2] + r[2:4])
    np.testing.assert_array_equal(x_new[:6], x[:6])  # the front foothold stays
    noise = kf.settings.leg_position_noise_m**2
    np.testing.assert_allclose(p_new[6:8, 6:8], p[0:2, 0:2] + noise * np.eye(2), atol=1e-18)
    np.testing.assert_array_equal(p_new[6:8, :6], p[0:2, :6])  # cross-covariances: the trunk's
    np.testing.assert_array_equal(p_new, p_new.T)
    # a pair already in stance latches nothing
    same_x, same_p = kf.latch(x, p, (True, False), (True, False), r)
    assert same_x is x and same_p is p


def standing_filter_state(kf):
    r = [0.18, -0.27, -0.19, -0.28]
    return kf.initial_state((0.0, 0.29), r, [0.0] * 4)


def test_a_still_foot_is_used_and_a_sliding_one_gated(kf):
    x, p = standing_filter_state(kf)
    still = [0.0] * 4
    assert kf.gate(x, p, (True, True), None, still, DT_S, 0.0) == ((True, True), 0.0)
    sliding_front = [-0.5, 0.0, 0.0, 0.0]  # the front feet move 0.5 m/s relative to the trunk
    assert kf.gate(x, p, (True, True), None, sliding_front, DT_S, 0.0) == ((False, True), 0.0)
    assert kf.gate(x, p, (False, False), None, still, DT_S, 0.02) == ((False, False), 0.0)


def test_when_every_pair_stays_gated_the_prediction_is_the_suspect(kf):
    x, p = standing_filter_state(kf)
    sliding = [0.5, 0.0, 0.5, 0.0]
    gated_s = 0.0
    steps = 0
    while True:
        used, gated_s = kf.gate(x, p, (True, True), None, sliding, DT_S, gated_s)
        steps += 1
        if used != (False, False):
            break
        assert gated_s == pytest.approx(steps * DT_S)
    assert used == (True, True) and gated_s == 0.0
    # after max_gated_s (the gated time is a float sum of the steps: to within one step)
    assert abs(steps - kf.settings.max_gated_s / DT_S) <= 1


def test_an_external_position_is_the_kalman_update_of_x_z(kf):
    x, p = random_state(5), random_covariance(5)
    innovation = (0.01, -0.004)
    x_new, p_new, correction = kf.fuse_position(x, p, innovation)
    h = np.zeros((2, NX))
    h[0, 0] = h[1, 1] = 1.0
    noise = kf.settings.external_position_noise_m**2 * np.eye(2)
    gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + noise)
    np.testing.assert_allclose(correction, gain @ np.array(innovation), rtol=0, atol=1e-15)
    np.testing.assert_allclose(x_new, x + correction, rtol=0, atol=1e-15)
    np.testing.assert_allclose(p_new, (np.eye(NX) - gain @ h) @ p, rtol=0, atol=1e-12)


def test_the_initial_state_stands_on_both_footholds(kf):
    r = [0.18, -0.27, -0.19, -0.28]
    x, p = kf.initial_state((0.01, 0.29), r, [0.02, 0.0, 0.0, -0.04])
    np.testing.assert_allclose(x, [0.01, 0.29, -0.01, 0.02, 0.19, 0.02, -0.18, 0.01],
                               atol=1e-15)
    s = kf.settings
    assert p[0, 0] == s.initial_position_std_m**2
    assert p[2, 2] == s.initial_velocity_std_m_s**2
    # relative to a foothold the trunk is known to the leg noise, whatever its absolute std
    assert foothold_relative_variance(p) == pytest.approx(s.leg_position_noise_m**2)
    wide = dataclasses.replace(s, initial_position_std_m=1.0)
    _, p_wide = SagittalFilter(wide).initial_state((0.01, 0.29), r, [0.0] * 4)
    assert foothold_relative_variance(p_wide) == pytest.approx(s.leg_position_noise_m**2)
