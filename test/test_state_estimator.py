"""The PD node's state estimator: conventions, MuJoCo ground truth, garbage input, its config.

The simulator runs exactly as the PD node will see it: ``SimCore.step(LowCmd) -> LowState``; its
``ground_truth()`` is the reference. The 0.6 m jump is the committed start + stop gait played
with PD + feed-forward (as ``test/test_gait_mujoco.py`` does, here through the motors' own law).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from a1_robot.course import course_from_mapping
from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS
from a1_robot.lowlevel import LowCmd, LowState
from a1_robot.orientation import pitch_from_quaternion, rpy_from_quaternion
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from a1_robot.stance_command import stance_lowcmd
from a1_sim_bridge.contact_queries import feet_in_contact
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore, rotation_matrix
from joint_pd_bridge.control_laws import pairs_to_sdk
from joint_pd_bridge.estimator_settings import (
    EstimatorSettingsError,
    default_estimator_config_path,
    load_estimator_settings,
)
from joint_pd_bridge.state_estimator import (
    StateEstimator,
    UpdateStatus,
    pitch_rate_from_gyroscope,
)
from jump_planner.gait_file import load_gait

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
PERIOD_S = 0.001
DISTANCE_M = 0.6
FRONT = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("F")]
REAR = [k for k, leg in enumerate(LEGS_SDK) if leg.startswith("R")]
CHANNELS = ("x", "z", "pitch", "pitch_rate", "vx", "vz")


# ---------------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def model() -> PlanarModel:
    return PlanarModel()


@pytest.fixture(scope="module")
def settings():
    return load_estimator_settings()


def make_estimator(settings, model, **changes) -> StateEstimator:
    return StateEstimator(dataclasses.replace(settings, **changes), PERIOD_S, model)


def flat_core() -> SimCore:
    course = course_from_mapping({"distances_m": [DISTANCE_M], "flat_ground": True}, "test")
    return SimCore(build_sim_model(course))


def gait_lowcmd(gait, i: int, kp: np.ndarray, kd: np.ndarray) -> LowCmd:
    """Sample ``i`` as the motors' own PD + feed-forward law (hips held at 0)."""
    cmd = LowCmd()
    cmd.q[:NUM_MOTORS] = pairs_to_sdk(gait.q[i, 3:])
    cmd.dq[:NUM_MOTORS] = pairs_to_sdk(gait.dq[i, 3:])
    cmd.tau[:NUM_MOTORS] = pairs_to_sdk(gait.tau[i])
    cmd.kp[:NUM_MOTORS] = kp
    cmd.kd[:NUM_MOTORS] = kd
    return cmd


def truth_row(core: SimCore) -> np.ndarray:
    truth = core.ground_truth()
    return np.array([
        truth.position_m[0], truth.position_m[2],
        rpy_from_quaternion(truth.quaternion_wxyz)[1], truth.angular_velocity_rad_s[1],
        truth.linear_velocity_m_s[0], truth.linear_velocity_m_s[2],
    ])


def estimate_row(estimate) -> np.ndarray:
    return np.array([estimate.q[0], estimate.q[1], estimate.q[2], estimate.v[2],
                     estimate.v[0], estimate.v[1]])


def pair_contacts(feet: np.ndarray) -> np.ndarray:
    return np.array([feet[FRONT].any(), feet[REAR].any()])


@dataclasses.dataclass
class Run:
    truth: np.ndarray  # (n, 6) CHANNELS
    estimate: np.ndarray  # (n, 6)
    statuses: list[UpdateStatus]
    valid: np.ndarray
    sensed: np.ndarray  # (n, 2) estimator's pair contacts
    true_contact: np.ndarray  # (n, 2)
    states: list[LowState]

    @property
    def error(self) -> np.ndarray:
        return self.estimate - self.truth

    def report(self, label: str) -> dict[str, tuple[float, float]]:
        err = self.error
        figures = {
            name: (float(np.sqrt(np.mean(err[:, k] ** 2))), float(np.abs(err[:, k]).max()))
            for k, name in enumerate(CHANNELS)
        }
        print(f"\n{label}: estimation error RMS / max over {len(err)} steps")
        for name, (rms, peak) in figures.items():
            print(f"  {name:10s} {rms:.4f} / {peak:.4f}")
        return figures


