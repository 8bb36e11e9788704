"""The PD side's 1 kHz loop, one tick at a time, with a fake state source and LowStates.

Covered: damping while inactive; the stand-up ramp from the measured pose and the switch to
active; the latched estop; the watchdog (hold inside the timeout, trip past it, latched until
deactivated); position protection (armed once inside) and power protection (net ticks); old and
new jump references; the finite-command guarantee; events reported once per streak and
counted per tick; the tracker state of a tick; the u32 tick clock across its wrap.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from a1_robot.interfaces import LOOP_MODES
from a1_robot.joint_order import NUM_MOTORS, SDK_JOINT_NAMES
from a1_robot.jump_reference import JumpReference
from a1_robot.lowlevel import POS_STOP_F, LowCmd, LowState
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from a1_robot.static_stance import static_stance
from joint_pd_bridge.control_loop import (
    ACTIVE,
    ESTOPPED,
    INACTIVE,
    STANDING_UP,
    TICK_WRAP_US,
    TORQUE_MODES,
    TRIPPED,
    ControlLoop,
    LoopEvents,
    LoopSettings,
    TickClock,
)
from joint_pd_bridge.controller_config import load_controller_config
from joint_pd_bridge.jump_controller import ControlOutput, JumpController
from joint_pd_bridge.planar_state import PlanarState, StateError
from joint_pd_bridge.reference_tracker import TrackerPhase
from joint_pd_bridge.safety import joint_limits_sdk
from jump_planner.gait_library import GaitLibrary

GAITS = Path(__file__).resolve().parents[3] / "gaits"
KD = 2.0
MARGIN_RAD = 0.05
SETTINGS = LoopSettings(
    state_timeout_s=0.02,
    damping_kd_nm_s_per_rad=KD,
    position_protect_margin_rad=MARGIN_RAD,
    power_limit_w=1000.0,
    power_protect_ticks=5,
    stand_up_speed_rad_s=0.5,
    correction_timeout_s=0.1,
)
ROBOT = load_robot_config()
STANCE = ROBOT.stance_joint_angles_sdk()


class FakeSource:
    """A state source: ``state``, or ``None`` for "no trusted state"; counts its reads."""

    def __init__(self, state: PlanarState | None) -> None:
        self.state = state
        self.reads = 0

    def read(self, low_state: LowState) -> PlanarState:
        self.reads += 1
        if self.state is None:
            raise StateError("fake source: nothing to trust")
        return self.state


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def start_gait():
    return GaitLibrary.load(GAITS).interpolate(0.7, "start")


@pytest.fixture(scope="module")
def standing(start_gait):
    """The planar state standing at the start gait's first sample, all feet down."""
    return PlanarState(start_gait.q[0].copy(), np.zeros(7), np.ones(4, dtype=bool))


@pytest.fixture
def make_loop(model, standing):
    def make(state: PlanarState | str | None = "standing", settings=SETTINGS, clock=None):
        source = FakeSource(standing if isinstance(state, str) else state)
        controller = JumpController(model, ROBOT, load_controller_config(),
                                    settings.correction_timeout_s)
        loop = ControlLoop(controller, source, ROBOT, settings, clock)
        return loop, source
    return make


def low_state(t_s: float, q=None, dq=None, tau_est=None) -> LowState:
    state = LowState()
    state.tick = round(t_s * 1e6)
    state.q[:NUM_MOTORS] = STANCE if q is None else q
    if dq is not None:
        state.dq[:NUM_MOTORS] = dq
    if tau_est is not None:
        state.tau_est[:NUM_MOTORS] = tau_est
    return state


def reference(gait, nominal_start_s: float) -> JumpReference:
    """The gait placed on stone 0, as pd_node receives it."""
    return JumpReference.decode(*gait.placed(0, nominal_start_s, 0.0,
                                              distance_m=gait.distance_m).encode())


def assert_damping(cmd: LowCmd) -> None:
    np.testing.assert_array_equal(cmd.kp[:NUM_MOTORS], 0.0)
    np.testing.assert_array_equal(cmd.tau[:NUM_MOTORS], 0.0)
    np.testing.assert_array_equal(cmd.kd[:NUM_MOTORS], KD)
    np.testing.assert_array_equal(cmd.q[:NUM_MOTORS], POS_STOP_F)


