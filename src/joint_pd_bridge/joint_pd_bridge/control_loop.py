"""The 1 kHz control loop of the PD side: one tick from LowState to LowCmd (no rclpy).

pd_node runs :meth:`ControlLoop.tick` every 1 ms on the newest LowState from the UDP client; the
lockstep harness runs the same object after every MuJoCo step. One tick:

1. **Clock**: robot time is the LowState's ``tick`` (us, unwrapped past 2^32 by
   :class:`TickClock`), so when the loop runs slow the graph's time slows with it; a LowState
   whose tick did not advance, or with a non-finite joint or IMU value, is no state (it does
   not feed the watchdog).
2. **Watchdog**: no new valid LowState for ``state_timeout_s`` of the caller's wall clock while
   commanding torque trips the loop into damping (latched until deactivated); without a new
   LowState but inside the timeout the previous command is sent again.
3. **State**: the state source (the state estimator, or ground truth in comparison runs) reads
   every LowState in every mode, so the estimate is live before the robot is armed.
4. **Safety**: position and power protection (:mod:`joint_pd_bridge.safety`) while torque is
   commanded: a trip means damping, latched until deactivated.
5. **Mode** (:data:`a1_robot.interfaces.LOOP_MODES`):

   - ``inactive``, ``estopped``, ``tripped``: :func:`~joint_pd_bridge.safety.damping_lowcmd`;
   - ``standing_up``: joint targets ramp (cosine) from the pose measured at activation to the
     stance of ``config/robot.yaml`` at ``stand_up_speed_rad_s`` on the joint that moves most,
     the gravity feed-forward ramping in with them; then ``active``, once the state is trusted;
   - ``active``: the newest jump reference is queued if it is new (one planned before this
     activation is refused: each activation starts a new run, with a new reference
     tracker), the jump controller observes the state (touchdowns) and commands with the
     newest MPC correction; a state it cannot trust means the controller's fallback (stance
     PD) for that tick.

6. The command is checked finite before it is returned (damping otherwise).

Every safety condition is an :class:`LoopEvents` entry: its message is returned once per streak
(the caller logs it), and every tick of it is counted (``/diagnostics``).

The tick returns a :class:`LoopOutput` with the :class:`a1_robot.interfaces.TrackerState` of the
tick: the MPC's input and the planner's release clock, built here once for the node and the
harness alike.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from a1_robot.interfaces import LOOP_MODES, PayloadEstimate, TrackerState
from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS
from a1_robot.jump_reference import JumpReference
from a1_robot.lowlevel import LowCmd, LowState
from a1_robot.robot_config import RobotConfig
from a1_robot.static_stance import static_stance
from joint_pd_bridge.estimated_state import expected_pair_contact
from joint_pd_bridge.jump_controller import ControlOutput, JumpController, TorqueCorrection
from joint_pd_bridge.payload_estimate import PayloadWeigher
from joint_pd_bridge.planar_state import (
    FRONT_LEGS_SDK,
    REAR_LEGS_SDK,
    PlanarState,
    PlanarStateSource,
    StateError,
)
from joint_pd_bridge.reference_tracker import TrackerPhase
from joint_pd_bridge.safety import (
    PositionProtect,
    PowerProtect,
    damping_lowcmd,
    low_state_is_finite,
    lowcmd_is_finite,
)

TICK_WRAP_US = 2**32
"""The LowState tick is a u32 of microseconds: it wraps every 71.6 minutes."""
TICK_RESTART_US = 1_000_000
"""A tick this much older than the last one or more is a restarted motion controller, not a
late datagram."""
TICK_RESTART_STEP_US = 1000
"""Robot time's step over such a restart (one 1 kHz period)."""

INACTIVE, STANDING_UP, ACTIVE, ESTOPPED, TRIPPED = LOOP_MODES
"""The loop's modes (their meaning: :data:`a1_robot.interfaces.LOOP_MODES`)."""
TORQUE_MODES = (STANDING_UP, ACTIVE)
"""Modes that command torque; the safety checks trip only these."""


