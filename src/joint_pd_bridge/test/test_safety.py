"""The PD side's safety checks: the damping command, the finiteness check before the wire,
position protection (armed only once inside the range) and power protection's net counter."""

import numpy as np
import pytest

from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES
from a1_robot.lowlevel import POS_STOP_F, LowCmd, LowState
from a1_robot.robot_config import load_robot_config
from a1_robot.urdf import urdf_joint_limits
from joint_pd_bridge.safety import (
    PositionProtect,
    PowerProtect,
    _numpy_sum,
    damping_lowcmd,
    joint_limits_sdk,
    lowcmd_is_finite,
)

MARGIN_RAD = 0.05


def standing_state() -> LowState:
    state = LowState()
    state.q[:NUM_MOTORS] = load_robot_config().stance_joint_angles_sdk()
    return state


def powered_state(tau_nm: float, dq_rad_s: float) -> LowState:
    state = standing_state()
    state.tau_est[:NUM_MOTORS] = tau_nm
    state.dq[:NUM_MOTORS] = dq_rad_s
    return state


# ---- damping_lowcmd and lowcmd_is_finite

def test_damping_is_a_pure_velocity_gain_on_the_twelve_motors():
    cmd = damping_lowcmd(2.5)
    np.testing.assert_array_equal(cmd.kd[:NUM_MOTORS], 2.5)
    np.testing.assert_array_equal(cmd.kp[:NUM_MOTORS], 0.0)
    np.testing.assert_array_equal(cmd.tau[:NUM_MOTORS], 0.0)
    np.testing.assert_array_equal(cmd.dq[:NUM_MOTORS], 0.0)  # toward zero velocity
    np.testing.assert_array_equal(cmd.q[:NUM_MOTORS], POS_STOP_F)  # no position term
    # the unused slots keep the SDK's no-torque defaults
    np.testing.assert_array_equal(cmd.kd[NUM_MOTORS:], 0.0)
    np.testing.assert_array_equal(cmd.kp[NUM_MOTORS:], 0.0)


def test_each_damping_command_is_a_new_object():
    a, b = damping_lowcmd(1.0), damping_lowcmd(1.0)
    a.kd[0] = 7.0
    assert b.kd[0] == 1.0


def test_the_damping_and_default_commands_are_finite():
    assert lowcmd_is_finite(damping_lowcmd(2.0))
    assert lowcmd_is_finite(LowCmd())  # POS_STOP_F and VEL_STOP_F are finite numbers