def run(core: SimCore, commands, estimator: StateEstimator, hints=None) -> Run:
    rows_truth, rows_est, statuses, valid, sensed, true_contact, states = [], [], [], [], [], [], []
    for n, cmd in enumerate(commands):
        state = core.step(cmd)
        estimate = estimator.update(state, None if hints is None else hints[n])
        rows_truth.append(truth_row(core))
        rows_est.append(estimate_row(estimate))
        statuses.append(estimate.status)
        valid.append(estimate.valid)
        sensed.append(estimate.contact)
        true_contact.append(pair_contacts(feet_in_contact(core.sim, core.data)))
        states.append(state)
    return Run(np.array(rows_truth), np.array(rows_est), statuses, np.array(valid),
               np.array(sensed), np.array(true_contact), states)


def jump_commands(kp, kd):
    start = load_gait(GAITS_DIR / "start_D0.60.npz")
    stop = load_gait(GAITS_DIR / "stop_D0.60.npz")
    samples = [(start, i) for i in range(start.num_samples - 1)]
    samples += [(stop, i) for i in range(stop.num_samples)]
    return samples, [gait_lowcmd(g, i, kp, kd) for g, i in samples]


# ---------------------------------------------------------------------------------------------
# Conventions
# ---------------------------------------------------------------------------------------------


def about_y(angle_rad: float) -> np.ndarray:
    return np.array([math.cos(angle_rad / 2), 0.0, math.sin(angle_rad / 2), 0.0])


def test_positive_pitch_is_nose_down():
    quaternion = about_y(0.2)
    assert pitch_from_quaternion(quaternion) == pytest.approx(0.2, abs=1e-12)
    nose = rotation_matrix(quaternion) @ np.array([1.0, 0.0, 0.0])  # the trunk's +x in the world
    assert nose[2] < -0.19  # points down
    assert pitch_from_quaternion(about_y(-0.3)) == pytest.approx(-0.3, abs=1e-12)


def test_pitch_rate_is_the_time_derivative_of_pitch():
    rng = np.random.default_rng(3)
    dt = 1e-6
    for _ in range(20):
        rpy = rng.uniform([-0.6, -1.0, -3.0], [0.6, 1.0, 3.0])
        cr, sr = math.cos(rpy[0] / 2), math.sin(rpy[0] / 2)
        cp, sp = math.cos(rpy[1] / 2), math.sin(rpy[1] / 2)
        cy, sy = math.cos(rpy[2] / 2), math.sin(rpy[2] / 2)
        quaternion = np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                               cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
        assert pitch_from_quaternion(quaternion) == pytest.approx(rpy[1], abs=1e-9)
        gyro = rng.uniform(-3.0, 3.0, 3)
        # q(t + dt) = q (x) exp(omega_body dt / 2)
        half = 0.5 * gyro * dt
        w, x, y, z = quaternion
        dw, dx, dy, dz = 1.0, *half
        later = np.array([w * dw - x * dx - y * dy - z * dz, w * dx + x * dw + y * dz - z * dy,
                          w * dy - x * dz + y * dw + z * dx, w * dz + x * dy - y * dx + z * dw])
        later /= np.linalg.norm(later)
        numeric = (pitch_from_quaternion(later) - pitch_from_quaternion(quaternion)) / dt
        assert pitch_rate_from_gyroscope(quaternion, gyro) == pytest.approx(numeric, abs=1e-4)
    # level trunk: the pitch rate is the gyroscope's y
    assert pitch_rate_from_gyroscope(np.array([1.0, 0, 0, 0]), np.array([0.3, -0.7, 0.9])) == -0.7