@dataclass(frozen=True)
class LoopSettings:
    """The loop's safety and stand-up settings (``config/pd_node.yaml``; SI units).

    Attributes:
        state_timeout_s: no valid LowState this long (wall clock) -> damping.
        damping_kd_nm_s_per_rad: the damping command's velocity gain.
        position_protect_margin_rad: PositionProtect's margin inside the joint ranges.
        power_limit_w: PowerProtect's limit on ``sum |tauEst dq|``.
        power_protect_ticks: ticks over the limit (net) that trip PowerProtect.
        stand_up_speed_rad_s: speed of the joint that moves most while standing up.
        correction_timeout_s: an MPC correction older than this is dropped.
    """

    state_timeout_s: float
    damping_kd_nm_s_per_rad: float
    position_protect_margin_rad: float
    power_limit_w: float
    power_protect_ticks: int
    stand_up_speed_rad_s: float
    correction_timeout_s: float

    @classmethod
    def from_params(cls, params: Mapping[str, object]) -> LoopSettings:
        """Take the fields from pd_node's parameters (same names; ``dtau_timeout_s``)."""
        return cls(
            state_timeout_s=float(params["state_timeout_s"]),
            damping_kd_nm_s_per_rad=float(params["damping_kd_nm_s_per_rad"]),
            position_protect_margin_rad=float(params["position_protect_margin_rad"]),
            power_limit_w=float(params["power_limit_w"]),
            power_protect_ticks=int(params["power_protect_ticks"]),
            stand_up_speed_rad_s=float(params["stand_up_speed_rad_s"]),
            correction_timeout_s=float(params["dtau_timeout_s"]),
        )


class TickClock:
    """Robot time from the LowState tick: unwrapped, plus an offset fixed at the first tick.

    Args:
        origin: returns the robot time to give the first tick seen (the ROS clock on hardware,
            read when that tick arrives); ``None``: the tick itself, as in the simulator, whose
            tick is simulated time.
    """

    def __init__(self, origin: Callable[[], float] | None = None) -> None:
        self._origin = origin
        self._offset_s = 0.0
        self._last_tick: int | None = None
        self._unwrapped_us = 0
        self.restarts = 0
        """Times the tick went back by more than :data:`TICK_RESTART_US` (a restarted motion
        controller): robot time then goes on from where it was."""

    @property
    def offset_s(self) -> float:
        """Robot time minus the tick's time in s (0 in the simulator)."""
        return self._offset_s

    def time_s(self, tick_us: int) -> float | None:
        """Return the robot time of ``tick_us``, or ``None`` for a tick that did not advance.

        A step forward of less than half the u32 range is time passing (across a wrap too); a
        repeated tick, or one a little older than the last (an old or reordered datagram), is
        no new state; one far older is a restarted motion controller: robot time goes on
        monotonic, one period later.
        """
        tick = int(tick_us) % TICK_WRAP_US
        if self._last_tick is None:
            self._unwrapped_us = tick
            if self._origin is not None:
                self._offset_s = self._origin() - tick * 1e-6
        else:
            step = (tick - self._last_tick) % TICK_WRAP_US
            if step == 0:
                return None
            if step >= TICK_WRAP_US // 2:
                if TICK_WRAP_US - step <= TICK_RESTART_US:
                    return None
                self.restarts += 1
                step = TICK_RESTART_STEP_US
            self._unwrapped_us += step
        self._last_tick = tick
        return self._unwrapped_us * 1e-6 + self._offset_s


