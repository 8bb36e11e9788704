"""The paper's baseline: one 0.6 m jump in MuJoCo (full 3D A1), tracked by joint PD + feed-forward.

The robot stands on flat ground; the committed start gait (standing -> take-off -> flight ->
touchdown) and then the stop gait (touchdown -> standing) are played sample by sample at 1 kHz:
each motor gets ``tau_ff + kp (q_d - q) + kd (dq_d - dq)`` with the stance-holding gains of
``config/robot.yaml`` (hips held at 0 with the same law). No MPC, no foot placement control.
After the flight the front feet must touch down within 5 cm of the target foothold 0.6 m ahead
and the rear feet within 5 cm of theirs (``d`` behind it); no part of the robot but its feet may
touch the ground at any step; at the end all four feet stand on the ground.
"""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.joint_order import LEGS_SDK
from a1_sim_bridge.contact_queries import (
    body_geoms_touching_terrain,
    feet_in_contact,
    foot_positions_m,
)
from a1_sim_bridge.mujoco_model import build_sim_model, reset_standing, set_motor_torques_sdk
from joint_pd_bridge.control_laws import pairs_to_sdk
from jump_planner.gait_file import load_gait

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
DISTANCE_M = 0.6
LANDING_TOLERANCE_M = 0.05
FRONT = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("F")]
REAR = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("R")]


def standing_sim():
    course = course_from_mapping({"distances_m": [DISTANCE_M], "flat_ground": True}, "test")
    sim = build_sim_model(course)
    data = mujoco.MjData(sim.model)
    reset_standing(sim, data)
    return sim, data


def play(start, stop):
    """Play ``start`` then ``stop`` with PD + feed-forward, 1 kHz; log contacts and touchdowns."""
    sim, data = standing_sim()
    kp, kd = sim.robot.standing_gains_sdk()
    samples = [(start, i) for i in range(start.num_samples - 1)]
    samples += [(stop, i) for i in range(stop.num_samples)]
    airborne = False
    touchdown = {"front": None, "rear": None}
    body_contacts = []  # (step, geom names) of every step where a non-foot geom touched terrain
    for n, (gait, i) in enumerate(samples):
        q = data.qpos[sim.qpos_adr_sdk]
        dq = data.qvel[sim.dof_adr_sdk]
        tau = (pairs_to_sdk(gait.tau[i]) + kp * (pairs_to_sdk(gait.q[i, 3:]) - q)
               + kd * (pairs_to_sdk(gait.dq[i, 3:]) - dq))
        set_motor_torques_sdk(sim, data, tau)
        mujoco.mj_step(sim.model, data)
        touching = body_geoms_touching_terrain(sim, data)
        if touching:
            body_contacts.append((n, touching))
        contact = feet_in_contact(sim, data)
        airborne = airborne or not contact.any()
        for pair, legs in (("front", FRONT), ("rear", REAR)):
            if airborne and touchdown[pair] is None and contact[legs].any():
                touchdown[pair] = foot_positions_m(sim, data)[legs]
    return sim, data, airborne, touchdown, body_contacts


@pytest.fixture(scope="module")
def jump():
    return play(load_gait(GAITS_DIR / "start_D0.60.npz"), load_gait(GAITS_DIR / "stop_D0.60.npz"))


def test_the_robot_flies(jump):
    _, _, airborne, _, _ = jump
    assert airborne, "all four feet never left the ground"


@pytest.mark.parametrize("pair", ["front", "rear"])
def test_each_pair_lands_within_5_cm_of_its_target(jump, pair):
    sim, _, _, touchdown, _ = jump
    landing = sim.stones[1]
    assert landing.front_foothold_x_m - sim.stones[0].front_foothold_x_m == pytest.approx(
        DISTANCE_M)
    target_x = landing.front_foothold_x_m if pair == "front" else landing.rear_foothold_x_m
    assert landing.front_foothold_x_m - landing.rear_foothold_x_m == pytest.approx(
        sim.robot.foot_span_m)  # the rear target is d behind the front one
    assert touchdown[pair] is not None, f"the {pair} feet never touched down after the flight"
    np.testing.assert_array_less(np.abs(touchdown[pair][:, 0] - target_x), LANDING_TOLERANCE_M)


def test_the_trunk_touches_nothing_during_the_jump(jump):
    _, _, _, _, body_contacts = jump
    assert body_contacts == [], f"body geoms touched the ground: {body_contacts[:5]}"


def test_it_ends_standing_on_all_four_feet(jump):
    sim, data, _, _, _ = jump
    assert feet_in_contact(sim, data).all()
    assert data.qpos[sim.root_qpos_adr + 2] > 0.15  # the trunk is up, not lying on the ground
    feet_x = foot_positions_m(sim, data)[:, 0]
    landing = sim.stones[1]
    np.testing.assert_array_less(np.abs(feet_x[FRONT] - landing.front_foothold_x_m),
                                 LANDING_TOLERANCE_M)
    np.testing.assert_array_less(np.abs(feet_x[REAR] - landing.rear_foothold_x_m),
                                 LANDING_TOLERANCE_M)


def test_the_body_contact_query_sees_a_collapsing_robot():
    # The check above can fail: with no motor torque the robot folds onto the ground.
    sim, data = standing_sim()
    touched = set()
    for _ in range(1500):
        set_motor_torques_sdk(sim, data, np.zeros(12))
        mujoco.mj_step(sim.model, data)
        touched.update(body_geoms_touching_terrain(sim, data))
    assert touched
