"""The MuJoCo A1 on a course: robot facts equal the URDF/Pinocchio's, terrain equals the course."""

import dataclasses

import mujoco
import numpy as np
import pytest

from a1_robot.course import load_course, resolve_course_path, shipped_course_paths
from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES, JointOrderMap
from a1_robot.lowlevel import LowCmd
from a1_robot.robot_config import load_robot_config
from a1_robot.robot_description import (
    NOMINAL_VARIANT,
    URDF_VARIANT,
    total_mass_kg,
    trunk_body_inertial,
)
from a1_robot.static_stance import static_stance
from a1_robot.urdf import foot_collision_radius_m, urdf_joint_limits
from a1_sim_bridge.contact_queries import (
    body_geoms_touching_terrain,
    feet_in_contact,
    feet_on_stone,
    foot_contact_forces_n,
    foot_positions_m,
    terrain_touches,
)
from a1_sim_bridge.mujoco_model import (
    FLOOR_DEPTH_M,
    IMU_ACCELEROMETER_SENSOR,
    IMU_GYRO_SENSOR,
    IMU_QUAT_SENSOR,
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    STONE_RGBA,
    build_sim_model,
    joint_positions_sdk,
)
from a1_sim_bridge.sim_core import SimCore
from a1_sim_bridge.stance_hold import hold_stance
from a1_sim_bridge.standing import (
    CONTACT_SETTLE_S,
    standing_joint_angles_sdk,
    standing_lowcmd,
)

GRAVITY_M_S2 = 9.81
ISSUE_MAX_DRIFT_M = 0.01
"""The issue's stance-hold criterion: trunk height within 1 cm for 2 s (not imported)."""


def course(name):
    return load_course(resolve_course_path(name))


@pytest.fixture(scope="module")
def case1_sim():
    return build_sim_model(course("case1"))


def full_inertia(model, body):
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[body]) @ rot.T


@pytest.mark.parametrize("path", shipped_course_paths(), ids=lambda p: p.stem)
def test_every_shipped_course_compiles_with_its_stones(path):
    crs = load_course(path)
    sim = build_sim_model(crs)
    model = sim.model
    assert model.opt.timestep == 0.001
    assert model.nmesh == 0 and not np.any(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    assert len(sim.stones) == crs.num_jumps + 1
    floor_z = model.geom_pos[sim.floor_geom_id][2]
    if crs.flat_ground:
        assert sim.stone_geom_ids.size == 0
        assert floor_z == sim.stones[0].top_z_m
    else:
        assert floor_z == pytest.approx(min(s.top_z_m for s in sim.stones) - FLOOR_DEPTH_M)
        assert sim.stone_geom_ids.shape == (len(sim.stones),)
        for stone, geom in zip(sim.stones, sim.stone_geom_ids, strict=True):
            pos, half = model.geom_pos[geom], model.geom_size[geom]
            assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX
            assert pos[0] == pytest.approx(stone.center_x_m) and pos[1] == 0.0
            assert pos[2] + half[2] == pytest.approx(stone.top_z_m)  # top where the course says
            assert pos[2] - half[2] == pytest.approx(floor_z)  # a column down to the deep floor
            assert 2 * half[0] == pytest.approx(stone.length_m)
            assert 2 * half[1] == pytest.approx(stone.width_m)
            np.testing.assert_allclose(model.geom_rgba[geom], STONE_RGBA, rtol=1e-6)
        for a, b in zip(sim.stones[:-1], sim.stones[1:], strict=True):
            assert b.x_min_m > a.x_max_m  # a real gap between consecutive stones
    if crs.front_box_height_m > 0:
        box = sim.front_box_geom_id
        assert box >= 0
        pos, half = model.geom_pos[box], model.geom_size[box]
        assert pos[0] == pytest.approx(sim.stones[0].front_foothold_x_m)
        assert pos[2] - half[2] == pytest.approx(sim.stones[0].top_z_m)
        assert pos[2] + half[2] == pytest.approx(sim.stones[0].top_z_m + crs.front_box_height_m)
        # the box ends before the rear feet land after the jump
        assert pos[0] + half[0] < sim.stones[1].rear_foothold_x_m
    else:
        assert sim.front_box_geom_id == -1


def test_total_mass_and_trunk_inertial_equal_pinocchios(case1_sim):
    model = case1_sim.model
    assert model.body_mass.sum() == pytest.approx(12.0, abs=1e-12)
    assert model.body_mass.sum() == pytest.approx(total_mass_kg(NOMINAL_VARIANT), abs=1e-12)
    trunk = trunk_body_inertial(NOMINAL_VARIANT)
    body = case1_sim.trunk_body_id
    assert model.body_mass[body] == pytest.approx(trunk.mass_kg, abs=1e-12)
    np.testing.assert_allclose(model.body_ipos[body], trunk.com_m, atol=1e-12)
    np.testing.assert_allclose(full_inertia(model, body), trunk.inertia_kg_m2, atol=1e-9)
    np.testing.assert_allclose(sorted(model.body_inertia[body]), (0.017, 0.056, 0.065), atol=1e-9)

    heavy = build_sim_model(course("case1"), variant=URDF_VARIANT).model
    assert heavy.body_mass.sum() == pytest.approx(total_mass_kg(URDF_VARIANT), abs=1e-12)
    assert heavy.body_mass.sum() == pytest.approx(13.741, abs=1e-9)
    urdf_trunk = trunk_body_inertial(URDF_VARIANT)
    np.testing.assert_allclose(full_inertia(heavy, body), urdf_trunk.inertia_kg_m2, atol=1e-9)


def test_payload_adds_its_mass_on_top_of_the_trunk():
    sim = build_sim_model(course("case3"))
    model = sim.model
    assert model.body_mass.sum() == pytest.approx(14.0, abs=1e-12)
    geom = sim.payload_geom_id
    assert geom >= 0 and model.geom_bodyid[geom] == sim.trunk_body_id  # rigidly on the trunk
    trunk_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "trunk")
    trunk_top = model.geom_pos[trunk_geom][2] + model.geom_size[trunk_geom][2]
    assert model.geom_pos[geom][2] - model.geom_size[geom][2] == pytest.approx(trunk_top)
    assert geom in sim.body_geom_ids
    assert build_sim_model(course("case1")).payload_geom_id == -1