@dataclass
class LoopEvents:
    """Conditions of the loop: each logged once per streak, every tick counted.

    ``ticks[name]`` counts the ticks a condition held, ``streaks[name]`` how often it began. A
    condition (:meth:`hold`) lasts until :meth:`clear`; a one-off event (:meth:`occur`) is a
    streak of one tick.
    """

    ticks: dict[str, int] = field(default_factory=dict)
    streaks: dict[str, int] = field(default_factory=dict)
    _active: set[str] = field(default_factory=set)

    def hold(self, name: str, message: str, out: list[str]) -> None:
        """Condition ``name`` holds this tick; ``message`` goes to ``out`` if it just began."""
        self.ticks[name] = self.ticks.get(name, 0) + 1
        if name not in self._active:
            self._active.add(name)
            self.streaks[name] = self.streaks.get(name, 0) + 1
            out.append(message)

    def occur(self, name: str, message: str, out: list[str]) -> None:
        """A one-off event (a trip, an estop, a refused reference): counted, always reported."""
        self.ticks[name] = self.ticks.get(name, 0) + 1
        self.streaks[name] = self.streaks.get(name, 0) + 1
        out.append(message)

    def count(self, name: str) -> None:
        """A routine condition held this tick: counted, never reported."""
        self.ticks[name] = self.ticks.get(name, 0) + 1

    def clear(self, name: str, message: str | None, out: list[str]) -> None:
        """Condition ``name`` no longer holds; ``message`` (if any) goes to ``out`` if it did."""
        if name in self._active:
            self._active.discard(name)
            if message is not None:
                out.append(message)


@dataclass(frozen=True)
class LoopOutput:
    """One tick's result.

    Attributes:
        cmd: the LowCmd to send (always finite).
        mode: the loop's mode after the tick.
        now_s: robot time of the tick's LowState (the previous one's without a new LowState).
        new_state: whether a new valid LowState was read this tick.
        state: the planar state read this tick (``None``: none, or none trusted).
        tracker: the tick's tracker state (``None`` without a new LowState).
        control: the jump controller's output (``None`` outside ``active``).
        messages: events to log (each condition once per streak).
        payload: the standing robot's weighing when one is due this tick
            (:mod:`joint_pd_bridge.payload_estimate`), else ``None``.
    """

    cmd: LowCmd
    mode: str
    now_s: float
    new_state: bool
    state: PlanarState | None
    tracker: TrackerState | None
    control: ControlOutput | None
    messages: list[str]
    payload: PayloadEstimate | None = None


