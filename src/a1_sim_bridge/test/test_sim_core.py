"""The simulated robot behind the wire: motor semantics, IMU, feet, tick, lockstep."""

import dataclasses

import mujoco
import numpy as np
import pytest

from a1_robot.course import load_course, resolve_course_path
from a1_robot.joint_order import SDK_JOINT_NAMES
from a1_robot.lowlevel import MODE_OFF, POS_STOP_F, VEL_STOP_F, CommandValueError, LowCmd
from a1_robot.orientation import rpy_from_quaternion
from a1_robot.robot_config import load_robot_config
from a1_robot.stance_command import stance_lowcmd
from a1_sim_bridge.contact_queries import feet_on_stone
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import (
    FLAT_GROUND_SLAB_M,
    FOOT_FORCE_COUNTS_PER_NEWTON,
    MUJOCO_WARNING_NAMES,
    SIM_TEMPERATURE_C,
    GroundTruth,
    SimCore,
    SimulationFaultError,
    motor_targets,
    rotation_matrix,
    true_course,
)

GRAVITY_M_S2 = 9.81
TORQUE_LIMIT_NM = 33.5


@pytest.fixture
def core():
    return SimCore(build_sim_model(load_course(resolve_course_path("case1"))))


def stance_command() -> LowCmd:
    """The standing controller as a LowCmd: joint PD plus the nominal gravity feed-forward."""
    return stance_lowcmd(load_robot_config())


def off_command() -> LowCmd:
    cmd = stance_command()
    cmd.mode[:] = MODE_OFF
    return cmd


def trunk_z(core) -> float:
    return float(core.ground_truth().position_m[2])


def test_joint_pd_stance_holds_the_robot_on_the_first_stone(core):
    cmd = stance_command()
    z0 = trunk_z(core)
    heights, max_torque = [], 0.0
    for _ in range(2000):
        state = core.step(cmd)
        heights.append(trunk_z(core))
        max_torque = max(max_torque, float(np.abs(state.tau_est).max()))
    assert core.sim_time_s == pytest.approx(2.0)
    assert np.max(np.abs(np.array(heights) - z0)) < 0.01
    assert feet_on_stone(core.sim, core.data, 0).all()
    assert 0.0 < max_torque < TORQUE_LIMIT_NM


def test_mode_off_applies_no_torque_and_the_robot_collapses(core):
    z0 = trunk_z(core)
    for _ in range(1000):
        state = core.step(off_command())
        assert not state.tau_est.any()
    assert trunk_z(core) < z0 - 0.15


def test_the_sdk_default_command_applies_no_torque(core):
    # servo mode with q = PosStopF, dq = VelStopF and zero gains: both PD terms are disabled
    state = core.step(LowCmd())
    np.testing.assert_array_equal(state.tau_est, np.zeros(20))


def test_the_motor_law_is_tau_plus_pd_at_the_step_start_clamped(core):
    rng = np.random.default_rng(0)
    for _ in range(20):
        cmd = stance_command()
        cmd.q[:12] += rng.uniform(-0.2, 0.2, 12)
        cmd.dq[:12] = rng.uniform(-1, 1, 12)
        cmd.tau[:12] = rng.uniform(-20, 20, 12)
        cmd.kp[:12] = rng.uniform(0, 150, 12)
        cmd.kd[:12] = rng.uniform(0, 5, 12)
        q0 = core.data.qpos[core.sim.qpos_adr_sdk].copy()
        dq0 = core.data.qvel[core.sim.dof_adr_sdk].copy()
        state = core.step(cmd)
        law = cmd.tau[:12] + cmd.kp[:12] * (cmd.q[:12] - q0) + cmd.kd[:12] * (cmd.dq[:12] - dq0)
        np.testing.assert_allclose(
            state.tau_est[:12], np.clip(law, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM), atol=1e-9
        )


@pytest.mark.parametrize("tau", [5.0, -7.25, 50.0, -1000.0])
def test_feed_forward_torque_is_applied_and_clamped_to_the_motor_limit(core, tau):
    cmd = LowCmd()
    cmd.tau[4] = tau
    state = core.step(cmd)
    assert state.tau_est[4] == pytest.approx(np.clip(tau, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM))
    assert not np.delete(state.tau_est, 4).any()