def test_motors_and_joint_ranges_are_the_urdfs(case1_sim):
    model = case1_sim.model
    limits = urdf_joint_limits()
    assert model.nu == 12 and case1_sim.joint_names_sdk == SDK_JOINT_NAMES
    for k, name in enumerate(SDK_JOINT_NAMES):
        act = case1_sim.actuator_id_sdk[k]
        joint = model.actuator_trnid[act, 0]
        assert model.joint(joint).name == name
        assert model.actuator_trntype[act] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.actuator_gear[act, 0] == 1.0
        assert model.actuator_ctrllimited[act] and model.actuator_forcelimited[act]
        effort = limits[name].effort_nm
        assert effort == 33.5 and case1_sim.torque_limit_nm_sdk[k] == effort
        np.testing.assert_array_equal(model.actuator_ctrlrange[act], [-effort, effort])
        np.testing.assert_array_equal(model.actuator_forcerange[act], [-effort, effort])
        assert model.jnt_limited[joint]
        np.testing.assert_array_equal(
            model.jnt_range[joint], [limits[name].lower_rad, limits[name].upper_rad]
        )
        assert model.dof_damping[model.jnt_dofadr[joint]] == 0.0


def test_joint_order_maps_round_trip_and_motors_drive_the_right_joints(case1_sim):
    model = case1_sim.model
    data = mujoco.MjData(model)
    order = case1_sim.joint_order
    assert isinstance(order, JointOrderMap)
    assert sorted(case1_sim.joint_names_mujoco) == sorted(SDK_JOINT_NAMES)
    x = np.random.default_rng(0).normal(size=12)
    np.testing.assert_array_equal(order.to_sdk(order.from_sdk(x)), x)
    np.testing.assert_array_equal(order.from_sdk(order.to_sdk(x)), x)
    hinge_qpos = np.array(
        [model.jnt_qposadr[model.joint(n).id] for n in case1_sim.joint_names_mujoco]
    )
    data.qpos[hinge_qpos] = x  # x in MuJoCo order
    np.testing.assert_array_equal(joint_positions_sdk(case1_sim, data), order.to_sdk(x))
    # through the motors' one path (SimCore's law): a torque on SDK motor k drives joint k
    core = SimCore(build_sim_model(course("case1")))
    for k in range(12):
        cmd = LowCmd()  # servo, both PD terms off, zero gains
        cmd.tau[k] = 1.5
        core.step(cmd)
        expected = np.zeros(12)
        expected[k] = 1.5
        np.testing.assert_allclose(core.data.qfrc_actuator[core.sim.dof_adr_sdk], expected,
                                   atol=1e-12)


