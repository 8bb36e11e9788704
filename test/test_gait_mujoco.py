"""The paper's baseline: one 0.6 m jump in MuJoCo (full 3D A1), tracked by joint PD + feed-forward.

The robot stands on flat ground; the committed start gait (standing -> take-off -> flight ->
touchdown) and then the stop gait (touchdown -> standing) are played sample by sample at 1 kHz:
each motor gets ``tau_ff + kp (q_d - q) + kd (dq_d - dq)`` with the stance-holding gains of
``config/robot.yaml`` (hips held at 0 with the same law), as a LowCmd through the simulated
motors' law. No MPC, no foot placement control.
After the flight the front feet must touch down within 5 cm of the target foothold 0.6 m ahead
and the rear feet within 5 cm of theirs (``d`` behind it); no part of the robot but its feet (and
its calves' tips, in the feet's footprint: the run judge's rule) may touch the ground at any
step; at the end all four feet stand on the ground.
"""

from pathlib import Path

import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.joint_order import LEGS_SDK
from a1_robot.lowlevel import MODE_OFF, LowCmd
from a1_sim_bridge.contact_queries import (
    body_geoms_touching_terrain,
    feet_in_contact,
    foot_positions_m,
)
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.run_judge import CALF_TIP_RADIUS_M
from a1_sim_bridge.sim_core import SimCore
from joint_pd_bridge.control_laws import pair_lowcmd
from jump_planner.gait_file import load_gait

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
DISTANCE_M = 0.6
LANDING_TOLERANCE_M = 0.05
FRONT = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("F")]
REAR = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("R")]
TORQUE_LIMIT_NM = 33.5
"""The A1's motor limit (the gaits' torques stay within it)."""
FLIGHT_STEPS = 5
"""The flight starts after this many steps (ms) with no foot in contact: the rear feet bounce
off the ground for a step at the end of the push-off, then push once more."""


def standing_core() -> SimCore:
    course = course_from_mapping({"distances_m": [DISTANCE_M], "flat_ground": True}, "test")
    return SimCore(build_sim_model(course))


def body_contacts_beyond_calf_tips(sim, data) -> tuple[str, ...]:
    """The non-foot geoms touching terrain, but a calf touching within its foot's footprint.

    The run judge's rule (``run_judge.CALF_TIP_RADIUS_M``): a landing foot sinks into the soft
    contact and its calf box's end, which runs down to the foot centre, touches the stone.
    """
    names = []
    foot_of_calf = {int(sim.model.geom_bodyid[foot]): foot for foot in sim.foot_geom_ids_sdk_legs}
    for contact in data.contact[: data.ncon]:
        for geom in (int(contact.geom[0]), int(contact.geom[1])):
            if geom not in sim.body_geom_ids:
                continue
            foot = foot_of_calf.get(int(sim.model.geom_bodyid[geom]))
            if foot is None or np.linalg.norm(
                    contact.pos - data.geom_xpos[foot]) > CALF_TIP_RADIUS_M:
                names.append(sim.model.geom(geom).name)
    return tuple(sorted(names))


def play(start, stop):
    """Play ``start`` then ``stop`` with PD + feed-forward, 1 kHz; log contacts and touchdowns.

    Each sample is a LowCmd through the motors' own law (``SimCore``), as the robot gets it.
    """
    core = standing_core()
    sim, data = core.sim, core.data
    (hip_kp, *leg_kp), (hip_kd, *leg_kd) = (sim.robot.standing_kp_nm_per_rad,
                                            sim.robot.standing_kd_nm_s_per_rad)
    kp, kd = leg_kp * 2, leg_kd * 2  # per pair: the thighs', the calves'
    samples = [(start, i) for i in range(start.num_samples - 1)]
    samples += [(stop, i) for i in range(stop.num_samples)]
    airborne = False
    steps_in_the_air = 0
    touchdown = {"front": None, "rear": None}
    body_contacts = []  # (step, geom names) of every step where a non-foot geom touched terrain
    for n, (gait, i) in enumerate(samples):
        core.step(pair_lowcmd(gait.q[i, 3:].tolist(), gait.dq[i, 3:].tolist(), kp, kd,
                              gait.tau[i].tolist(), hip_kp, hip_kd, TORQUE_LIMIT_NM))
        touching = body_contacts_beyond_calf_tips(sim, data)
        if touching:
            body_contacts.append((n, touching))
        contact = feet_in_contact(sim, data)
        steps_in_the_air = 0 if contact.any() else steps_in_the_air + 1
        airborne = airborne or steps_in_the_air >= FLIGHT_STEPS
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
    core = standing_core()
    off = LowCmd()
    off.mode[:] = MODE_OFF
    touched = set()
    for _ in range(1500):
        core.step(off)
        touched.update(body_geoms_touching_terrain(core.sim, core.data))
    assert touched