def test_the_torque_limit_is_the_sim_models_one_source():
    sim = build_sim_model(load_course(resolve_course_path("case1")))
    limit = np.full(12, 20.0)
    limit.setflags(write=False)
    core = SimCore(dataclasses.replace(sim, torque_limit_nm_sdk=limit))
    np.testing.assert_array_equal(core.model.actuator_forcerange[core.sim.actuator_id_sdk],
                                  np.column_stack((-limit, limit)))
    cmd = LowCmd()
    cmd.tau[:12] = np.linspace(-50.0, 50.0, 12)
    state = core.step(cmd)
    np.testing.assert_allclose(state.tau_est[:12], np.clip(cmd.tau[:12], -20.0, 20.0))


def test_pos_stop_and_vel_stop_disable_their_terms(core):
    cmd = LowCmd()  # q = PosStopF, dq = VelStopF
    cmd.kp[:12] = 100.0
    cmd.kd[:12] = 5.0
    cmd.tau[:12] = 1.0
    assert core.step(cmd).tau_est[:12] == pytest.approx(np.ones(12))
    q, dq = np.full(12, 0.5), np.full(12, 2.0)

    def law(cmd):
        return motor_targets(cmd, q, dq, np.full(12, TORQUE_LIMIT_NM)).law_nm

    np.testing.assert_array_equal(law(cmd), np.ones(12))
    cmd.dq[:12] = 0.0  # velocity term on, position term still off
    np.testing.assert_array_equal(law(cmd), 1.0 + 5.0 * (0.0 - dq))
    cmd.q[:12] = -POS_STOP_F  # any target at least PosStopF away disables it
    cmd.dq[:12] = -VEL_STOP_F
    np.testing.assert_array_equal(law(cmd), np.ones(12))
    cmd.q[:12] = POS_STOP_F * 0.999  # just inside: the position term is on, however large
    np.testing.assert_allclose(law(cmd), 1.0 + 100.0 * (POS_STOP_F * 0.999 - q))


def test_negative_gains_are_applied_like_the_motor_and_stay_stable(core, tmp_path, monkeypatch):
    # Kd = -2048 and Kp = -1024 are the most negative values the wire carries: positive
    # feedback, bounded by the torque clamp on the real motor. In MuJoCo's implicit damping
    # term such a Kd blows the step up; here it must only ever apply the clamped law.
    monkeypatch.chdir(tmp_path)  # a MuJoCo warning would write MUJOCO_LOG.TXT into the cwd
    rng = np.random.default_rng(5)
    ticks = []
    for i in range(600):
        cmd = stance_command()
        cmd.kd[:12] = -2048.0 if i < 300 else rng.uniform(-2048, 0, 12)
        cmd.kp[:12] = rng.uniform(-1024, 150, 12)
        cmd.dq[:12] = rng.uniform(-5, 5, 12)
        q0 = core.data.qpos[core.sim.qpos_adr_sdk].copy()
        dq0 = core.data.qvel[core.sim.dof_adr_sdk].copy()
        state = core.step(cmd)
        ticks.append(state.tick)
        law = cmd.tau[:12] + cmd.kp[:12] * (cmd.q[:12] - q0) + cmd.kd[:12] * (cmd.dq[:12] - dq0)
        np.testing.assert_allclose(
            state.tau_est[:12], np.clip(law, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM), atol=1e-9
        )
    assert ticks == [1000 * (i + 1) for i in range(600)]
    health = core.health()
    assert health.fault is None and not any(health.mujoco_warnings.values()), health


@pytest.mark.parametrize("q_des", [1e5, -3e8, 2.1e9])
def test_huge_position_targets_below_pos_stop_saturate_like_the_motor(core, q_des, tmp_path,
                                                                      monkeypatch):
    # Kp 1024 x q_des 2.1e9 = 2e12 N m: beyond MuJoCo's control limit (1e10), which would zero
    # every motor's control. The motor applies its clamped law: full torque towards q_des.
    monkeypatch.chdir(tmp_path)
    cmd = stance_command()
    cmd.q[4] = q_des
    cmd.kp[4] = 1024.0
    state = core.step(cmd)
    assert state.tau_est[4] == np.sign(q_des) * TORQUE_LIMIT_NM
    others = np.delete(np.arange(12), 4)
    assert np.all(np.abs(state.tau_est[others]) < TORQUE_LIMIT_NM)  # still the stance PD
    assert np.abs(state.tau_est[others]).max() > 0.1
    assert not any(core.health().mujoco_warnings.values())