def activated(make_loop, t_s: float = 1.0):
    """A loop activated at ``t_s`` from the stance (no ramp: active at once)."""
    loop, source = make_loop()
    loop.activate()
    out = loop.tick(low_state(t_s), t_s)
    assert out.mode == ACTIVE
    return loop, source


# ---- modes

def test_the_mode_constants_are_the_interface_modes():
    assert (INACTIVE, STANDING_UP, ACTIVE, ESTOPPED, TRIPPED) == LOOP_MODES
    assert TORQUE_MODES == ("standing_up", "active")


def test_an_inactive_loop_sends_damping_and_still_reads_the_state(make_loop, standing):
    loop, source = make_loop()
    out = loop.tick(low_state(0.5), 0.5)
    assert out.mode == INACTIVE and out.new_state
    assert_damping(out.cmd)
    assert source.reads == 1 and out.state is standing  # the estimate is live before arming
    assert out.control is None
    assert out.tracker.loop_mode == INACTIVE and out.tracker.state_valid
    assert out.now_s == pytest.approx(0.5) and out.tracker.stamp_s == out.now_s
    assert_damping(loop.damping_cmd())


def test_activation_waits_for_a_first_low_state(make_loop):
    loop, _ = make_loop()
    loop.activate()
    out = loop.tick(None, 0.0)
    assert out.mode == INACTIVE and not out.new_state
    assert_damping(out.cmd)
    out = loop.tick(low_state(0.001), 0.001)  # the pose is measured now: stand up from it
    assert out.mode == ACTIVE  # already at the stance: a zero-length ramp
    assert out.messages == ["activated: standing up over 0.00 s"]


def test_activation_ramps_from_the_measured_pose_to_the_stance(make_loop):
    start = STANCE.copy()
    start[1] = 0.5  # FR thigh: 0.3 rad from the stance
    start[2] = -2.6  # FR calf: 1.0 rad, the joint that moves most
    start[7] = 1.0  # RR thigh: 0.2 rad
    stance_tau = static_stance(STANCE, ROBOT.variant).joint_torques_nm_sdk
    kp, kd = ROBOT.standing_gains_sdk()
    loop, _ = make_loop()
    loop.activate()
    out = loop.tick(low_state(1.0, start), 1.0)
    assert out.mode == STANDING_UP
    assert out.messages == ["activated: standing up over 2.00 s"]  # 1.0 rad at 0.5 rad/s
    np.testing.assert_allclose(out.cmd.q[:NUM_MOTORS], start)
    np.testing.assert_allclose(out.cmd.tau[:NUM_MOTORS], 0.0)
    np.testing.assert_array_equal(out.cmd.kp[:NUM_MOTORS], kp)
    np.testing.assert_array_equal(out.cmd.kd[:NUM_MOTORS], kd)
    np.testing.assert_array_equal(out.cmd.dq[:NUM_MOTORS], 0.0)
    for t_s, blend in ((1.5, 0.5 - 0.5 * math.cos(math.pi / 4)), (2.0, 0.5)):
        out = loop.tick(low_state(t_s, start), t_s)
        assert out.mode == STANDING_UP
        np.testing.assert_allclose(out.cmd.q[:NUM_MOTORS], start + blend * (STANCE - start))
        np.testing.assert_allclose(out.cmd.tau[:NUM_MOTORS], blend * stance_tau)
    assert loop.tick(low_state(2.99, start), 2.99).mode == STANDING_UP
    out = loop.tick(low_state(3.001, start), 3.001)
    assert out.mode == ACTIVE
    np.testing.assert_allclose(out.cmd.q[:NUM_MOTORS], STANCE)
    np.testing.assert_allclose(out.cmd.tau[:NUM_MOTORS], stance_tau)
    out = loop.tick(low_state(3.002), 3.002)
    assert out.mode == ACTIVE and out.control is not None
    assert out.control.phase is TrackerPhase.WAITING  # no reference yet: the stance PD


def test_the_stand_up_ends_only_once_the_state_is_trusted(make_loop, standing):
    loop, source = make_loop(state=None)
    loop.activate()
    out = loop.tick(low_state(1.0), 1.0)
    assert out.mode == STANDING_UP  # ramp done, but nothing to trust
    assert any("no trusted state" in m for m in out.messages)
    assert loop.tick(low_state(1.5), 1.5).mode == STANDING_UP
    source.state = standing
    out = loop.tick(low_state(1.501), 1.501)
    assert out.mode == ACTIVE
    assert "trusted state again" in out.messages