class ControlLoop:
    """The PD side's loop for one robot and one run (module docstring). Not thread-safe.

    Args:
        controller: the jump controller (its tracker follows the run's jump references).
        state_source: reads the planar state from each LowState.
        robot: the robot config (stance, standing gains).
        settings: safety and stand-up settings.
        clock: robot time from the tick (default: the tick itself).
    """

    def __init__(
        self,
        controller: JumpController,
        state_source: PlanarStateSource,
        robot: RobotConfig,
        settings: LoopSettings,
        clock: TickClock | None = None,
    ) -> None:
        self.controller = controller
        self.state_source = state_source
        self.settings = settings
        self.clock = TickClock() if clock is None else clock
        self.events = LoopEvents()
        self.mode = INACTIVE
        self._damping = damping_lowcmd(settings.damping_kd_nm_s_per_rad)
        self._position_protect = PositionProtect(settings.position_protect_margin_rad)
        self._power_protect = PowerProtect(settings.power_limit_w, settings.power_protect_ticks)
        self._stance_q = robot.stance_joint_angles_sdk()
        self._stance_kp, self._stance_kd = robot.standing_gains_sdk()
        self._stance_tau = static_stance(self._stance_q, robot.variant).joint_torques_nm_sdk
        self._last_cmd = self._damping
        self._last_state: LowState | None = None
        self._last_state_wall_s: float | None = None
        self._now_s = -math.inf
        self._requested: str | None = None
        """The latest lifecycle request not yet acted on (``active`` or ``inactive``)."""
        self._estop_requested = False
        self._activated_at_s = math.inf
        self._stand_up_from: np.ndarray | None = None
        self._stand_up_start_s = 0.0
        self._stand_up_duration_s = 0.0
        self._state_trusted = False
        self._last_reference: JumpReference | None = None
        self.references_received = 0
        """References queued on the controller's tracker since the activation (this run)."""
        self.weigher = PayloadWeigher(controller.model, controller.config.payload_weighing)

    # ---- transitions (the lifecycle's, and the estop)
    def activate(self) -> None:
        """Stand up from the measured pose at a next tick, then follow the references.

        Requests are resolved at the next tick against the mode then, the latest one winning:
        an activate and a deactivate before the same tick leave the loop inactive.
        """
        self._requested = ACTIVE

    def deactivate(self) -> None:
        """Damping from the next tick; a tripped loop is reset (not an estopped one)."""
        self._requested = INACTIVE

    def estop(self) -> None:
        """Damping from the next tick, latched: only a new loop (reconfigure) leaves it.

        No request before or after it overrides it.
        """
        self._estop_requested = True

    def trip(self, why: str) -> list[str]:
        """Damping from the next command on, latched until deactivated; returns what to log.

        For a fault found outside the tick, e.g. a command the encoder refused.
        """
        messages: list[str] = []
        if self.mode != ESTOPPED:
            self._trip(why, "external_trip", messages)
        self._last_cmd = self._damping
        return messages

    def damping_cmd(self) -> LowCmd:
        """The damping command of these settings (what the node sends when it stops)."""
        return self._damping

    def expected_contact(self) -> tuple[bool, bool]:
        """The reference's ``(front, rear)`` stance expectation now, for the state estimator."""
        return expected_pair_contact(self.controller.tracker, self._now_s)

    @property
    def now_s(self) -> float:
        """Robot time of the last LowState read."""
        return self._now_s

    @property
    def last_low_state(self) -> LowState | None:
        """The last valid LowState read."""
        return self._last_state

    # ---- the tick
    def tick(
        self,
        low_state: LowState | None,
        wall_s: float,
        reference: JumpReference | None = None,
        correction: TorqueCorrection | None = None,
    ) -> LoopOutput:
        """Run one tick (module docstring); never raises for bad input, never returns NaN.

        Args:
            low_state: the newest LowState since the last tick (``None``: none arrived).
            wall_s: the caller's monotonic clock, for the watchdog (the harness: robot time).
            reference: the newest jump reference received (queued once, when new).
            correction: the newest MPC correction received.
        """
        messages: list[str] = []
        if low_state is None:
            self._apply_pending(messages)
            return self._without_state(wall_s, messages)
        if not low_state_is_finite(low_state):
            self.events.hold("bad_low_state", "LowState refused: a non-finite joint or IMU "
                             "value", messages)
            self._apply_pending(messages)
            return self._without_state(wall_s, messages)
        self.events.clear("bad_low_state", None, messages)
        now_s = self.clock.time_s(low_state.tick)
        if now_s is None:
            self.events.hold("old_tick", f"LowState refused: tick {low_state.tick} did not "
                             "advance", messages)
            self._apply_pending(messages)
            return self._without_state(wall_s, messages)
        self.events.clear("old_tick", None, messages)
        self._now_s = now_s
        self._last_state = low_state
        self._last_state_wall_s = wall_s
        self.events.clear("watchdog_hold", None, messages)
        self._apply_pending(messages)
        state = self._read_state(low_state, messages)
        self._state_trusted = state is not None
        if self.mode in TORQUE_MODES:
            self._check_safety(low_state, messages)
        control: ControlOutput | None = None
        if self.mode == STANDING_UP:
            cmd = self._stand_up_cmd(now_s)
        elif self.mode == ACTIVE:
            control = self._active_cmd(now_s, state, reference, correction, messages)
            cmd = control.cmd
        else:
            cmd = self._damping
        if not lowcmd_is_finite(cmd):
            self.events.hold("non_finite_cmd", "a non-finite command was replaced by damping",
                             messages)
            cmd = self._damping
        else:
            self.events.clear("non_finite_cmd", None, messages)
        self._last_cmd = cmd
        tracker = self._tracker_state(now_s, state, control)
        return LoopOutput(cmd, self.mode, now_s, True, state, tracker, control, messages,
                          self._weigh(now_s, state, low_state, tracker))

    def _weigh(self, now_s: float, state: PlanarState | None, low_state: LowState,
               tracker: TrackerState) -> PayloadEstimate | None:
        """The weigher's sample: while following no jump, standing on every foot."""
        if self.mode != ACTIVE or state is None or tracker.serial >= 0:
            self.weigher.reset()
            return None
        return self.weigher.add(now_s, state.q, state.v, low_state.tau_est,
                                all(state.foot_contact.tolist()))

    def _apply_pending(self, messages: list[str]) -> None:
        """Act on the estop and the latest lifecycle request (see :meth:`activate`)."""
        if self._estop_requested and self.mode != ESTOPPED:
            self.events.occur("estop", "estop: damping, latched until reconfigured", messages)
            self.mode = ESTOPPED
        if self.mode == ESTOPPED or self._requested is None:
            return
        if self._requested == INACTIVE:
            self._requested = None
            if self.mode in (STANDING_UP, ACTIVE, TRIPPED):
                self._position_protect.reset()
                self._power_protect.reset()
                self.mode = INACTIVE
                messages.append("deactivated: damping")
            return
        if self.mode != INACTIVE:  # active already, standing up, or tripped: nothing to do
            self._requested = None
            return
        if self._last_state is None:
            return  # no pose measured yet to stand up from: the request waits for one
        self._requested = None
        self._begin_stand_up(messages)

    def _begin_stand_up(self, messages: list[str]) -> None:
        assert self._last_state is not None
        start = self._last_state.q[:NUM_MOTORS].astype(np.float64)
        self._stand_up_from = start
        self._stand_up_start_s = self._now_s
        self._stand_up_duration_s = float(
            np.max(np.abs(self._stance_q - start)) / self.settings.stand_up_speed_rad_s)
        self._activated_at_s = self._now_s
        # A new activation is a new run: nothing of a reference followed before it goes on.
        self.controller.tracker = self.controller.new_tracker()
        self.references_received = 0
        self._position_protect.reset()
        self._power_protect.reset()
        self.mode = STANDING_UP
        messages.append(f"activated: standing up over {self._stand_up_duration_s:.2f} s")

    def _without_state(self, wall_s: float, messages: list[str]) -> LoopOutput:
        last = self._last_state_wall_s
        timed_out = last is None or wall_s - last > self.settings.state_timeout_s
        if timed_out and self.mode in TORQUE_MODES:
            age = "none yet" if last is None else f"{1e3 * (wall_s - last):.0f} ms"
            self._trip(f"watchdog: no valid LowState for {age} (timeout "
                       f"{1e3 * self.settings.state_timeout_s:.0f} ms)", "watchdog", messages)
        if timed_out or self.mode not in TORQUE_MODES:
            self._last_cmd = self._damping
        else:
            self.events.hold("watchdog_hold", "no new LowState this tick: previous command held",
                             messages)
        return LoopOutput(self._last_cmd, self.mode, self._now_s, False, None, None, None,
                          messages)

    def _trip(self, why: str, name: str, messages: list[str]) -> None:
        self.events.occur(name, f"{why}: damping, latched until deactivated", messages)
        self.mode = TRIPPED

    def _read_state(self, low_state: LowState, messages: list[str]) -> PlanarState | None:
        try:
            state = self.state_source.read(low_state)
        except StateError as error:
            self.events.hold("state_invalid", f"no trusted state: {error}", messages)
            return None
        self.events.clear("state_invalid", "trusted state again", messages)
        return state

    def _check_safety(self, low_state: LowState, messages: list[str]) -> None:
        why = self._position_protect.check(low_state)
        if why is not None:
            self._trip(why, "position_protect", messages)
            return
        why = self._power_protect.check(low_state)
        if why is not None:
            self._trip(why, "power_protect", messages)

    def _stand_up_cmd(self, now_s: float) -> LowCmd:
        assert self._stand_up_from is not None
        duration = self._stand_up_duration_s
        progress = 1.0 if duration <= 0.0 else min((now_s - self._stand_up_start_s) / duration,
                                                   1.0)
        blend = 0.5 - 0.5 * math.cos(math.pi * progress)
        cmd = LowCmd()
        cmd.q[:NUM_MOTORS] = self._stand_up_from + blend * (self._stance_q - self._stand_up_from)
        cmd.dq[:NUM_MOTORS] = 0.0
        cmd.kp[:NUM_MOTORS] = self._stance_kp
        cmd.kd[:NUM_MOTORS] = self._stance_kd
        cmd.tau[:NUM_MOTORS] = blend * self._stance_tau
        if progress >= 1.0 and self._state_trusted:
            self.mode = ACTIVE
        return cmd

    def _active_cmd(
        self,
        now_s: float,
        state: PlanarState | None,
        reference: JumpReference | None,
        correction: TorqueCorrection | None,
        messages: list[str],
    ) -> ControlOutput:
        controller = self.controller
        if reference is not None and reference is not self._last_reference:
            self._last_reference = reference
            if reference.start_time_s < self._activated_at_s:
                self.events.occur("old_reference", f"reference {reference.kind} from stone "
                                 f"{reference.jump_index} refused: planned for "
                                 f"{reference.start_time_s:.3f} s, before this activation",
                                 messages)
            else:
                try:
                    replaced = controller.add_reference(reference)
                except ValueError as error:  # ReferenceTrackerError: a copy it refuses
                    self.events.occur("reference_refused", f"reference refused: {error}",
                                      messages)
                else:
                    if replaced is not None:
                        messages.append(replaced)
                self.references_received += 1
        if state is None:
            self.events.hold("state_fallback", "stance PD until the state is trusted again",
                             messages)
            return controller.fallback("no trusted state")
        self.events.clear("state_fallback", None, messages)
        try:
            for event in controller.observe(now_s, state):
                messages.append(event.message)
        except ValueError as error:  # ReferenceTrackerError: a clock or support height it refuses
            self.events.hold("tracker", f"reference tracker refused the tick: {error}", messages)
            return controller.fallback(f"tracker: {error}")
        self.events.clear("tracker", None, messages)
        active = controller.tracker.active
        if correction is not None and active is not None and correction.serial < active.serial:
            correction = None  # solved for the previous reference: none yet for this one
        output = controller.command(now_s, state, correction)
        if output.fault is not None:
            self.events.hold("control_fault", f"controller fallback: {output.fault}", messages)
        else:
            self.events.clear("control_fault", None, messages)
        if output.correction_dropped is not None and output.contact_legs.any():
            self.events.hold("correction_dropped", f"MPC correction dropped: "
                             f"{output.correction_dropped}; PD + feed-forward alone", messages)
        elif output.correction_used:
            self.events.count("correction_used")
            self.events.clear("correction_dropped", "MPC correction used again", messages)
        return output

    def _tracker_state(
        self, now_s: float, state: PlanarState | None, control: ControlOutput | None
    ) -> TrackerState:
        tracker = self.controller.tracker
        active = tracker.active
        jumping = tracker.phase is TrackerPhase.JUMPING and active is not None
        valid = state is not None
        q = state.q if valid else np.zeros(7)
        v = state.v if valid else np.zeros(7)
        # PlanarState.pair_contact_any, without its array: a foot of each pair down
        feet = state.foot_contact.tolist() if valid else [False] * len(LEGS_SDK)
        contact = (any([feet[i] for i in FRONT_LEGS_SDK]), any([feet[i] for i in REAR_LEGS_SDK]))
        mpc_active = bool(valid and control is not None and control.fault is None and jumping
                          and self.controller.mpc_reference(now_s) is not None)
        return TrackerState(
            stamp_s=now_s, loop_mode=self.mode, state_valid=valid,
            phase=tracker.phase.value, segments_received=self.references_received,
            pending_segments=tracker.pending,
            serial=active.serial if jumping else -1,
            jump_index=active.reference.jump_index if jumping else -1,
            kind=active.reference.kind if jumping else "start",
            nominal_start_s=active.reference.start_time_s if jumping else 0.0,
            time_in_segment_s=now_s - active.start_s if jumping else 0.0,
            takeoff_time_s=active.reference.takeoff_time_s if jumping else None,
            support_z_m=active.support_z_m if jumping else 0.0,
            mpc_active=mpc_active, contact_front=bool(contact[0]),
            contact_rear=bool(contact[1]), q=q, v=v,
        )