def test_the_clamp_is_exact_in_the_integrated_motion_too(core):
    # A motor saturated by a large Kd must move the robot exactly like a pure feed-forward
    # torque at the limit: MuJoCo leaves saturated motors out of the implicit damping term.
    start = core.data.__copy__()
    saturated = LowCmd()
    saturated.dq[:12] = 0.0
    saturated.kd[:12] = 100.0
    saturated.tau[:12] = 1000.0
    plain = LowCmd()
    plain.tau[:12] = TORQUE_LIMIT_NM
    after_saturated = core.step(saturated)
    core.data = start
    after_plain = core.step(plain)
    np.testing.assert_array_equal(after_saturated.tau_est, after_plain.tau_est)
    np.testing.assert_array_equal(after_saturated.dq, after_plain.dq)


def test_an_unstable_simulation_faults_and_never_answers_again(core, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the cwd on a warning
    cmd = stance_command()
    ticks = [core.step(cmd).tick for _ in range(10)]
    core.data.qvel[core.sim.dof_adr_sdk[2]] = np.nan  # what an unstable integration leaves
    with pytest.raises(SimulationFaultError, match="unstable") as fault:
        core.step(cmd)
    assert "time went back" in str(fault.value)  # MuJoCo reset the state to its origin
    health = core.health()
    assert health.fault == str(fault.value) and health.faults == 1
    assert set(health.mujoco_warnings) == set(MUJOCO_WARNING_NAMES)
    unstable = sum(health.mujoco_warnings[name] for name in ("badqpos", "badqvel", "badqacc"))
    assert unstable == 1
    for _ in range(3):  # no later command is answered, so no tick ever goes backwards
        with pytest.raises(SimulationFaultError):
            core.step(cmd)
    assert core.steps == 10 and ticks[-1] == 10_000
    core.reset()
    assert core.health().fault is None and core.step(cmd).tick == 1000
    assert core.health().mujoco_warnings == health.mujoco_warnings  # counts survive the reset


def test_unknown_modes_apply_no_torque(core):
    cmd = stance_command()
    cmd.tau[:12] = 3.0
    cmd.mode[:12] = 0x05
    assert not core.step(cmd).tau_est.any()


def test_slots_12_to_19_are_ignored(core):
    cmd = LowCmd()
    cmd.tau[12:] = 30.0
    cmd.q[12:] = np.nan
    assert not core.step(cmd).tau_est.any()


def test_a_nan_target_is_refused_and_nothing_steps(core):
    cmd = stance_command()
    cmd.q[3] = np.nan
    with pytest.raises(CommandValueError):
        core.step(cmd)
    assert core.steps == 0 and core.sim_time_s == 0.0


def test_lowstate_joints_are_in_sdk_order(core):
    state = core.step(stance_command())
    model = core.model
    for i, name in enumerate(SDK_JOINT_NAMES):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert state.q[i] == core.data.qpos[model.jnt_qposadr[joint]]
        assert state.dq[i] == core.data.qvel[model.jnt_dofadr[joint]]
    assert not state.q[12:].any()


def test_temperatures_are_constant_and_every_state_owns_its_changing_arrays(core):
    first = core.step(stance_command())
    first_q = first.q.copy()
    second = core.step(stance_command())
    assert first.imu_temperature == SIM_TEMPERATURE_C
    assert (first.motor_temperature == SIM_TEMPERATURE_C).all()
    assert not first.motor_temperature.flags.writeable  # shared by all states: read-only
    np.testing.assert_array_equal(first.q, first_q)  # not overwritten by the next step
    for name in ("q", "dq", "tau_est", "q_raw", "imu_accelerometer", "foot_force", "mode"):
        assert not np.shares_memory(getattr(first, name), getattr(second, name)), name


def test_tick_counts_simulated_microseconds(core):
    cmd = stance_command()
    ticks = [core.step(cmd).tick for _ in range(5)]
    assert ticks == [1000, 2000, 3000, 4000, 5000]


def test_imu_standing_at_rest_reads_gravity_up_and_no_rotation(core):
    cmd = stance_command()
    for _ in range(200):
        state = core.step(cmd)
    np.testing.assert_allclose(state.imu_accelerometer, [0.0, 0.0, GRAVITY_M_S2], atol=0.1)
    np.testing.assert_allclose(state.imu_gyroscope, np.zeros(3), atol=1e-3)
    np.testing.assert_allclose(np.abs(state.imu_quaternion), [1, 0, 0, 0], atol=0.01)
    np.testing.assert_allclose(state.imu_rpy, np.zeros(3), atol=0.01)


def test_imu_in_free_fall_reads_no_specific_force(core):
    core.data.qpos[core.sim.root_qpos_adr + 2] += 1.0
    mujoco.mj_forward(core.model, core.data)
    for _ in range(100):
        state = core.step(off_command())
    assert np.linalg.norm(state.imu_accelerometer) < 0.05
    assert core.ground_truth().linear_velocity_m_s[2] == pytest.approx(-GRAVITY_M_S2 * 0.1, 0.02)


def test_accelerometer_reads_the_specific_force_while_tilted_and_accelerating(core):
    # In the air, tilted, spinning and pushed by an external wrench: the reading must be
    # R^T (a + g z) with a the IMU site's acceleration, here from the site's own trajectory
    # (second differences; exact for MuJoCo's semi-implicit Euler without implicit damping).
    sim, data, model = core.sim, core.data, core.model
    root_q, root_v = sim.root_qpos_adr, sim.root_dof_adr
    data.qpos[root_q + 2] += 1.0
    axis = np.array([0.5, -0.4, 0.3])
    quaternion = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quaternion, axis / np.linalg.norm(axis), np.linalg.norm(axis))
    data.qpos[root_q + 3 : root_q + 7] = quaternion
    data.qvel[root_v + 3 : root_v + 6] = [1.0, -2.0, 0.5]
    data.xfrc_applied[sim.trunk_body_id] = [60.0, -30.0, 200.0, 0.5, 1.0, -0.3]
    mujoco.mj_forward(model, data)
    cmd = stance_command()
    cmd.kd[:12] = 0.0  # explicit PD only: the integrator's acceleration is the sensor's
    site = sim.imu_site_id
    positions = [data.site_xpos[site].copy()]
    rotations = [data.site_xmat[site].reshape(3, 3).copy()]
    readings = []
    for _ in range(30):
        readings.append(core.step(cmd).imu_accelerometer)
        positions.append(data.site_xpos[site].copy())
        rotations.append(data.site_xmat[site].reshape(3, 3).copy())
    assert data.ncon == 0
    gravity_up = np.array([0.0, 0.0, GRAVITY_M_S2])
    dt = core.timestep_s
    for k in range(1, 30):  # reading k is taken at the start of step k + 1, time t_k
        acceleration = (positions[k + 1] - 2.0 * positions[k] + positions[k - 1]) / dt**2
        expected = rotations[k].T @ (acceleration + gravity_up)
        np.testing.assert_allclose(readings[k], expected, atol=1e-3)
        assert np.linalg.norm(readings[k] - rotations[k].T @ gravity_up) > 5.0  # accelerating
    assert rotations[-1][2, 2] < 0.95  # tilted: body z is well away from world z


