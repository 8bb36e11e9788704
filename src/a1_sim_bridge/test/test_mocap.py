"""The simulated motion capture: rate, latency, noise and dropouts, reproducible by seed."""

import numpy as np
import pytest

from a1_sim_bridge.mocap import MocapSettings, MocapSimulator
from a1_sim_bridge.sim_core import GroundTruth

TRUTH = GroundTruth(sim_time_s=0.0, position_m=np.array([1.0, 0.02, 0.3]),
                    quaternion_wxyz=np.array([1.0, 0.0, 0.0, 0.0]),
                    linear_velocity_m_s=np.zeros(3), angular_velocity_rad_s=np.zeros(3))


def run(settings, steps=2000):
    mocap = MocapSimulator(settings, 0.001)
    delivered = []
    for step in range(steps):
        now = step * 0.001
        for sample in mocap.after_step(step, now, lambda: TRUTH):
            delivered.append((now, sample))
    return mocap, delivered


def test_samples_come_at_the_rate_late_by_the_latency_and_stamped_at_capture():
    mocap, delivered = run(MocapSettings(rate_hz=100.0, latency_s=0.015, dropout=0.0))
    assert mocap.captured == 200 and len(delivered) == 199  # the last one still in flight
    for now, sample in delivered:
        assert now - sample.stamp_s == pytest.approx(0.015, abs=1e-9)
        assert round(sample.stamp_s * 1000) % 10 == 0
    stamps = [s.stamp_s for _, s in delivered]
    assert np.allclose(np.diff(stamps), 0.01)


def test_noise_has_the_set_spread_and_dropouts_the_set_rate():
    mocap, delivered = run(MocapSettings(rate_hz=1000.0, latency_s=0.0, dropout=0.1,
                                         position_noise_m=0.002), steps=20000)
    positions = np.array([s.position_m for _, s in delivered])
    assert np.std(positions[:, 0] - TRUTH.position_m[0]) == pytest.approx(0.002, rel=0.05)
    assert mocap.dropped / mocap.captured == pytest.approx(0.1, abs=0.01)
    for _, sample in delivered[:50]:
        assert np.linalg.norm(sample.quaternion_wxyz) == pytest.approx(1.0)


def test_the_same_seed_gives_the_same_samples_and_zero_rate_none():
    settings = MocapSettings(seed=4)
    _, one = run(settings, 300)
    _, two = run(settings, 300)
    assert [s.position_m.tolist() for _, s in one] == [s.position_m.tolist() for _, s in two]
    mocap, none = run(MocapSettings(rate_hz=0.0), 300)
    assert none == [] and not mocap.enabled


@pytest.mark.parametrize("settings", [dict(rate_hz=300.0), dict(dropout=1.5),
                                      dict(latency_s=-0.01)])
def test_bad_settings_are_refused(settings):
    with pytest.raises(ValueError):
        MocapSimulator(MocapSettings(**settings), 0.001)
