"""The out-of-plane laws' signs and bounds (joint_pd_bridge.lateral_control), on plain numbers."""

import math

import pytest

from a1_robot.joint_order import LEG_PAIR, LEG_SIDE
from joint_pd_bridge.lateral_control import (
    LateralControlError,
    LateralGains,
    out_of_plane_command,
)
from joint_pd_bridge.planar_state import LateralState

GAINS = LateralGains(y_kp_n_per_m=600.0, y_kd_n_s_per_m=120.0, yaw_kp_nm_per_rad=60.0,
                     yaw_kd_nm_s_per_rad=6.0, roll_kp_nm_per_rad=60.0, roll_kd_nm_s_per_rad=4.0,
                     max_force_n=60.0, placement_gain=1.0, max_hip_angle_rad=0.2)
DEPTH = (0.28, 0.30)
HIP_X = (0.1805, -0.1805)
HALF_WIDTH = 0.13
BOTH, FRONT_ONLY, AIR = (True, True), (True, False), (False, False)


def lateral(y=0.0, yaw=0.0, yaw_rate=0.0, vy=0.0, roll=0.0, roll_rate=0.0) -> LateralState:
    return LateralState(y, yaw, yaw_rate, vy, roll, roll_rate)


def command(state, contact=BOTH, gains=GAINS):
    return out_of_plane_command(state, contact, DEPTH, HIP_X, HALF_WIDTH, gains)


def ground_force_y(cmd) -> list[float]:
    """Each foot's lateral ground force from its hip torque (tau = -depth f_y)."""
    return [-tau / DEPTH[pair] for tau, pair in zip(cmd.hip_tau_nm, LEG_PAIR, strict=True)]


def test_a_trunk_left_of_the_line_is_pushed_back_right_and_its_velocity_damped():
    forces = ground_force_y(command(lateral(y=0.05)))
    assert all(f < 0.0 for f in forces)
    assert sum(forces) == pytest.approx(-600.0 * 0.05)
    moving = ground_force_y(command(lateral(vy=-0.1)))
    assert sum(moving) == pytest.approx(12.0)  # moving right: pushed left


def test_a_heading_to_the_left_is_turned_back_by_opposite_front_and_rear_forces():
    forces = ground_force_y(command(lateral(yaw=0.05)))
    moment = sum(f * HIP_X[pair] for f, pair in zip(forces, LEG_PAIR, strict=True))
    assert moment == pytest.approx(-60.0 * 0.05)
    assert sum(forces) == pytest.approx(0.0, abs=1e-12)  # no net lateral force


def test_one_stance_pair_takes_the_whole_lateral_force_and_no_yaw_share():
    cmd = command(lateral(y=0.05, yaw=0.1), FRONT_ONLY)
    forces = ground_force_y(cmd)
    assert forces[LEG_PAIR.index(1)] == 0.0
    assert sum(forces) == pytest.approx(-30.0)


def test_a_roll_to_the_right_pushes_the_right_feet_harder():
    cmd = command(lateral(roll=0.1))
    for side, force in zip(LEG_SIDE, cmd.vertical_force_n, strict=True):
        assert (force > 0.0) == (side < 0.0)
    moment = sum(side * HALF_WIDTH * force for side, force in zip(LEG_SIDE, cmd.vertical_force_n,
                                                                  strict=True))
    assert moment == pytest.approx(-6.0)


def test_the_roll_law_cancels_the_roll_moment_of_the_lateral_force():
    cmd = command(lateral(y=0.05))
    lateral_moment = sum(DEPTH[pair] * f for f, pair in zip(ground_force_y(cmd), LEG_PAIR,
                                                             strict=True))
    vertical_moment = sum(side * HALF_WIDTH * f for side, f in zip(LEG_SIDE, cmd.vertical_force_n,
                                                                  strict=True))
    assert lateral_moment + vertical_moment == pytest.approx(0.0, abs=1e-12)


def test_swing_feet_are_placed_back_on_their_line():
    cmd = command(lateral(y=0.03), AIR)
    for pair, angle in zip(LEG_PAIR, cmd.hip_q_rad, strict=True):
        assert angle == pytest.approx(-0.03 / DEPTH[pair])  # foot 3 cm to the right of its hip
    assert cmd.hip_tau_nm == (0.0,) * 4 and cmd.vertical_force_n == (0.0,) * 4
    turned = command(lateral(yaw=0.05), AIR)
    front, rear = turned.hip_q_rad[LEG_PAIR.index(0)], turned.hip_q_rad[LEG_PAIR.index(1)]
    assert front < 0.0 < rear  # the front hips are left of the line, the rear ones right
    rolled = command(lateral(roll=0.1), AIR)
    assert rolled.hip_q_rad == pytest.approx((-0.1,) * 4)  # legs kept vertical
    assert command(lateral(y=1.0), AIR).hip_q_rad == (-0.2,) * 4  # clipped


def test_zero_gains_hold_the_hips_at_zero():
    zero = LateralGains(*([0.0] * 9))
    cmd = command(lateral(0.1, 0.1, 0.1, 0.1, 0.1, 0.1), BOTH, zero)
    assert cmd.hip_tau_nm == (0.0,) * 4 and cmd.vertical_force_n == (0.0,) * 4
    assert command(lateral(0.1, 0.1, 0.1, 0.1, 0.0, 0.0), AIR, zero).hip_q_rad == (0.0,) * 4


def test_forces_are_bounded():
    forces = ground_force_y(command(lateral(y=10.0, vy=10.0)))
    assert sum(forces) == pytest.approx(-60.0)
    assert max(abs(f) for f in command(lateral(roll=10.0)).vertical_force_n) <= 30.0


@pytest.mark.parametrize("depth, hip_x, width, match", [
    ((math.nan, 0.3), HIP_X, HALF_WIDTH, "not finite"),
    ((0.0, 0.3), HIP_X, HALF_WIDTH, "below their hips"),
    (DEPTH, (-0.18, 0.18), HALF_WIDTH, "must exceed"),
    (DEPTH, HIP_X, 0.0, "foot_half_width_m"),
])
def test_impossible_geometry_is_refused(depth, hip_x, width, match):
    with pytest.raises(LateralControlError, match=match):
        out_of_plane_command(lateral(), BOTH, depth, hip_x, width, GAINS)