def test_collisions_robot_with_terrain_only(case1_sim):
    model = case1_sim.model
    robot = set(case1_sim.robot_geom_ids.tolist())
    terrain = set(case1_sim.terrain_geom_ids.tolist())
    assert robot.isdisjoint(terrain) and len(robot) + len(terrain) == model.ngeom
    names = {model.geom(g).name for g in robot}
    assert {"trunk", "FR_thigh", "RL_calf", "FL_foot"} <= names

    def collide(a, b):
        return bool(
            model.geom_contype[a] & model.geom_conaffinity[b]
            or model.geom_contype[b] & model.geom_conaffinity[a]
        )

    for a in robot:
        assert all(not collide(a, b) for b in robot if b != a)
        assert all(collide(a, b) for b in terrain)
    assert all(not collide(a, b) for a in terrain for b in terrain if b != a)
    assert model.geom_contype[next(iter(robot))] == ROBOT_CONTYPE
    assert model.geom_conaffinity[next(iter(robot))] == ROBOT_CONAFFINITY
    foot_radius = model.geom_size[case1_sim.foot_geom_ids_sdk_legs, 0]
    np.testing.assert_array_equal(foot_radius, foot_collision_radius_m())


def test_friction_default_and_override(case1_sim):
    default = load_robot_config().foot_stone_friction
    np.testing.assert_array_equal(case1_sim.model.geom_friction[:, 0], default)
    slippery = build_sim_model(course("case1"), friction=0.4)
    np.testing.assert_array_equal(slippery.model.geom_friction[:, 0], 0.4)
    with pytest.raises(ValueError, match="friction"):
        build_sim_model(course("case1"), friction=0.0)