def test_deactivate_from_active_damps_from_the_next_tick(make_loop):
    loop, _ = activated(make_loop)
    loop.deactivate()
    assert loop.mode == ACTIVE  # applied at the tick, not in the call
    out = loop.tick(low_state(1.001), 1.001)
    assert out.mode == INACTIVE and "deactivated: damping" in out.messages
    assert_damping(out.cmd)


# ---- estop

def test_estop_is_latched_through_deactivate_and_activate(make_loop):
    loop, _ = activated(make_loop)
    loop.estop()
    out = loop.tick(low_state(1.001), 1.001)
    assert out.mode == ESTOPPED
    assert_damping(out.cmd)
    assert any("estop" in m for m in out.messages)
    loop.deactivate()
    assert loop.tick(low_state(1.002), 1.002).mode == ESTOPPED
    loop.activate()
    out = loop.tick(low_state(1.003), 1.003)
    assert out.mode == ESTOPPED
    assert_damping(out.cmd)
    assert loop.events.ticks["estop"] == 1


def test_estop_while_inactive_is_latched_too(make_loop):
    loop, _ = make_loop()
    loop.tick(low_state(1.0), 1.0)
    loop.estop()
    assert loop.tick(low_state(1.001), 1.001).mode == ESTOPPED
    loop.activate()
    assert loop.tick(low_state(1.002), 1.002).mode == ESTOPPED


@pytest.mark.parametrize("then", ["activate", "deactivate"])
def test_an_estop_followed_by_another_transition_before_the_tick_still_stops(make_loop, then):
    loop, _ = make_loop()
    loop.tick(low_state(1.0), 1.0)
    if then == "deactivate":
        loop.activate()
        assert loop.tick(low_state(1.001), 1.001).mode == ACTIVE
    loop.estop()
    getattr(loop, then)()
    out = loop.tick(low_state(1.002), 1.002)
    assert out.mode == ESTOPPED


# ---- watchdog

def test_without_a_new_low_state_inside_the_timeout_the_previous_command_is_held(make_loop):
    loop, _ = activated(make_loop)
    previous = loop.tick(low_state(1.001), 1.001)
    out = loop.tick(None, 1.011)
    assert out.mode == ACTIVE and not out.new_state
    assert out.cmd is previous.cmd
    assert out.tracker is None and out.state is None
    assert out.now_s == previous.now_s  # the clock is the LowState's
    assert out.messages == ["no new LowState this tick: previous command held"]
    out = loop.tick(None, 1.020)  # 19 ms: still inside
    assert out.cmd is previous.cmd and out.messages == []
    assert loop.events.ticks["watchdog_hold"] == 2
    assert loop.events.streaks["watchdog_hold"] == 1


def test_the_watchdog_trips_past_the_timeout_and_latches_until_deactivated(make_loop):
    loop, _ = activated(make_loop)
    loop.tick(low_state(1.001), 1.001)
    out = loop.tick(None, 1.031)  # 30 ms > 20 ms
    assert out.mode == TRIPPED
    assert_damping(out.cmd)
    assert len(out.messages) == 1 and "watchdog" in out.messages[0]
    assert "30 ms" in out.messages[0] and "20 ms" in out.messages[0]
    out = loop.tick(low_state(1.040), 1.040)  # the state is back: still latched
    assert out.mode == TRIPPED
    assert_damping(out.cmd)
    loop.activate()  # only deactivate resets a trip
    assert loop.tick(low_state(1.041), 1.041).mode == TRIPPED
    loop.deactivate()
    assert loop.tick(low_state(1.042), 1.042).mode == INACTIVE
    loop.activate()
    assert loop.tick(low_state(1.043), 1.043).mode == ACTIVE


def test_the_watchdog_trips_while_standing_up(make_loop):
    start = STANCE.copy()
    start[2] = -2.0
    loop, _ = make_loop()
    loop.activate()
    assert loop.tick(low_state(1.0, start), 1.0).mode == STANDING_UP
    out = loop.tick(None, 1.05)
    assert out.mode == TRIPPED
    assert_damping(out.cmd)


def test_without_low_states_an_inactive_loop_damps_and_does_not_trip(make_loop):
    loop, _ = make_loop()
    out = loop.tick(None, 0.0)  # none ever
    assert out.mode == INACTIVE
    assert_damping(out.cmd)
    loop.tick(low_state(1.0), 1.0)
    out = loop.tick(None, 5.0)
    assert out.mode == INACTIVE and out.messages == []
    assert_damping(out.cmd)
    assert "watchdog" not in loop.events.ticks