def test_accelerometer_integrates_to_the_simulated_motion_with_damping_motors(core):
    # Standing, then a hard crouch-and-push with the motors' damping on (integrated implicitly):
    # summing (R f - g z) dt over the steps must give the IMU site's actual velocity change.
    # MuJoCo's accelerometer sensor reads the explicit acceleration and misses the damping.
    sim, data = core.sim, core.data
    site = sim.imu_site_id
    cmd = stance_command()
    cmd.kd[:12] = 5.0
    for _ in range(200):
        core.step(cmd)
    push = stance_command()
    push.kd[:12] = 5.0
    push.q[[2, 5, 8, 11]] += 0.6  # calves extend: the trunk is pushed up and forward
    velocity = np.empty(6)
    mujoco.mj_objectVelocity(core.model, data, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 0)
    start = velocity[3:].copy()
    integrated = np.zeros(3)
    sensor_integrated = np.zeros(3)
    sensor = slice(core.model.sensor_adr[sensor_id := mujoco.mj_name2id(
        core.model, mujoco.mjtObj.mjOBJ_SENSOR, "imu_accelerometer")],
        core.model.sensor_adr[sensor_id] + 3)
    gravity_up = np.array([0.0, 0.0, GRAVITY_M_S2])
    for _ in range(80):
        rotation = data.site_xmat[site].reshape(3, 3).copy()
        reading = core.step(push).imu_accelerometer
        integrated += (rotation @ reading - gravity_up) * core.timestep_s
        sensor_integrated += (rotation @ data.sensordata[sensor] - gravity_up) * core.timestep_s
    mujoco.mj_objectVelocity(core.model, data, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 0)
    change = velocity[3:] - start
    assert np.linalg.norm(change) > 0.3  # a real push
    np.testing.assert_allclose(integrated, change, atol=1e-4)
    assert np.abs(sensor_integrated - change).max() > 0.01  # the sensor misses > 1 cm/s