@pytest.mark.parametrize("field", ["q", "dq", "tau", "kp", "kd"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_value_on_a_used_motor_is_caught(field, bad):
    cmd = damping_lowcmd(2.0)
    getattr(cmd, field)[11] = bad
    assert not lowcmd_is_finite(cmd)


def test_a_non_finite_value_in_an_unused_slot_is_not_checked():
    cmd = damping_lowcmd(2.0)
    cmd.tau[NUM_MOTORS] = np.nan  # slots 12..19 carry no motor on the A1
    assert lowcmd_is_finite(cmd)


# ---- joint limits

def test_joint_limits_are_the_urdf_ranges_in_sdk_order():
    lower, upper = joint_limits_sdk()
    limits = urdf_joint_limits()
    assert lower.shape == upper.shape == (NUM_MOTORS,)
    for motor, name in enumerate(SDK_JOINT_NAMES):
        assert lower[motor] == limits[name].lower_rad
        assert upper[motor] == limits[name].upper_rad
    assert np.all(lower < upper)


# ---- PositionProtect

def test_position_protect_does_not_trip_before_it_is_armed():
    lower, _ = joint_limits_sdk()
    protect = PositionProtect(MARGIN_RAD)
    state = standing_state()
    state.q[2] = lower[2] + 0.5 * MARGIN_RAD  # FR calf inside its margin: lying on its stop
    for _ in range(3):
        assert protect.check(state) is None
    assert not protect.armed


def test_position_protect_arms_inside_and_then_trips_outside_naming_the_joint():
    _, upper = joint_limits_sdk()
    protect = PositionProtect(MARGIN_RAD)
    assert protect.check(standing_state()) is None
    assert protect.armed
    assert protect.check(standing_state()) is None  # armed and inside: fine
    state = standing_state()
    state.q[4] = upper[4] - 0.5 * MARGIN_RAD  # FL thigh past upper - margin
    why = protect.check(state)
    assert why is not None
    assert "position protection" in why and SDK_JOINT_NAMES[4] in why
    assert f"{upper[4] - MARGIN_RAD:+.3f}" in why


def test_position_protect_names_the_first_joint_outside():
    lower, _ = joint_limits_sdk()
    protect = PositionProtect(MARGIN_RAD)
    protect.check(standing_state())
    state = standing_state()
    state.q[8] = lower[8]  # RR calf at its stop
    state.q[11] = lower[11]  # RL calf at its stop
    why = protect.check(state)
    assert SDK_JOINT_NAMES[8] in why and SDK_JOINT_NAMES[11] not in why


def test_position_protect_reset_disarms():
    lower, _ = joint_limits_sdk()
    protect = PositionProtect(MARGIN_RAD)
    protect.check(standing_state())
    protect.reset()
    assert not protect.armed
    state = standing_state()
    state.q[2] = lower[2]
    assert protect.check(state) is None  # disarmed again: the stand-up may start from here


def test_a_negative_margin_allows_joints_beyond_the_urdf_range():
    lower, _ = joint_limits_sdk()
    protect = PositionProtect(-0.15)
    protect.check(standing_state())
    state = standing_state()
    state.q[2] = lower[2] - 0.1  # 0.1 rad past the stop: inside the widened range
    assert protect.check(state) is None
    state.q[2] = lower[2] - 0.2
    assert protect.check(state) is not None


def test_position_protect_reads_only_motors_0_to_11():
    protect = PositionProtect(MARGIN_RAD)
    protect.check(standing_state())
    state = standing_state()
    state.q[NUM_MOTORS:] = 100.0
    assert protect.check(state) is None


# ---- PowerProtect

def test_power_protect_trips_after_more_than_max_ticks_over_the_limit():
    protect = PowerProtect(limit_w=1000.0, max_ticks=5)
    over = powered_state(10.0, 10.0)  # 12 x 100 W = 1200 W
    results = [protect.check(over) for _ in range(6)]
    assert results[:5] == [None] * 5
    assert results[5] is not None and "power protection" in results[5]
    assert "1200 W" in results[5] and "1000 W" in results[5]
    assert protect.count == 6


def test_power_is_the_sum_of_absolute_tau_times_dq():
    protect = PowerProtect(limit_w=1000.0, max_ticks=5)
    state = standing_state()
    state.tau_est[:NUM_MOTORS] = 10.0
    state.dq[:NUM_MOTORS] = np.where(np.arange(NUM_MOTORS) % 2 == 0, 9.0, -9.0)
    assert protect.check(state) is None  # sum |10 * +-9| = 1080 W: the signs do not cancel
    assert protect.count == 1
    state.dq[:NUM_MOTORS] = 8.0  # 960 W: under
    assert protect.check(state) is None
    assert protect.count == 0


def test_power_protect_counts_down_below_the_limit_and_not_below_zero():
    protect = PowerProtect(limit_w=1000.0, max_ticks=5)
    over, under = powered_state(10.0, 10.0), powered_state(1.0, 1.0)
    for _ in range(3):
        protect.check(over)
    for _ in range(2):
        assert protect.check(under) is None
    assert protect.count == 1
    for _ in range(4):
        protect.check(under)
    assert protect.count == 0  # clamped at 0: earlier quiet ticks bank no credit
    for _ in range(5):
        assert protect.check(over) is None
    assert protect.check(over) is not None


def test_power_exactly_at_the_limit_does_not_count():
    protect = PowerProtect(limit_w=1200.0, max_ticks=0)
    assert protect.check(powered_state(10.0, 10.0)) is None
    assert protect.count == 0


def test_power_protect_reset_zeroes_the_counter():
    protect = PowerProtect(limit_w=1000.0, max_ticks=5)
    for _ in range(4):
        protect.check(powered_state(10.0, 10.0))
    protect.reset()
    assert protect.count == 0
    for _ in range(5):
        assert protect.check(powered_state(10.0, 10.0)) is None


def test_a_value_past_float32_range_is_refused_before_the_encoder():
    from joint_pd_bridge.safety import damping_lowcmd, lowcmd_is_finite

    cmd = damping_lowcmd(2.0)
    assert lowcmd_is_finite(cmd)
    cmd.tau[2] = 1e39  # finite in float64, but the float32 wire field cannot hold it
    assert not lowcmd_is_finite(cmd)


def test_a_nan_joint_trips_an_armed_position_protection_and_counts_as_over_power():
    import math

    from a1_robot.lowlevel import LowState
    from joint_pd_bridge.safety import PositionProtect, PowerProtect

    lower, upper = joint_limits_sdk()
    state = LowState()
    state.q[:12] = 0.5 * (lower + upper)
    protect = PositionProtect(0.05)
    assert protect.check(state) is None and protect.armed
    state.q[5] = math.nan
    assert protect.check(state) is not None
    power = PowerProtect(1000.0, 2)
    state.tau_est[:12] = math.nan
    assert [power.check(state) is None for _ in range(3)] == [True, True, False]


def test_power_protection_sums_the_power_in_numpys_order():
    """The plain-float sum is numpy's, bit for bit, for the 12 motors (and any 8 to 15 values)."""
    rng = np.random.default_rng(3)
    for size in (8, 12, 15):
        for _ in range(2000):
            values = np.abs(rng.normal(0.0, 1.0, size) * 10.0 ** rng.integers(-3, 4, size))
            assert _numpy_sum(values.tolist()) == float(np.sum(values))