def test_the_watchdog_hold_ends_with_the_next_low_state(make_loop):
    loop, _ = activated(make_loop)
    loop.tick(None, 1.005)
    loop.tick(low_state(1.006), 1.006)
    out = loop.tick(None, 1.007)  # a new streak
    assert out.messages == ["no new LowState this tick: previous command held"]
    assert loop.events.streaks["watchdog_hold"] == 2


# ---- safety checks

def test_position_protection_arms_only_once_inside_and_then_trips_outside(make_loop):
    lower, _ = joint_limits_sdk()
    beyond = STANCE.copy()
    beyond[2] = lower[2] + 0.5 * MARGIN_RAD  # FR calf inside the margin: on its stop
    loop, _ = make_loop()
    loop.activate()
    assert loop.tick(low_state(1.0, beyond), 1.0).mode == STANDING_UP  # not armed yet
    assert loop.tick(low_state(1.1, beyond), 1.1).mode == STANDING_UP
    assert loop.tick(low_state(1.2), 1.2).mode == STANDING_UP  # inside: armed
    out = loop.tick(low_state(1.3, beyond), 1.3)
    assert out.mode == TRIPPED
    assert_damping(out.cmd)
    assert len(out.messages) == 1
    assert "position protection" in out.messages[0] and SDK_JOINT_NAMES[2] in out.messages[0]
    assert loop.tick(low_state(1.4), 1.4).mode == TRIPPED  # latched


def test_position_protection_is_disarmed_by_a_new_activation(make_loop):
    lower, _ = joint_limits_sdk()
    beyond = STANCE.copy()
    beyond[2] = lower[2]
    loop, _ = activated(make_loop)  # armed at the stance
    loop.deactivate()
    loop.tick(low_state(1.001, beyond), 1.001)  # inactive: not checked
    loop.activate()
    assert loop.tick(low_state(1.002, beyond), 1.002).mode == STANDING_UP


def test_position_protection_is_not_checked_while_inactive(make_loop):
    lower, _ = joint_limits_sdk()
    beyond = STANCE.copy()
    beyond[2] = lower[2] - 0.2
    loop, _ = make_loop()
    loop.tick(low_state(1.0), 1.0)
    out = loop.tick(low_state(1.001, beyond), 1.001)
    assert out.mode == INACTIVE and out.messages == []


def test_power_protection_trips_after_more_than_the_ticks_over_the_limit(make_loop):
    loop, _ = activated(make_loop)
    t = 1.0
    for _ in range(5):  # 12 x 10 N m x 10 rad/s = 1200 W > 1000 W
        t += 0.001
        assert loop.tick(low_state(t, dq=10.0, tau_est=10.0), t).mode == ACTIVE
    out = loop.tick(low_state(t + 0.001, dq=10.0, tau_est=10.0), t + 0.001)
    assert out.mode == TRIPPED
    assert_damping(out.cmd)
    assert any("power protection" in m for m in out.messages)


def test_power_protection_counts_net_ticks(make_loop):
    loop, _ = activated(make_loop)
    t = 1.0
    pattern = [True] * 3 + [False] * 2 + [True] * 4  # net count: 3, 1, then up to 5
    for over in pattern:
        t += 0.001
        state = low_state(t, dq=10.0 if over else 1.0, tau_est=10.0)
        assert loop.tick(state, t).mode == ACTIVE
    t += 0.001
    assert loop.tick(low_state(t, dq=10.0, tau_est=10.0), t).mode == TRIPPED  # 6 > 5


# ---- references

def test_a_reference_planned_before_activation_is_refused_and_a_later_one_queued_once(
    make_loop, start_gait
):
    loop, _ = activated(make_loop, t_s=1.0)
    old = reference(start_gait, nominal_start_s=0.5)
    out = loop.tick(low_state(1.001), 1.001, reference=old)
    assert len(out.messages) == 1
    assert "refused" in out.messages[0] and "before this activation" in out.messages[0]
    assert loop.references_received == 0 and loop.controller.tracker.pending == 0
    out = loop.tick(low_state(1.002), 1.002, reference=old)  # the same one again
    assert out.messages == [] and loop.events.ticks["old_reference"] == 1
    new = reference(start_gait, nominal_start_s=1.5)
    for t_s in (1.003, 1.004, 1.005):
        out = loop.tick(low_state(t_s), t_s, reference=new)
    assert loop.references_received == 1 and loop.controller.tracker.pending == 1
    assert out.tracker.segments_received == 1 and out.tracker.pending_segments == 1
    assert out.tracker.phase == "waiting" and out.tracker.serial == -1