def test_ground_truth_twist_in_the_body_frame_follows_nav_msgs():
    quaternion = np.array([np.cos(0.25), 0.0, 0.0, np.sin(0.25)])  # yaw 0.5 rad
    truth = GroundTruth(0.0, np.zeros(3), quaternion, np.array([1.0, 0.0, 0.0]),
                        np.array([0.0, 0.0, 2.0]))
    linear, angular = truth.body_frame_twist()
    np.testing.assert_allclose(linear, [np.cos(0.5), -np.sin(0.5), 0.0], atol=1e-12)
    np.testing.assert_allclose(angular, [0.0, 0.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(rotation_matrix(quaternion) @ linear, [1.0, 0.0, 0.0], atol=1e-12)


def test_imu_orientation_and_gyro_agree_with_the_ground_truth(core):
    # Knock the robot over with large torques, then compare frames while it tumbles.
    cmd = LowCmd()
    cmd.tau[:12] = np.tile([30.0, -30.0, 30.0], 4)
    for _ in range(150):
        state = core.step(cmd)
    truth = core.ground_truth()
    np.testing.assert_allclose(state.imu_quaternion, truth.quaternion_wxyz, atol=1e-9)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, truth.quaternion_wxyz)
    body_rate = rotation.reshape(3, 3).T @ truth.angular_velocity_rad_s
    assert np.linalg.norm(truth.angular_velocity_rad_s) > 0.1
    np.testing.assert_allclose(state.imu_gyroscope, body_rate, atol=1e-9)
    np.testing.assert_allclose(state.imu_rpy, rpy_from_quaternion(truth.quaternion_wxyz))


@pytest.mark.parametrize(("axis", "index"), [((1, 0, 0), 0), ((0, 1, 0), 1), ((0, 0, 1), 2)])
def test_rpy_convention_z_y_x_with_positive_pitch_nose_down(axis, index):
    angle = 0.3
    quaternion = np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * np.array(axis)))
    rpy = rpy_from_quaternion(quaternion)
    expected = np.zeros(3)
    expected[index] = angle
    np.testing.assert_allclose(rpy, expected, atol=1e-12)
    if index == 1:
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quaternion)
        assert (rotation.reshape(3, 3) @ [1.0, 0.0, 0.0])[2] < 0.0  # the nose goes down


def test_foot_forces_carry_the_robot_weight(core):
    cmd = stance_command()
    for _ in range(200):
        state = core.step(cmd)
    weight_n = mujoco.mj_getTotalmass(core.model) * GRAVITY_M_S2
    forces_n = state.foot_force / FOOT_FORCE_COUNTS_PER_NEWTON
    assert forces_n.sum() == pytest.approx(weight_n, rel=0.02)
    assert np.all(forces_n > 0.15 * weight_n)
    core.data.qpos[core.sim.root_qpos_adr + 2] += 0.5  # lift it off the stone
    mujoco.mj_forward(core.model, core.data)
    assert not core.step(off_command()).foot_force.any()


