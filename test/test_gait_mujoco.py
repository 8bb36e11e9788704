"""The paper's baseline: one 0.6 m jump in MuJoCo (full 3D A1), tracked by joint PD + feed-forward.

The robot stands on flat ground; the committed start gait (standing -> take-off -> flight ->
touchdown) and then the stop gait (touchdown -> standing) are played sample by sample at 1 kHz:
each motor gets ``tau_ff + kp (q_d - q) + kd (dq_d - dq)`` with the stance-holding gains of
``config/robot.yaml`` (hips held at 0 with the same law). No MPC, no foot placement control.
The front feet must touch down within 5 cm of the target foothold 0.6 m ahead.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.joint_order import LEGS_SDK
from a1_sim_bridge.contact_queries import feet_in_contact, foot_positions_m
from a1_sim_bridge.mujoco_model import build_sim_model, reset_standing, set_motor_torques_sdk
from jump_planner.gait_file import load_gait

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
DISTANCE_M = 0.6
LANDING_TOLERANCE_M = 0.05


def planar_to_sdk(per_pair: np.ndarray) -> np.ndarray:
    """(4,) [front thigh, front calf, rear thigh, rear calf] -> (12,) SDK order, hips 0."""
    out = np.zeros(12)
    for i, leg in enumerate(LEGS_SDK):
        j = 0 if leg.startswith("F") else 2
        out[3 * i + 1 : 3 * i + 3] = per_pair[j : j + 2]
    return out


@pytest.fixture(scope="module")
def jump():
    course = course_from_mapping({"distances_m": [DISTANCE_M], "flat_ground": True}, "test")
    sim = build_sim_model(course)
    data = mujoco.MjData(sim.model)
    reset_standing(sim, data)
    kp, kd = sim.robot.standing_gains_sdk()
    start = load_gait(GAITS_DIR / "start_D0.60.npz")
    stop = load_gait(GAITS_DIR / "stop_D0.60.npz")
    flight_start = next(p["first_sample"] for p in start.meta["phases"] if p["name"] == "flight")
    first_touchdown = None
    feet_log = []
    samples = [(start, i) for i in range(start.num_samples - 1)]
    samples += [(stop, i) for i in range(stop.num_samples)]
    for n, (gait, i) in enumerate(samples):
        q = data.qpos[sim.qpos_adr_sdk]
        dq = data.qvel[sim.dof_adr_sdk]
        tau = (planar_to_sdk(gait.tau[i]) + kp * (planar_to_sdk(gait.q[i, 3:]) - q)
               + kd * (planar_to_sdk(gait.dq[i, 3:]) - dq))
        set_motor_torques_sdk(sim, data, tau)
        mujoco.mj_step(sim.model, data)
        contact = feet_in_contact(sim, data)
        feet_log.append(foot_positions_m(sim, data))
        front = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("F")]
        if first_touchdown is None and n > flight_start + 20 and contact[front].any():
            first_touchdown = foot_positions_m(sim, data)[front]
    return sim, first_touchdown, np.array(feet_log), data


def test_front_feet_land_within_5_cm_of_the_target(jump):
    sim, touchdown, _, _ = jump
    assert touchdown is not None, "the front feet never touched down again"
    target_x = sim.stones[1].front_foothold_x_m
    assert sim.stones[1].front_foothold_x_m - sim.stones[0].front_foothold_x_m == pytest.approx(
        DISTANCE_M)
    np.testing.assert_array_less(np.abs(touchdown[:, 0] - target_x), LANDING_TOLERANCE_M)


def test_the_trunk_touches_nothing_during_the_jump(jump):
    sim, _, feet, data = jump
    assert data.qpos[sim.root_qpos_adr + 2] > 0.15  # the trunk is up, not lying on the ground
    assert np.all(feet[:, :, 2] > 0.0)