def test_a_re_planned_copy_replaces_the_queued_reference_and_says_so(make_loop, start_gait):
    loop, _ = activated(make_loop, t_s=1.0)
    loop.tick(low_state(1.001), 1.001, reference=reference(start_gait, nominal_start_s=1.5))
    copy = reference(start_gait, nominal_start_s=1.5)  # same key and start: the planner's copy
    out = loop.tick(low_state(1.002), 1.002, reference=copy)
    assert any("queued start reference from stone 0 replaced" in m for m in out.messages)
    assert loop.controller.tracker.pending == 1 and out.tracker.segments_received == 2


def test_a_reference_is_not_taken_before_the_loop_is_active(make_loop, start_gait):
    loop, _ = make_loop()
    loop.tick(low_state(1.0), 1.0, reference=reference(start_gait, 2.0))
    assert loop.references_received == 0


def test_a_queued_start_reference_starts_at_its_nominal_time_and_shows_in_the_tracker_state(
    make_loop, start_gait
):
    loop, _ = activated(make_loop, t_s=1.0)
    start = reference(start_gait, nominal_start_s=1.01)
    out = loop.tick(low_state(1.005), 1.005, reference=start)
    assert out.tracker.serial == -1 and out.tracker.kind == "start"
    out = loop.tick(low_state(1.010), 1.010, reference=start)
    assert any("run starts" in m for m in out.messages)
    tracker = out.tracker
    assert tracker.phase == "jumping" and tracker.serial == 0 and tracker.jump_index == 0
    assert tracker.nominal_start_s == pytest.approx(1.01)
    assert tracker.time_in_segment_s == pytest.approx(0.0, abs=1e-9)
    assert tracker.takeoff_time_s == pytest.approx(start.takeoff_time_s)
    assert tracker.mpc_active and tracker.contact_front and tracker.contact_rear
    assert tracker.pending_segments == 0 and tracker.segments_received == 1
    np.testing.assert_array_equal(out.control.contact_legs, [True, True])
    out = loop.tick(low_state(1.110), 1.110, reference=start)
    assert out.tracker.time_in_segment_s == pytest.approx(0.1)
    assert out.tracker.support_z_m == pytest.approx(tracker.support_z_m)


def test_an_untrusted_state_while_active_means_the_stance_fallback(make_loop):
    loop, source = activated(make_loop)
    source.state = None
    out = loop.tick(low_state(1.001), 1.001)
    assert out.mode == ACTIVE and out.state is None
    assert out.control.fault == "no trusted state"
    np.testing.assert_allclose(out.cmd.q[:NUM_MOTORS], STANCE)
    assert not out.tracker.state_valid and not out.tracker.mpc_active
    np.testing.assert_array_equal(out.tracker.q, 0.0)
    assert any("stance PD until the state is trusted again" in m for m in out.messages)


# ---- the finite-command guarantee

def nan_command(*args, **kwargs) -> ControlOutput:
    cmd = LowCmd()
    cmd.q[:NUM_MOTORS] = STANCE
    cmd.kp[:NUM_MOTORS] = 100.0
    cmd.tau[:NUM_MOTORS] = 1.0
    cmd.tau[5] = np.nan
    return ControlOutput(cmd, TrackerPhase.WAITING, np.zeros(2, dtype=bool))


def test_a_non_finite_command_never_leaves_the_tick(make_loop, monkeypatch):
    loop, _ = activated(make_loop)
    monkeypatch.setattr(loop.controller, "command", nan_command)
    out = loop.tick(low_state(1.001), 1.001)
    assert out.mode == ACTIVE
    assert_damping(out.cmd)
    assert any("non-finite" in m for m in out.messages)
    out = loop.tick(low_state(1.002), 1.002)
    assert_damping(out.cmd)
    assert not any("non-finite" in m for m in out.messages)  # once per streak
    assert loop.events.ticks["non_finite_cmd"] == 2  # every tick counted
    held = loop.tick(None, 1.003)  # the command held by the watchdog is the damping one
    assert_damping(held.cmd)