def _deepest_foot_penetration_m(robot) -> float:
    """Drop the standing robot 0.2 m (about 2 m/s at touchdown, a jump's) holding its stance."""
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1")), robot))
    feet = set(core.sim.foot_geom_ids_sdk_legs.tolist())
    core.data.qpos[core.sim.root_qpos_adr + 2] += 0.2
    mujoco.mj_forward(core.model, core.data)
    cmd, deepest = stance_command(), 0.0
    for _ in range(500):
        core.step(cmd)
        data = core.data
        for contact in data.contact[: data.ncon]:
            if contact.geom1 in feet or contact.geom2 in feet:
                deepest = min(deepest, contact.dist)
    return -deepest


def test_a_landing_foot_sinks_a_third_as_deep_as_on_mujocos_default_contact():
    robot = load_robot_config()
    configured = _deepest_foot_penetration_m(robot)
    assert configured < 0.009  # 6.5 mm at 0.0075 s
    mujoco_default = dataclasses.replace(robot, foot_stone_contact_time_constant_s=0.02)
    assert _deepest_foot_penetration_m(mujoco_default) > 2.5 * configured  # 19 mm


def test_reset_stands_the_robot_again(core):
    z0 = trunk_z(core)
    for _ in range(500):
        core.step(off_command())
    core.reset()
    assert core.steps == 0 and core.sim_time_s == 0.0
    assert trunk_z(core) == pytest.approx(z0, abs=1e-6)


def test_stone_boxes_and_true_course_describe_the_built_course(core):
    boxes = core.stone_boxes()
    stones = core.sim.stones
    assert len(boxes) == len(stones) == core.sim.course.num_jumps + 1
    for box, stone in zip(boxes, stones, strict=True):
        assert box.center_m[0] == pytest.approx(stone.center_x_m)
        assert box.center_m[2] + box.size_m[2] / 2 == pytest.approx(stone.top_z_m)
        assert box.size_m[0] == pytest.approx(stone.length_m)
    flat = SimCore(build_sim_model(load_course(resolve_course_path("experiment_box"))))
    for box, stone in zip(flat.stone_boxes(), flat.sim.stones, strict=True):
        assert box.size_m[2] == FLAT_GROUND_SLAB_M
        assert box.center_m[2] + FLAT_GROUND_SLAB_M / 2 == pytest.approx(stone.top_z_m)
    course = true_course(core.sim)
    assert course["distances_m"] == list(core.sim.course.distances_m)
    assert [s["top_z_m"] for s in course["stones"]] == [s.top_z_m for s in stones]


def test_an_all_servo_command_gets_the_same_law_as_the_general_motor_loop():
    """The all-servo fast path and the per-motor loop give the same numbers, bit for bit.

    The same 12 motors are computed twice: once in an all-servo command (the fast path), and
    once each with one other motor off (the general loop), which must not change the rest.
    """
    rng = np.random.default_rng(7)
    limits = np.full(12, TORQUE_LIMIT_NM)
    for _ in range(50):
        cmd = LowCmd()
        cmd.q[:12] = rng.uniform(-2.0, 2.0, 12)
        cmd.dq[:12] = rng.uniform(-20.0, 20.0, 12)
        cmd.tau[:12] = rng.uniform(-40.0, 40.0, 12)
        cmd.kp[:12] = rng.uniform(-10.0, 200.0, 12)
        cmd.kd[:12] = rng.choice([-1.0, -0.0, 0.0, 0.5, 8.0], 12)
        q, dq = rng.uniform(-2.0, 2.0, 12), rng.uniform(-30.0, 30.0, 12)
        fast = motor_targets(cmd, q, dq, limits)
        for motor in range(12):
            general_cmd = dataclasses.replace(cmd, mode=cmd.mode.copy())
            general_cmd.mode[(motor + 1) % 12] = MODE_OFF
            general = motor_targets(general_cmd, q, dq, limits)
            for field in ("law_nm", "ctrl_nm", "kd_implicit"):
                assert (getattr(fast, field)[motor].tobytes()
                        == getattr(general, field)[motor].tobytes()), (field, motor)