def test_a_standing_robot_estimates_the_planar_standing_height(settings, model):
    core = flat_core()
    estimator = StateEstimator(settings, PERIOD_S, model)
    estimate = estimator.update(core.step(stance_lowcmd(core.sim.robot)))
    assert estimate.status is UpdateStatus.ACCEPTED and estimate.valid
    robot = load_robot_config()
    stance = np.array([0.0, 0.0, 0.0, robot.stance_thigh_rad, robot.stance_calf_rad,
                       robot.stance_thigh_rad, robot.stance_calf_rad])
    planar_height = -model.foot_positions(stance)[:, 1].mean() + model.params.foot_radius_m
    assert planar_height == pytest.approx(robot.stance_trunk_height_m(), abs=1e-9)
    assert estimate.q[1] == pytest.approx(planar_height, abs=1e-3)
    assert estimate.q[0] == pytest.approx(0.0, abs=1e-3)  # x = 0 midway between the footholds
    truth = truth_row(core)
    assert estimate.q[1] == pytest.approx(truth[1], abs=2e-3)  # MuJoCo's feet sink ~1 mm
    np.testing.assert_allclose(estimate.footholds_m[:, 0], [0.1805, -0.1805], atol=2e-3)
    np.testing.assert_allclose(estimate.footholds_m[:, 1], 0.0, atol=1e-3)  # the stone's top
    np.testing.assert_array_equal(estimate.contact, [True, True])