# ---- events

def test_events_are_reported_once_per_streak_and_counted_per_tick(make_loop, standing):
    loop, source = make_loop(state=None)
    messages = [loop.tick(low_state(1.0 + 0.001 * i), 1.0 + 0.001 * i).messages
                for i in range(3)]
    assert [len(m) for m in messages] == [1, 0, 0]
    assert "no trusted state: fake source: nothing to trust" in messages[0]
    source.state = standing
    assert loop.tick(low_state(1.003), 1.003).messages == ["trusted state again"]
    assert loop.tick(low_state(1.004), 1.004).messages == []
    source.state = None
    assert len(loop.tick(low_state(1.005), 1.005).messages) == 1
    assert loop.events.ticks["state_invalid"] == 4
    assert loop.events.streaks["state_invalid"] == 2


def test_loop_events_hold_and_clear():
    events, out = LoopEvents(), []
    events.hold("x", "x began", out)
    events.hold("x", "x began", out)
    events.clear("x", "x ended", out)
    events.clear("x", "x ended", out)  # not holding: nothing
    events.hold("x", "x began", out)
    assert out == ["x began", "x ended", "x began"]
    assert events.ticks == {"x": 3} and events.streaks == {"x": 2}
    events.clear("y", "never held", out)
    assert out[-1] == "x began"


def test_a_second_watchdog_trip_after_a_reset_is_reported_again(make_loop):
    loop, _ = activated(make_loop)
    assert loop.tick(None, 1.05).mode == TRIPPED
    loop.deactivate()
    loop.tick(low_state(1.06), 1.06)
    loop.activate()
    assert loop.tick(low_state(1.07), 1.07).mode == ACTIVE
    out = loop.tick(None, 1.2)
    assert out.mode == TRIPPED
    assert any("watchdog" in m for m in out.messages)
    assert loop.events.streaks["watchdog"] == 2


def test_a_second_refused_reference_is_reported_again(make_loop, start_gait):
    loop, _ = activated(make_loop, t_s=1.0)
    loop.tick(low_state(1.001), 1.001, reference=reference(start_gait, 0.5))
    loop.tick(low_state(1.002), 1.002)
    out = loop.tick(low_state(1.003), 1.003, reference=reference(start_gait, 0.6))
    assert any("refused" in m for m in out.messages)


def test_a_second_non_finite_streak_is_reported_again(make_loop, monkeypatch):
    loop, _ = activated(make_loop)
    finite_command = loop.controller.command
    monkeypatch.setattr(loop.controller, "command", nan_command)
    loop.tick(low_state(1.001), 1.001)
    monkeypatch.setattr(loop.controller, "command", finite_command)
    assert loop.tick(low_state(1.002), 1.002).messages == []
    monkeypatch.setattr(loop.controller, "command", nan_command)
    out = loop.tick(low_state(1.003), 1.003)
    assert any("non-finite" in m for m in out.messages)


# ---- clock

def test_the_tick_clock_starts_at_the_tick_itself_by_default():
    clock = TickClock()
    assert clock.time_s(1_500_000) == pytest.approx(1.5)
    assert clock.time_s(1_501_000) == pytest.approx(1.501)


def test_the_tick_clock_unwraps_the_u32_tick():
    clock = TickClock()
    first = clock.time_s(TICK_WRAP_US - 1000)
    assert clock.time_s(500) - first == pytest.approx(1500e-6)  # across 2**32
    assert clock.time_s(2500) - first == pytest.approx(3500e-6)
    assert TICK_WRAP_US == 2**32


def test_the_tick_clock_offsets_to_its_origin_read_at_the_first_tick():
    reads = []
    clock = TickClock(origin=lambda: reads.append(1) or 100.0)
    assert reads == []  # not at construction: at the first tick
    assert clock.time_s(7_000_000) == pytest.approx(100.0)
    assert clock.time_s(7_250_000) == pytest.approx(100.25)
    assert reads == [1]


def test_a_repeated_or_slightly_older_tick_is_no_new_time():
    clock = TickClock()
    assert clock.time_s(5000) == pytest.approx(0.005)
    assert clock.time_s(5000) is None  # the same state again
    assert clock.time_s(4000) is None  # an old or reordered datagram, not a wrap
    assert clock.time_s(6000) == pytest.approx(0.006)


