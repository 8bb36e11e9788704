"""The jumping controller on a real gait: which law each leg gets, the MPC correction's use and
drop rules, the reference frame handed to the MPC, and the stance fallback."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from a1_robot.jump_reference import JumpReference, in_reference_frame
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from a1_robot.stance_command import stance_lowcmd
from a1_robot.urdf import foot_collision_radius_m
from joint_pd_bridge.controller_config import load_controller_config
from joint_pd_bridge.jump_controller import JumpController, TorqueCorrection
from joint_pd_bridge.planar_state import LateralState, PlanarState, StateError
from joint_pd_bridge.reference_tracker import TrackerPhase

GAITS = Path(__file__).resolve().parents[3] / "gaits"
TIMEOUT_S = 0.1
ALL_DOWN = np.ones(4, dtype=bool)


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def start_reference():
    gait = np.load(GAITS / "start_D0.70.npz")  # the documented format, read with numpy alone
    return JumpReference(0, "start", 0.7, 0.0, gait["t"], gait["q"], gait["dq"], gait["tau"],
                         gait["f"], gait["contact"])


def controller_at(model, reference, config=None) -> JumpController:
    controller = JumpController(model, load_robot_config(),
                                config or load_controller_config(), TIMEOUT_S)
    controller.add_reference(reference)
    return controller


def state_on_reference(reference, i, contact=ALL_DOWN, lateral=None) -> PlanarState:
    return PlanarState(q=reference.q[i].copy(), v=reference.dq[i].copy(), foot_contact=contact,
                       lateral=lateral)


def started(model, reference):
    controller = controller_at(model, reference)
    events = controller.observe(0.0, state_on_reference(reference, 0))
    assert events[0].started is not None
    return controller


def test_waiting_for_the_first_reference_is_the_stance_command(model, start_reference):
    late = dataclasses.replace(start_reference, start_time_s=1.0)
    controller = controller_at(model, late)
    state = state_on_reference(late, 0)
    assert controller.observe(0.5, state) == []
    out = controller.command(0.5, state)
    stance = stance_lowcmd(load_robot_config())
    assert out.phase is TrackerPhase.WAITING
    for name in ("q", "dq", "tau", "kp", "kd"):
        np.testing.assert_array_equal(getattr(out.cmd, name), getattr(stance, name))


def test_contact_legs_get_the_reference_and_the_motor_pd(model, start_reference):
    controller = started(model, start_reference)
    config = controller.config = dataclasses.replace(controller.config, touchdown_ramp_s=0.0)
    i = 100
    state = state_on_reference(start_reference, i)
    out = controller.command(i * 0.001, state)
    np.testing.assert_array_equal(out.contact_legs, [True, True])
    cmd = out.cmd
    assert cmd.q[1] == start_reference.q[i, 3] and cmd.q[8] == start_reference.q[i, 6]
    assert cmd.dq[4] == start_reference.dq[i, 3]
    assert cmd.tau[1] == pytest.approx(start_reference.tau[i, 0])
    assert cmd.tau[11] == pytest.approx(start_reference.tau[i, 3])
    assert cmd.kp[2] == config.contact_kp_nm_per_rad[1]
    assert cmd.kd[7] == config.start_contact_kd_nm_s_per_rad[0]  # a start reference
    np.testing.assert_array_equal(cmd.q[[0, 3, 6, 9]], 0.0)


def test_swing_legs_get_the_cartesian_law(model, start_reference):
    controller = started(model, start_reference)
    i = 350  # rear-leg contact: the front pair swings
    on_reference = state_on_reference(start_reference, i)
    out = controller.command(i * 0.001, on_reference)
    np.testing.assert_array_equal(out.contact_legs, [False, True])
    config = controller.config
    assert out.cmd.kp[1] == config.swing_joint_kp_nm_per_rad[0]
    feedforward = start_reference.tau[i, 0] if config.swing_reference_feedforward else 0.0
    assert out.cmd.tau[1] == pytest.approx(feedforward, abs=1e-6)  # on target: no PD force
    q = on_reference.q.copy()
    q[3] += 0.1  # front thigh off its reference: the foot is off its target
    off = controller.command(i * 0.001, PlanarState(q, on_reference.v, ALL_DOWN))
    assert abs(off.cmd.tau[1] - feedforward) > 1.0
    assert off.cmd.tau[1] == off.cmd.tau[4]  # both legs of the pair


def test_a_leg_down_in_the_reference_but_not_landed_swings_without_stance_torque(
    model, start_reference
):
    # The rear is measured in the air while the reference has it down (a late landing): it
    # gets the swing law, and the reference's tau_d there is a stance torque, not a swing one.
    front_down = np.array([True, True, False, False])
    config = dataclasses.replace(load_controller_config(), swing_reference_feedforward=True)
    controller = controller_at(model, start_reference, config)
    controller.observe(0.0, state_on_reference(start_reference, 0, front_down))
    i = 100
    state = state_on_reference(start_reference, i, front_down)
    controller.observe(i * 0.001, state)
    out = controller.command(i * 0.001, state)
    np.testing.assert_array_equal(out.contact_legs, [True, False])
    assert start_reference.contact[i, 1] and abs(start_reference.tau[i, 3]) > 1.0  # rear calf
    # on its reference foot target: the Cartesian PD is 0, so nothing else may be sent
    np.testing.assert_allclose(out.cmd.tau[[7, 8, 10, 11]], 0.0, atol=1e-6)
    assert out.cmd.kp[7] == controller.config.swing_joint_kp_nm_per_rad[0]


def test_a_pair_put_on_the_contact_law_blends_in_its_damping(model, start_reference):
    config = dataclasses.replace(
        load_controller_config(), contact_kd_nm_s_per_rad=np.array([5.0, 4.0]),
        touchdown_kd_nm_s_per_rad=np.array([1.0, 2.0]), touchdown_ramp_s=0.02)
    reference = dataclasses.replace(start_reference, kind="periodic")  # the contact Kd
    front_down = np.array([True, True, False, False])
    controller = controller_at(model, reference, config)

    def kd_at(i, contact):
        state = state_on_reference(reference, i, contact)
        controller.observe(i * 0.001, state)
        cmd = controller.command(i * 0.001, state).cmd
        assert cmd.kp[[1, 2]].tolist() == config.contact_kp_nm_per_rad.tolist()  # not blended
        return cmd.kd[[1, 2, 7, 8]].tolist()

    swing = config.swing_joint_kd_nm_s_per_rad.tolist()
    # the front pair goes on contact at the run's first tick, the rear is not down yet
    assert kd_at(0, front_down) == [1.0, 2.0, *swing]
    np.testing.assert_allclose(kd_at(10, front_down)[:2], [3.0, 3.0])  # half way
    assert kd_at(100, front_down) == [5.0, 4.0, *swing]
    # the rear lands late: its blend starts then, the front's stays done
    assert kd_at(110, ALL_DOWN) == [5.0, 4.0, 1.0, 2.0]
    np.testing.assert_allclose(kd_at(115, ALL_DOWN), [5.0, 4.0, 2.0, 2.5])
    assert kd_at(130, ALL_DOWN) == [5.0, 4.0, 5.0, 4.0]
    # a command stamped before the onset (a caller's clock stepping back: the tracker refuses
    # that in observe) is not extrapolated below the touchdown Kd
    late = controller.command(0.105, state_on_reference(reference, 105, ALL_DOWN)).cmd
    assert late.kd[[1, 2, 7, 8]].tolist() == [5.0, 4.0, 5.0, 4.0]


def test_the_start_jump_gets_its_own_contact_damping(model, start_reference):
    config = dataclasses.replace(load_controller_config(),
                                 contact_kd_nm_s_per_rad=np.array([5.0, 4.0]),
                                 start_contact_kd_nm_s_per_rad=np.array([2.0, 3.0]),
                                 touchdown_ramp_s=0.0)
    for kind, expected in (("start", [2.0, 3.0]), ("periodic", [5.0, 4.0]), ("stop", [5.0, 4.0])):
        reference = dataclasses.replace(start_reference, kind=kind)
        controller = controller_at(model, reference, config)
        controller.observe(0.0, state_on_reference(reference, 0))
        out = controller.command(0.1, state_on_reference(reference, 100))
        assert out.cmd.kd[[1, 2, 7, 8]].tolist() == [*expected, *expected], kind


def test_a_fresh_correction_is_added_to_contact_legs_only(model, start_reference):
    controller = started(model, start_reference)
    i = 350
    state = state_on_reference(start_reference, i)
    base = controller.command(i * 0.001, state)
    delta = np.array([1.0, 2.0, 3.0, -4.0])
    out = controller.command(i * 0.001, state, TorqueCorrection(delta, i * 0.001 - 0.02, 0))
    assert out.correction_used and out.correction_dropped is None
    np.testing.assert_allclose(out.cmd.tau[[7, 8]] - base.cmd.tau[[7, 8]], [3.0, -4.0])
    np.testing.assert_allclose(out.cmd.tau[[1, 2]], base.cmd.tau[[1, 2]])  # front swings


@pytest.mark.parametrize(
    ("stamp_offset_s", "serial", "delta", "why"),
    [
        (-(TIMEOUT_S + 0.01), 0, [1.0, 1.0, 1.0, 1.0], "stale"),
        (-0.01, 5, [1.0, 1.0, 1.0, 1.0], "reference 5"),
        (-0.01, 0, [1.0, np.nan, 1.0, 1.0], "finite"),
        (np.nan, 0, [1.0, 1.0, 1.0, 1.0], "stamp"),  # NaN compares false with any timeout
    ],
)
def test_a_bad_correction_is_dropped(model, start_reference, stamp_offset_s, serial, delta, why):
    controller = started(model, start_reference)
    now = 0.1
    state = state_on_reference(start_reference, 100)
    base = controller.command(now, state)
    out = controller.command(now, state, TorqueCorrection(np.array(delta), now + stamp_offset_s,
                                                          serial))
    assert not out.correction_used and why in out.correction_dropped
    np.testing.assert_array_equal(out.cmd.tau, base.cmd.tau)
    assert np.all(np.isfinite(out.cmd.tau))


def test_the_mpc_gets_the_state_in_the_reference_frame(model, start_reference):
    controller = controller_at(model, start_reference)
    q = start_reference.q[0].copy()
    q[1] += 0.05  # standing on a surface 5 cm up (a box, an unknown stone height)
    state = PlanarState(q, np.zeros(7), ALL_DOWN)
    controller.observe(0.0, state)
    assert controller.tracker.active.support_z_m == pytest.approx(0.05, abs=1e-6)
    active = controller.mpc_reference(0.1)
    assert active is controller.tracker.active and 0.1 - active.start_s == pytest.approx(0.1)
    # what the tracker state carries, shifted as the MPC runner does
    q_in_frame = in_reference_frame(state.q, active.support_z_m)
    assert q_in_frame[1] == pytest.approx(start_reference.q[0, 1], abs=1e-6)
    assert controller.mpc_reference(start_reference.takeoff_time_s + 0.01) is None  # flight
    assert controller.mpc_reference(start_reference.duration_s + 0.01) is None  # past its end


def test_a_start_with_the_front_feet_on_a_box_is_framed_on_the_rear_feet(model, start_reference):
    # the reference's standing pose pitched nose-up about the rear feet until the front feet are
    # 5 cm up, as on the paper's box: the jump takes off from the rear feet, whose stone is z = 0
    q = start_reference.q[0].copy()
    rear_before = model.foot_positions(q)[1]
    span_m = model.foot_positions(q)[0, 0] - rear_before[0]
    q[2] -= np.arcsin(0.05 / span_m)  # + pitch lowers the nose
    q[:2] += rear_before - model.foot_positions(q)[1]  # the rear feet back where they stood
    feet = model.foot_positions(q)
    assert feet[0, 1] - feet[1, 1] == pytest.approx(0.05, abs=2e-3)
    controller = controller_at(model, start_reference)
    controller.observe(0.0, PlanarState(q, np.zeros(7), ALL_DOWN))
    support_z_m = controller.tracker.active.support_z_m
    assert support_z_m == pytest.approx(feet[1, 1] - foot_collision_radius_m(), abs=1e-9)
    assert support_z_m == pytest.approx(0.0, abs=1e-3)  # the floor, not the box's 5 cm


def test_the_out_of_plane_laws_only_act_with_a_lateral_state(model, start_reference):
    controller = started(model, start_reference)
    plain = controller.command(0.1, state_on_reference(start_reference, 100))
    np.testing.assert_array_equal(plain.cmd.q[0:12:3], 0.0)  # hips held at 0
    np.testing.assert_array_equal(plain.cmd.tau[0:12:3], 0.0)
    turned = controller.command(0.1, state_on_reference(
        start_reference, 100, lateral=LateralState(0.0, 0.1, 0.0, 0.0, 0.0, 0.0)))
    difference = turned.cmd.tau - plain.cmd.tau
    # FR -, FL +: turn right (less a hair: the roll law cancels the yaw forces' own roll)
    assert difference[1] < -0.5 and difference[4] == pytest.approx(-difference[1], rel=0.01)
    assert difference[7] == pytest.approx(difference[1], rel=0.01)
    assert difference[10] == pytest.approx(difference[4], rel=0.01)
    # and the ground pushes the front feet right, the rear ones left (hip tau = -depth f_y)
    assert difference[0] > 0.0 and difference[3] > 0.0
    assert difference[6] < 0.0 and difference[9] < 0.0


def test_in_flight_the_hips_place_the_feet_back_on_their_line(model, start_reference):
    controller = started(model, start_reference)
    flight = int(np.argmin(start_reference.contact.any(axis=1)))
    assert not start_reference.contact[flight].any()
    t = float(start_reference.t[flight])
    controller.observe(t, state_on_reference(start_reference, flight, np.zeros(4, dtype=bool)))
    out = controller.command(t, state_on_reference(
        start_reference, flight, np.zeros(4, dtype=bool),
        lateral=LateralState(0.04, 0.0, 0.0, 0.0, 0.0, 0.0)))
    hips = out.cmd.q[0:12:3]
    assert np.all(hips < -0.05) and np.all(hips >= -0.2)  # 4 cm left: feet moved right


def test_a_state_that_is_not_finite_is_refused_and_the_fallback_stands(model, start_reference):
    with pytest.raises(StateError, match="q"):
        PlanarState(np.full(7, np.nan), np.zeros(7), ALL_DOWN)
    controller = started(model, start_reference)
    out = controller.fallback("no state")
    assert out.fault == "no state"
    assert np.all(np.isfinite(out.cmd.q)) and np.all(np.isfinite(out.cmd.tau))
    np.testing.assert_array_equal(out.cmd.q[:12], load_robot_config().stance_joint_angles_sdk())


def test_far_from_touchdown_a_swing_foot_follows_the_reference_on_the_trunk(model, start_reference):
    # The front pair swings (rear-leg push). A trunk pitch error alone, with the legs on their
    # reference joint angles: in the trunk's frame the feet are on target (no PD force); in the
    # world frame (world_frame_s 0, eq. (10) as written) the law would swing the legs against it.
    i = 350
    assert start_reference.time_to_touchdown_s[i, 0] > 0.2
    pitched = state_on_reference(start_reference, i)
    q = pitched.q.copy()
    q[2] += 0.2
    pitched = PlanarState(q, pitched.v, ALL_DOWN)
    trunk_frame = dataclasses.replace(load_controller_config(), swing_world_frame_s=0.1)
    world_frame = dataclasses.replace(trunk_frame, swing_world_frame_s=0.0)
    feedforward = start_reference.tau[i, :2] if trunk_frame.swing_reference_feedforward else 0.0
    taus = {}
    for name, config in (("trunk", trunk_frame), ("world", world_frame)):
        controller = controller_at(model, start_reference, config)
        controller.observe(0.0, state_on_reference(start_reference, 0))
        taus[name] = controller.command(i * 0.001, pitched).cmd.tau[[1, 2]]
    np.testing.assert_allclose(taus["trunk"], feedforward, atol=1e-6)
    assert np.max(np.abs(taus["world"] - feedforward)) > 1.0


def test_near_touchdown_the_swing_target_is_the_world_foothold(model, start_reference):
    # Within world_frame_s of the front pair's planned touchdown the target is eq. (10)'s.
    config = dataclasses.replace(load_controller_config(), swing_world_frame_s=0.1)
    i = len(start_reference.t) - 1
    assert start_reference.time_to_touchdown_s[i, 0] == 0.0 and not start_reference.contact[i, 0]
    q = start_reference.q[i].copy()
    q[2] += 0.2
    state = PlanarState(q, start_reference.dq[i].copy(), np.zeros(4, dtype=bool))
    outs = []
    for frame_s in (0.1, 0.0):
        controller = controller_at(model, start_reference,
                                   dataclasses.replace(config, swing_world_frame_s=frame_s))
        controller.observe(0.0, state_on_reference(start_reference, 0))
        outs.append(controller.command(i * 0.001, state).cmd.tau)
    np.testing.assert_allclose(outs[0], outs[1])


def test_a_landing_later_than_its_reference_lowers_the_swing_targets_up_to_the_cap(
        model, start_reference):
    # Past the reference's end (the front pair planned down, not yet measured down) and
    # late_reach_after_s more, the feet's world targets go down at late_reach_m_s up to
    # late_reach_max_m; before that nothing changes.
    held = dataclasses.replace(load_controller_config(), swing_late_reach_m_s=0.0)
    reach = dataclasses.replace(held, swing_late_reach_m_s=0.5, swing_late_reach_max_m=0.05,
                                swing_late_reach_after_s=0.02)
    end = len(start_reference.t) - 1
    airborne = np.zeros(4, dtype=bool)
    taus = {}
    for name, config in (("held", held), ("reach", reach)):
        controller = controller_at(model, start_reference, config)
        controller.observe(0.0, state_on_reference(start_reference, 0))
        taus[name] = [controller.command(end * 0.001 + late_s, state_on_reference(
            start_reference, end, airborne)).cmd.tau.copy() for late_s in (-0.01, 0.015, 0.04)]
    np.testing.assert_array_equal(taus["held"][0], taus["reach"][0])  # before the end
    np.testing.assert_array_equal(taus["held"][1], taus["reach"][1])  # within after_s of it
    assert np.max(np.abs(taus["reach"][2] - taus["held"][2])) > 0.1
    controller = controller_at(model, start_reference, reach)
    target = [0.3, -0.1, -0.1, -0.1]
    velocity = [1.0, -1.0, 1.0, -1.0]
    assert controller._late_reach(0.04, target, velocity) == (
        pytest.approx([0.3, -0.12, -0.1, -0.12]), pytest.approx([1.0, -1.5, 1.0, -1.5]))
    assert controller._late_reach(0.2, target, velocity) == (
        pytest.approx([0.3, -0.15, -0.1, -0.15]), pytest.approx(velocity))  # capped: held there
    assert target == [0.3, -0.1, -0.1, -0.1]  # the caller's lists stay as they were