def test_every_robot_and_terrain_contact_has_the_configured_stiffness():
    robot = load_robot_config()
    sim = build_sim_model(course("case3"))  # with its payload's geom
    contacting = np.concatenate((sim.robot_geom_ids, sim.terrain_geom_ids))
    model = sim.model
    collidable = np.flatnonzero((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    assert sorted(collidable.tolist()) == sorted(contacting.tolist())
    np.testing.assert_array_equal(model.geom_solref[contacting],
                                  [[robot.foot_stone_contact_time_constant_s, 1.0]]
                                  * len(contacting))
    too_stiff = dataclasses.replace(robot, foot_stone_contact_time_constant_s=0.0015)
    with pytest.raises(ValueError, match="below 2 timesteps"):
        build_sim_model(course("case1"), too_stiff)


@pytest.mark.parametrize(
    ("name", "stone_index"), [("case1", 0), ("case2", 6), ("experiment_box", 0)]
)
def test_a_reset_puts_the_feet_on_the_footholds_at_rest(name, stone_index):
    core = SimCore(build_sim_model(course(name)), start_stone=stone_index)
    sim, data = core.sim, core.data
    stone = sim.stones[stone_index]
    feet = foot_positions_m(sim, data)
    np.testing.assert_allclose(
        feet[:, 0],
        [stone.front_foothold_x_m] * 2 + [stone.rear_foothold_x_m] * 2,
        atol=5e-3,  # sphere feet roll a little while the PD settles
    )
    box = sim.course.front_box_height_m if stone_index == 0 else 0.0
    support = stone.top_z_m + np.array([box, box, 0.0, 0.0])
    np.testing.assert_allclose(feet[:, 2], support + foot_collision_radius_m(), atol=3e-3)
    assert np.all(feet_on_stone(sim, data, stone_index))
    assert not body_geoms_touching_terrain(sim, data)
    assert data.time == 0.0 and not np.any(data.qvel)
    trunk, _ = standing_joint_angles_sdk(sim, stone_index)
    assert CONTACT_SETTLE_S <= 0.2
    # only the brief contact settle: the feet sink into the soft contacts by a few mm
    assert trunk[2] - 0.003 < data.qpos[2] < trunk[2]
    core.step(standing_lowcmd(sim, stone_index))  # the settled stance needs no correction
    assert np.abs(data.qvel).max() < 0.05


def test_a_reset_refuses_a_long_settle():
    core = SimCore(build_sim_model(course("case1")))
    with pytest.raises(ValueError, match="settle_s"):
        core.reset(settle_s=1.5)
    core.reset(settle_s=0.0)  # placed exactly, not settled at all
    trunk, angles = standing_joint_angles_sdk(core.sim)
    np.testing.assert_allclose(core.data.qpos[:3], trunk, atol=1e-12)
    np.testing.assert_allclose(joint_positions_sdk(core.sim, core.data), angles, atol=1e-12)


def test_the_feedforward_is_the_nominal_robots_only():
    case1 = build_sim_model(course("case1"))
    nominal = standing_lowcmd(case1)
    _, angles = standing_joint_angles_sdk(case1)
    np.testing.assert_array_equal(nominal.q[:NUM_MOTORS], angles)
    expected = static_stance(angles, NOMINAL_VARIANT).joint_torques_nm_sdk
    np.testing.assert_array_equal(nominal.tau[:NUM_MOTORS], expected)
    # neither the course's payload nor a heavier simulated robot is known to the controller
    case3 = build_sim_model(course("case3"))
    np.testing.assert_array_equal(standing_lowcmd(case3).tau, nominal.tau)
    heavy = build_sim_model(course("case1"), variant=URDF_VARIANT)
    np.testing.assert_array_equal(standing_lowcmd(heavy).tau, nominal.tau)
    np.testing.assert_array_equal(standing_lowcmd(case1, gravity_feedforward=False).tau, 0.0)


@pytest.mark.parametrize("path", shipped_course_paths(), ids=lambda p: p.stem)
def test_the_standing_controller_holds_the_stance_for_two_seconds(path):
    core = SimCore(build_sim_model(load_course(path)))
    sim, data = core.sim, core.data
    designed, _ = standing_joint_angles_sdk(sim)
    result = hold_stance(core, 2.0)
    assert result.duration_s == pytest.approx(2.0)
    assert result.trunk_height_designed_m == designed[2]  # drift measured from the design
    assert abs(result.trunk_height_start_m - designed[2]) <= result.max_trunk_height_drift_m
    assert abs(data.qpos[2] - designed[2]) <= result.max_trunk_height_drift_m
    assert result.max_trunk_height_drift_m < ISSUE_MAX_DRIFT_M
    assert np.all(result.feet_always_on_stone) and not result.body_geoms_touched
    assert result.held
    assert result.max_abs_torque_nm < 33.5
    weight = sim.model.body_mass.sum() * GRAVITY_M_S2
    assert foot_contact_forces_n(sim, data).sum() == pytest.approx(weight, rel=0.02)
    assert np.all(feet_in_contact(sim, data))


def test_the_feedforward_removes_most_of_the_pd_sag():
    drifts = {}
    for feedforward in (True, False):
        core = SimCore(build_sim_model(course("case1")))
        drifts[feedforward] = hold_stance(
            core, 2.0, gravity_feedforward=feedforward
        ).max_trunk_height_drift_m
    assert drifts[True] < 0.25 * drifts[False]


def test_without_torque_the_robot_collapses_and_the_hold_says_so():
    kp_tiny = dataclasses.replace(load_robot_config(), standing_kp_nm_per_rad=(1e-3,) * 3)
    limp = SimCore(build_sim_model(course("case1"), robot=kp_tiny))
    designed, _ = standing_joint_angles_sdk(limp.sim)
    result = hold_stance(limp, 1.0, gravity_feedforward=False)
    assert not result.held
    assert result.trunk_height_end_m < designed[2] - ISSUE_MAX_DRIFT_M


def test_imu_sensors_at_rest():
    core = SimCore(build_sim_model(course("case1")))
    case1_sim, data = core.sim, core.data
    hold_stance(core, 1.0)  # the small rocking after the contact settle dies out
    mujoco.mj_forward(case1_sim.model, data)  # sensors of the current state
    assert case1_sim.model.site_bodyid[case1_sim.imu_site_id] == case1_sim.trunk_body_id
    quat = data.sensor(IMU_QUAT_SENSOR).data
    assert abs(quat[0]) == pytest.approx(1.0, abs=1e-3)  # standing level
    np.testing.assert_allclose(quat, data.qpos[3:7], atol=1e-12)  # the site is trunk-aligned
    np.testing.assert_allclose(data.sensor(IMU_GYRO_SENSOR).data, 0.0, atol=0.01)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    gravity_in_site = rot.reshape(3, 3).T @ [0.0, 0.0, GRAVITY_M_S2]
    # at rest an accelerometer reads the reaction to gravity, expressed in its own frame
    np.testing.assert_allclose(
        data.sensor(IMU_ACCELEROMETER_SENSOR).data, gravity_in_site, atol=0.03
    )


def test_terrain_touches_names_the_feet_and_the_body_contacts_of_a_fallen_robot():
    """One pass over the contacts answers what feet_in_contact and body_geoms_touching_terrain
    answer, here with the robot dropped limp onto its body."""
    sim = build_sim_model(load_course(resolve_course_path("case1")))
    data = mujoco.MjData(sim.model)
    mujoco.mj_forward(sim.model, data)
    seen_body = seen_foot = False
    for _ in range(1500):  # motors off: the robot folds onto the stone
        mujoco.mj_step(sim.model, data)
        feet, body = terrain_touches(sim, data)
        assert feet == feet_in_contact(sim, data).tolist()
        names = sorted({sim.model.geom(int(g)).name for g in
                        np.asarray(data.contact.geom)[body].ravel()
                        if int(g) in set(np.asarray(sim.body_geom_ids).tolist())})
        assert names == sorted(body_geoms_touching_terrain(sim, data))
        seen_body |= bool(body)
        seen_foot |= any(feet)
    assert seen_body and seen_foot