def test_the_initial_heading_becomes_x(settings, model):
    core = flat_core()
    state = core.step(stance_lowcmd(core.sim.robot))
    level = StateEstimator(settings, PERIOD_S, model).update(state)
    yaw = 1.1
    w, x, y, z = state.imu_quaternion
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)  # world yaw on the left
    state.imu_quaternion = np.array([cy * w - sy * z, cy * x - sy * y, cy * y + sy * x,
                                     cy * z + sy * w])
    turned = StateEstimator(settings, PERIOD_S, model).update(state)
    np.testing.assert_allclose(turned.quaternion_wxyz, level.quaternion_wxyz, atol=1e-9)
    np.testing.assert_allclose(turned.q, level.q, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# Against MuJoCo ground truth
# ---------------------------------------------------------------------------------------------


def test_a_2_s_stance_hold_against_ground_truth(settings, model):
    core = flat_core()
    cmd = stance_lowcmd(core.sim.robot)
    result = run(core, [cmd] * 2000, StateEstimator(settings, PERIOD_S, model))
    figures = result.report("stance hold 2 s")
    assert all(s is UpdateStatus.ACCEPTED for s in result.statuses)
    assert result.valid.all()
    for name, bound in (("x", 2e-3), ("z", 2e-3), ("pitch", 1e-4), ("pitch_rate", 1e-3),
                        ("vx", 5e-3), ("vz", 5e-3)):
        assert figures[name][1] < bound, f"{name}: max error {figures[name][1]:.5f} >= {bound}"
    assert result.sensed.all()


@pytest.fixture(scope="module")
def jump(settings, model):
    core = flat_core()
    kp, kd = core.sim.robot.standing_gains_sdk()
    _, commands = jump_commands(kp, kd)
    return core, run(core, commands, StateEstimator(settings, PERIOD_S, model))


# Bounds for the 0.6 m jump, about 2 x what is measured (printed by the test: x 4.0 / 7.9 mm,
# z 2.0 / 3.4 mm, vx 0.012 / 0.025 m/s, vz 0.002 / 0.004 m/s, RMS / max). Pitch comes straight
# from the simulated IMU quaternion (exact in MuJoCo). The position and velocity errors come
# from the feet's give in MuJoCo's contact: they sink a few mm into the ground at the landing
# (config/robot.yaml's contact time constant) and slide while loaded, which the leg kinematics
# reads as trunk motion. On MuJoCo's default contact (20 ms) the feet sink 7-16 mm and creep
# forward at 0.1-0.2 m/s: x 9.3 / 18.6 mm and vx 0.020 / 0.045 m/s there, beyond these bounds.
JUMP_BOUNDS: dict[str, tuple[float, float]] = {  # channel: (RMS, max)
    "x": (0.008, 0.016),
    "z": (0.004, 0.007),
    "pitch": (1e-3, 2e-3),
    "pitch_rate": (1e-3, 2e-3),
    "vx": (0.025, 0.05),
    "vz": (0.005, 0.009),
}
LANDING_BOUNDS_M = {"x": 0.008, "z": 0.005}  # measured: -3.8 and +2.1 mm


def test_the_jump_against_ground_truth(jump):
    _, result = jump
    figures = result.report("0.6 m jump (PD + feed-forward)")
    assert all(s is UpdateStatus.ACCEPTED for s in result.statuses)
    assert result.valid.all(), "the estimate must stay valid through a 0.3 s flight"
    for name, (rms_bound, max_bound) in JUMP_BOUNDS.items():
        rms, peak = figures[name]
        assert rms < rms_bound, f"{name}: RMS error {rms:.4f} >= {rms_bound}"
        assert peak < max_bound, f"{name}: max error {peak:.4f} >= {max_bound}"
    # standing on the landing stone at the end: position error of the landing
    final = result.error[-1]
    print(f"  landing position error x {final[0]:+.4f} m, z {final[1]:+.4f} m")
    assert abs(final[0]) < LANDING_BOUNDS_M["x"]
    assert abs(final[1]) < LANDING_BOUNDS_M["z"]
    assert result.truth[-1, 0] > 0.5  # it did jump


def test_the_jump_contacts_follow_the_true_touchdowns(jump):
    _, result = jump
    airborne = ~result.true_contact.any(axis=1)
    assert airborne.sum() > 250  # a real flight
    sensed_airborne = ~result.sensed.any(axis=1)
    agreement = (sensed_airborne == airborne).mean()
    print(f"\n  flight detected on {100 * agreement:.1f} % of the steps")
    assert agreement > 0.99
    first = {"true": np.flatnonzero(airborne)[-1] + 1,
             "sensed": np.flatnonzero(sensed_airborne)[-1] + 1}
    assert abs(first["true"] - first["sensed"]) <= 2  # touchdown within 2 ms


def test_without_slip_gating_the_landing_is_worse(settings, model, jump):
    _, gated = jump
    core = flat_core()
    kp, kd = core.sim.robot.standing_gains_sdk()
    _, commands = jump_commands(kp, kd)
    ungated = run(core, commands, make_estimator(
        settings, model, velocity_gate_chi2=1e9, max_foot_speed_m_s=1e3))
    gated_x = np.sqrt(np.mean(gated.error[:, 0] ** 2))
    ungated_x = np.sqrt(np.mean(ungated.error[:, 0] ** 2))
    print(f"\n  x RMS error with slip gating {gated_x:.4f} m, without {ungated_x:.4f} m")
    assert ungated_x > 1.5 * gated_x


@pytest.mark.parametrize("height_m", [-0.03, 0.04])
def test_the_height_of_an_unknown_landing_stone_comes_from_the_kinematics(
        settings, model, height_m):
    # The estimator is never given the course: the landing stone's top is where the latched
    # footholds are, inherited from the trunk height at touchdown.
    course = course_from_mapping({"distances_m": [DISTANCE_M], "heights_m": [height_m]}, "test")
    core = SimCore(build_sim_model(course))
    kp, kd = core.sim.robot.standing_gains_sdk()
    _, commands = jump_commands(kp, kd)
    estimator = StateEstimator(settings, PERIOD_S, model)
    result = run(core, commands, estimator)
    assert result.valid.all()
    final = result.error[-1]
    footholds_z = estimator.last.footholds_m[:, 1]
    print(f"\n  stone {height_m:+.2f} m: footholds z {footholds_z.round(4)}, trunk error at the "
          f"end x {final[0]:+.4f} z {final[1]:+.4f} m")
    assert result.truth[-1, 1] == pytest.approx(height_m + 0.295, abs=0.01)  # standing on it
    np.testing.assert_allclose(footholds_z, height_m, atol=0.01)  # MuJoCo's feet sink mm
    assert abs(final[1]) < 0.008
    assert abs(final[0]) < LANDING_BOUNDS_M["x"]


# ---------------------------------------------------------------------------------------------
# Garbage input
# ---------------------------------------------------------------------------------------------


@pytest.fixture
def standing(settings, model):
    """An estimator fed 50 standing states, its twin, and the simulator to go on with."""
    core = flat_core()
    cmd = stance_lowcmd(core.sim.robot)
    estimator = StateEstimator(settings, PERIOD_S, model)
    twin = StateEstimator(settings, PERIOD_S, model)
    for _ in range(50):
        state = core.step(cmd)
        estimator.update(state)
        twin.update(state)
    return core, cmd, estimator, twin


def corrupted(state: LowState, field: str, value) -> LowState:
    bad = dataclasses.replace(state)
    for name in ("imu_quaternion", "imu_gyroscope", "imu_accelerometer", "q", "dq",
                 "foot_force"):
        setattr(bad, name, np.array(getattr(state, name), copy=True))
    if field in ("q", "dq") and np.ndim(value) == 0:  # one joint's value
        array = getattr(bad, field)
        array[4] = value
    else:
        setattr(bad, field, value)
    return bad


def assert_only_predicted(estimate, twin_estimate):
    for name in ("q", "v", "footholds_m", "position_std_m", "velocity_std_m_s",
                 "quaternion_wxyz"):
        value = getattr(estimate, name)
        assert np.isfinite(value).all(), name
        np.testing.assert_allclose(value, getattr(twin_estimate, name), rtol=0, atol=1e-12,
                                   err_msg=name)


@pytest.mark.parametrize(
    ("field", "value", "status"),
    [
        ("imu_quaternion", np.array([np.nan, 0.0, 0.0, 0.0]), UpdateStatus.NON_FINITE),
        ("imu_quaternion", np.zeros(4), UpdateStatus.BAD_QUATERNION),
        ("imu_gyroscope", np.array([0.0, np.inf, 0.0]), UpdateStatus.NON_FINITE),
        ("imu_accelerometer", np.array([0.0, 0.0, 900.0]), UpdateStatus.IMPLAUSIBLE_IMU),
        ("q", 1.0, UpdateStatus.JOINT_JUMP),  # FL thigh +1 rad from one ms to the next
        ("dq", 500.0, UpdateStatus.IMPLAUSIBLE_JOINT_SPEED),
        ("foot_force", np.array([1.0, 2.0]), UpdateStatus.MALFORMED),
        # one value would broadcast to every foot, joint or axis: still the wrong size
        ("foot_force", np.array([50.0]), UpdateStatus.MALFORMED),
        ("foot_force", 50.0, UpdateStatus.MALFORMED),
        ("imu_gyroscope", np.array([0.0]), UpdateStatus.MALFORMED),
        ("dq", np.array([0.0]), UpdateStatus.MALFORMED),
        ("imu_quaternion", np.array([0.0, 0.0, 1.0, 0.0]), UpdateStatus.ORIENTATION_JUMP),
    ],
)
def test_garbage_is_rejected_and_only_predicted(standing, field, value, status):
    core, cmd, estimator, twin = standing
    state = core.step(cmd)
    if field == "q":
        value = state.q[4] + value
    before = estimator.last
    estimate = estimator.update(corrupted(state, field, value))
    assert estimate.status is status
    assert estimate.rejected_total == 1
    assert estimator.rejection_counts()[status.value] == 1
    assert_only_predicted(estimate, twin.predict())
    np.testing.assert_allclose(estimate.q, before.q, atol=1e-4)  # standing still: unchanged
    # the next good state is taken again
    following = estimator.update(core.step(cmd))
    assert following.status is UpdateStatus.ACCEPTED and following.valid
    assert abs(following.q[1] - truth_row(core)[1]) < 2e-3


def test_a_stale_state_is_rejected_and_a_jumping_tick_is_adopted(standing):
    core, cmd, estimator, _ = standing
    state = core.step(cmd)
    assert estimator.update(state).status is UpdateStatus.ACCEPTED
    assert estimator.update(state).status is UpdateStatus.STALE  # the same tick again
    restarted = dataclasses.replace(core.step(cmd), tick=123)
    assert estimator.update(restarted).status is UpdateStatus.TICK_JUMP
    following = dataclasses.replace(core.step(cmd), tick=1123)
    assert estimator.update(following).status is UpdateStatus.ACCEPTED
    assert estimator.rejection_counts() == {**dict.fromkeys(estimator.rejection_counts(), 0),
                                            "stale": 1, "tick_jump": 1}


def test_an_estimate_without_measurements_becomes_invalid(standing, settings):
    core, cmd, estimator, _ = standing
    garbage = corrupted(core.step(cmd), "imu_quaternion", np.zeros(4))
    limit = round(settings.max_age_s / PERIOD_S)
    for _ in range(limit - 1):
        estimate = estimator.update(garbage)
    assert estimate.valid  # age just under max_age_s
    for _ in range(2):
        estimate = estimator.update(garbage)
    assert not estimate.valid and estimate.age_s > settings.max_age_s
    assert np.isfinite(estimate.q).all()
    assert estimator.update(core.step(cmd)).valid  # and valid again with real data


def test_no_estimate_while_the_feet_still_move(settings, model):
    # Both pairs touch, but a foot moves relative to the trunk (the robot still bouncing after
    # being set down): initializing now would start the filter with a velocity error its small
    # initial std trusts. It waits for the robot to be still.
    core = flat_core()
    state = core.step(stance_lowcmd(core.sim.robot))
    moving = corrupted(state, "dq", 0.0)
    moving.dq[4] = 2.0  # FL thigh at 2 rad/s: the front pair's mean foot ~0.2 m/s
    estimator = StateEstimator(settings, PERIOD_S, model)
    estimate = estimator.update(moving)
    assert estimate.status is UpdateStatus.NOT_INITIALIZED and not estimator.initialized
    still = estimator.update(core.step(stance_lowcmd(core.sim.robot)))
    assert still.status is UpdateStatus.ACCEPTED and still.valid


def after_rejections(standing, rejections: int):
    """Feed ``rejections`` garbage states (ticks advancing), then return the next good state."""
    core, cmd, estimator, _ = standing
    for _ in range(rejections):
        garbage = corrupted(core.step(cmd), "imu_quaternion", np.zeros(4))
        assert estimator.update(garbage).status is UpdateStatus.BAD_QUATERNION
    return core.step(cmd)


@pytest.mark.parametrize("margin", [+0.1, -0.1])
def test_the_joint_step_window_is_the_time_since_the_last_accepted_state(
        standing, settings, margin):
    # 10 rejected states, then a good one 11 ms after the last accepted: a joint may have moved
    # max_joint_speed * 11 ms + margin, not * (11 ms + the 10 ms the estimate was predicted)
    _, _, estimator, _ = standing
    state = after_rejections(standing, 10)
    window_s = 11 * PERIOD_S
    allowed = settings.max_joint_speed_rad_s * window_s + settings.joint_step_margin_rad
    moved = corrupted(state, "q", state.q[4] + allowed + margin)
    expected = UpdateStatus.JOINT_JUMP if margin > 0 else UpdateStatus.ACCEPTED
    assert estimator.update(moved).status is expected


@pytest.mark.parametrize("margin", [+0.05, -0.05])
def test_the_orientation_step_window_is_the_time_since_the_last_accepted_state(
        standing, settings, margin):
    _, _, estimator, _ = standing
    state = after_rejections(standing, 10)
    window_s = 11 * PERIOD_S
    allowed = settings.max_angular_speed_rad_s * window_s + settings.orientation_step_margin_rad
    w, x, y, z = state.imu_quaternion  # turn about the world z by more / less than allowed
    half = 0.5 * (allowed + margin)
    c, s = math.cos(half), math.sin(half)
    turned = np.array([c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w])
    expected = UpdateStatus.ORIENTATION_JUMP if margin > 0 else UpdateStatus.ACCEPTED
    assert estimator.update(corrupted(state, "imu_quaternion", turned)).status is expected


def test_after_a_tick_jump_the_window_includes_the_time_predicted_before_it(standing, settings):
    # the clock restarted: the ticks say 1 ms, but the estimate had been predicting 2 ms (one
    # stale state, the jump) since the last accepted joints
    core, cmd, estimator, _ = standing
    state = core.step(cmd)
    assert estimator.update(state).status is UpdateStatus.ACCEPTED
    assert estimator.update(state).status is UpdateStatus.STALE
    assert estimator.update(dataclasses.replace(core.step(cmd), tick=123)).status is (
        UpdateStatus.TICK_JUMP)
    following = dataclasses.replace(core.step(cmd), tick=1123)
    allowed_1ms = settings.max_joint_speed_rad_s * PERIOD_S + settings.joint_step_margin_rad
    moved = corrupted(following, "q", following.q[4] + allowed_1ms + 0.05)
    assert estimator.update(moved).status is UpdateStatus.ACCEPTED  # within 3 ms of motion


def standing_states(core: SimCore, period_s: float):
    """Endless synthetic standing LowStates: one settled simulator state, the tick advancing."""
    cmd = stance_lowcmd(core.sim.robot)
    for _ in range(300):
        state = core.step(cmd)
    tick = int(state.tick)
    while True:
        tick = (tick + round(period_s * 1e6)) % 2**32
        yield dataclasses.replace(state, tick=tick)


def test_a_robot_standing_ten_minutes_stays_valid(settings, model):
    # One state every 50 ms (the filter discretizes its densities by the elapsed ticks, so the
    # covariance grows as at 1 kHz): the absolute position std passes 5 cm, and is reported,
    # but the trunk relative to its footholds stays known, and the estimate valid.
    period_s = 0.05
    estimator = StateEstimator(settings, period_s, model)
    states = standing_states(flat_core(), period_s)
    for _ in range(round(600.0 / period_s)):
        estimate = estimator.update(next(states))
    assert estimate.status is UpdateStatus.ACCEPTED
    print(f"\n  after 10 min standing: position std {estimate.position_std_m.round(4)} m, "
          f"relative to the footholds {estimate.foothold_relative_std_m:.4f} m")
    assert estimate.position_std_m.max() > 0.05
    assert estimate.foothold_relative_std_m < 0.01
    assert estimate.valid


def test_a_long_flight_makes_the_estimate_invalid(settings, model):
    # no foot sensed for seconds (lifted, or the force sensors dead): the trunk relative to the
    # footholds is only predicted, and its std passes the bound
    estimator = StateEstimator(settings, PERIOD_S, model)
    states = standing_states(flat_core(), PERIOD_S)
    estimator.update(next(states))
    stds, valid = [], []
    for _ in range(5000):
        state = next(states)
        state.foot_force = np.zeros(4)
        estimate = estimator.update(state)
        stds.append(estimate.foothold_relative_std_m)
        valid.append(estimate.valid)
    assert all(valid[:500])  # a 0.5 s flight is fine
    assert not valid[-1] and stds[-1] > settings.max_foothold_relative_std_m
    assert np.all(np.diff(stds) >= -1e-12)


def test_no_estimate_before_both_pairs_touch(settings, model):
    core = flat_core()
    state = core.step(stance_lowcmd(core.sim.robot))
    state.foot_force = np.array([0.0, 0.0, 40.0, 40.0])  # only the rear feet
    estimator = StateEstimator(settings, PERIOD_S, model)
    estimate = estimator.update(state)
    assert estimate.status is UpdateStatus.NOT_INITIALIZED
    assert not estimate.valid and not estimator.initialized
    assert np.isfinite(estimate.q).all() and not estimate.q.any()


# ---------------------------------------------------------------------------------------------
# estimator.yaml
# ---------------------------------------------------------------------------------------------


def test_the_committed_config_loads():
    settings = load_estimator_settings()
    assert settings.liftoff_counts < settings.touchdown_counts
    assert default_estimator_config_path().name == "estimator.yaml"


def write_variant(tmp_path: Path, edit) -> Path:
    raw = yaml.safe_load(default_estimator_config_path().read_text())
    edit(raw)
    path = tmp_path / "estimator.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize(
    ("edit", "key", "problem"),
    [
        (lambda raw: raw["contact"].pop("touchdown_counts"), "contact.touchdown_counts",
         "missing"),
        (lambda raw: raw["validity"].update(max_age_s="soon"), "validity.max_age_s",
         "finite number"),
        (lambda raw: raw["measurement_noise"].update(leg_position_m=-0.01),
         "measurement_noise.leg_position_m", "> 0"),
        (lambda raw: raw["contact"].update(liftoff_counts=50.0), "contact.liftoff_counts",
         "below"),
        (lambda raw: raw.update(extra=1), "extra", "unknown key"),
        (lambda raw: raw["kinematics"].update(foot_rolling=1), "kinematics.foot_rolling",
         "true or false"),
        (lambda raw: raw["measurement_noise"].update(unexpected_contact_noise_scale=0.5),
         "measurement_noise.unexpected_contact_noise_scale", ">= 1"),
    ],
)
def test_a_malformed_config_names_file_key_and_problem(tmp_path, edit, key, problem):
    path = write_variant(tmp_path, edit)
    with pytest.raises(EstimatorSettingsError) as error:
        load_estimator_settings(path)
    message = str(error.value)
    assert str(path) in message
    assert f"'{key}'" in message
    assert problem in message


def test_an_unreadable_config_names_the_file(tmp_path):
    path = tmp_path / "estimator.yaml"
    path.write_text("contact: [1, 2\n")
    with pytest.raises(EstimatorSettingsError) as error:
        load_estimator_settings(path)
    assert str(error.value).startswith(f"{path}: cannot read estimator config")
