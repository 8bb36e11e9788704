"""The lateral filter (joint_pd_bridge.lateral_filter): late motion capture plus the IMU."""

import math

import numpy as np
import pytest

from joint_pd_bridge.lateral_filter import LateralFilter

PERIOD_S = 0.001


def lateral_filter() -> LateralFilter:
    return LateralFilter(PERIOD_S, 0.1, 0.001, 0.1)


def run(filter_: LateralFilter, seconds: float, y_of, a_of, latency_s=0.015, pose_every=10,
        noise_m=0.0, seed=0):
    """Tick ``filter_`` for ``seconds``: IMU every tick, a pose every ``pose_every`` ticks."""
    rng = np.random.default_rng(seed)
    pending = []
    for tick in range(round(seconds / PERIOD_S)):
        t = tick * PERIOD_S
        filter_.predict(t, a_of(t))
        if tick % pose_every == 0:
            pending.append((t, y_of(t) + noise_m * rng.standard_normal()))
        while pending and pending[0][0] <= t - latency_s:
            stamp, y = pending.pop(0)
            filter_.fuse(t - stamp, y)


def test_before_the_first_pose_it_reports_zero_and_the_first_pose_initializes_it():
    f = lateral_filter()
    f.predict(0.0, 5.0)
    assert not f.initialized and (f.y_m, f.vy_m_s) == (0.0, 0.0)
    assert f.fuse(0.01, 0.2)
    assert f.initialized and f.y_m == 0.2 and f.vy_m_s == 0.0


def test_a_constant_lateral_velocity_is_found_from_late_noisy_poses():
    f = lateral_filter()
    run(f, 1.0, lambda t: 0.01 + 0.2 * t, lambda t: 0.0, noise_m=0.001)
    assert f.vy_m_s == pytest.approx(0.2, abs=0.02)
    assert f.y_m == pytest.approx(0.01 + 0.2 * 0.999, abs=0.003)  # now, not 15 ms ago


def test_the_imu_carries_the_estimate_between_poses():
    f = lateral_filter()
    run(f, 0.5, lambda t: 0.5 * 2.0 * t * t, lambda t: 2.0)
    t = 0.499
    assert f.vy_m_s == pytest.approx(2.0 * t, abs=0.01)
    assert f.y_m == pytest.approx(t * t, abs=0.002)


@pytest.mark.parametrize("age_s, y_m", [(-0.001, 0.0), (0.2, 0.0), (math.nan, 0.0),
                                         (0.01, math.inf)])
def test_poses_from_the_future_too_old_or_not_finite_are_refused(age_s, y_m):
    f = lateral_filter()
    f.fuse(0.0, 0.0)
    assert not f.fuse(age_s, y_m)
    assert f.y_m == 0.0


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="period_s"):
        LateralFilter(0.0, 0.1, 0.001, 0.1)


def test_a_lost_motion_capture_makes_it_forget_instead_of_integrating_a_bias():
    f = lateral_filter()
    run(f, 0.5, lambda t: 0.05, lambda t: 0.0)
    assert f.initialized and f.y_m == pytest.approx(0.05, abs=0.002)
    for tick in range(500, 2500):  # 2 s with no pose and a 1-degree tilt's false acceleration
        f.predict(tick * PERIOD_S, 0.17)
    assert not f.initialized and (f.y_m, f.vy_m_s) == (0.0, 0.0)
    assert f.fuse(0.01, 0.04) and f.y_m == 0.04  # the next pose starts it again


def test_a_skipped_tick_is_predicted_over_its_time():
    f = lateral_filter()
    f.predict(0.0, 0.0)
    f.fuse(0.0, 0.0)
    f.predict(0.001, 1.0)
    f.predict(0.003, 1.0)  # one LowState rejected in between
    assert f.vy_m_s == pytest.approx(0.003)