def test_a_restarted_motion_controller_keeps_robot_time_monotonic():
    clock = TickClock()
    clock.time_s(50_000_000)
    assert clock.time_s(1000) == pytest.approx(50.001)  # the tick restarted from ~0
    assert clock.time_s(2000) == pytest.approx(50.002)
    assert clock.restarts == 1


def test_the_loop_refuses_a_low_state_whose_tick_went_backwards(make_loop):
    loop, _ = make_loop()
    first = low_state(0.0)
    first.tick = 5000
    old = low_state(0.0)
    old.tick = 4000
    loop.tick(first, 0.0)
    out = loop.tick(old, 0.001)
    assert not out.new_state and out.now_s == pytest.approx(0.005)
    assert loop.last_low_state is first
    assert any("did not advance" in m for m in out.messages)


def test_the_loop_clock_runs_through_the_tick_wrap(make_loop):
    loop, _ = make_loop()
    before = low_state(0.0)
    before.tick = TICK_WRAP_US - 400
    after = low_state(0.0)
    after.tick = 600
    a = loop.tick(before, 0.0)
    b = loop.tick(after, 0.001)
    assert b.now_s - a.now_s == pytest.approx(0.001)
    assert b.tracker.stamp_s == b.now_s == loop.now_s
    assert loop.last_low_state is after


# ---- settings

def test_loop_settings_come_from_pd_node_parameters():
    params = {"state_timeout_s": 0.02, "damping_kd_nm_s_per_rad": 2, "position_protect_margin_rad":
              -0.15, "power_limit_w": 3000, "power_protect_ticks": 5.0,
              "stand_up_speed_rad_s": 0.5, "dtau_timeout_s": 0.1, "unrelated": "x"}
    settings = LoopSettings.from_params(params)
    assert settings == LoopSettings(0.02, 2.0, -0.15, 3000.0, 5, 0.5, 0.1)
    assert isinstance(settings.power_protect_ticks, int)
    assert isinstance(settings.damping_kd_nm_s_per_rad, float)


# ---- the review's cases: requests resolved against the mode at the tick, no stale torque

def test_activate_then_deactivate_before_the_first_low_state_stays_inactive(make_loop):
    loop, _ = make_loop()
    loop.tick(None, 0.0)  # configured, no LowState yet
    loop.activate()
    assert loop.tick(None, 0.001).mode == "inactive"  # no pose to stand up from: waits
    loop.deactivate()
    for i in range(5):
        out = loop.tick(low_state(0.01 + 0.001 * i), 0.01 + 0.001 * i)
        assert out.mode == "inactive"
        assert_damping(out.cmd)


def test_deactivate_then_activate_before_a_tick_stands_up(make_loop):
    loop, _ = activated(make_loop)
    loop.deactivate()
    loop.activate()  # the latest request wins: the lifecycle ends active
    out = loop.tick(low_state(1.5), 1.5)
    assert out.mode in ("standing_up", "active")


def test_an_estop_on_a_tick_without_a_low_state_damps_at_once(make_loop):
    loop, _ = activated(make_loop)
    out = loop.tick(low_state(1.2), 1.2)
    assert out.mode == "active" and np.any(out.cmd.kp[:NUM_MOTORS] > 0)
    loop.estop()
    out = loop.tick(None, 1.2005)  # inside the watchdog's timeout: the estop still damps
    assert out.mode == "estopped"
    assert_damping(out.cmd)


def test_a_non_finite_low_state_does_not_feed_the_watchdog(make_loop):
    loop, _ = activated(make_loop)
    loop.tick(low_state(1.2), 1.2)
    for i in range(1, 40):
        bad = low_state(1.2 + 0.001 * i)
        bad.q[4] = np.nan
        out = loop.tick(bad, 1.2 + 0.001 * i)
        assert not out.new_state
    assert out.mode == "tripped"  # 39 ms without a valid LowState > 20 ms
    assert_damping(out.cmd)
    assert loop.events.streaks["bad_low_state"] == 1


def test_an_external_trip_damps_the_next_command(make_loop):
    loop, _ = activated(make_loop)
    loop.tick(low_state(1.2), 1.2)
    messages = loop.trip("command refused by the encoder: tau out of range")
    assert messages and "damping" in messages[0]
    out = loop.tick(None, 1.2005)
    assert out.mode == "tripped"
    assert_damping(out.cmd)
