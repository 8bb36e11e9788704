"""Headless lockstep harness: the whole jumping stack in one process, on MuJoCo's clock.

Pure (no rclpy, no sockets). The same cores the ROS graph runs across processes, composed per
simulated millisecond:

1. planner: :class:`jump_planner.jump_sequencer.JumpSequencer` releases each segment on the
   nominal clock of the segment being followed (``lead_time_s`` before its planned touchdown),
   and at the latest at the active segment's take-off; segments go through the
   ``/jump/reference`` sample layout (:func:`~jump_planner.jump_sequencer.reference_samples` ->
   :meth:`~joint_pd_bridge.segment_tracker.JumpSegment.from_samples`), as on the wire;
2. state (``HarnessSettings.state_source``): ``"estimator"``, the PD node's own
   :class:`~joint_pd_bridge.state_estimator.StateEstimator` on each LowState
   (:class:`~joint_pd_bridge.estimated_state.EstimatedStateSource`, given the reference's
   expected contact), what the robot runs; or ``"ground-truth"``, MuJoCo's truth
   (:class:`~a1_jump_bringup.ground_truth_state.GroundTruthStateSource`). A state the source
   cannot trust (:class:`~joint_pd_bridge.planar_state.StateError`: an estimate not valid)
   makes that tick the controller's :meth:`~joint_pd_bridge.jump_controller.JumpController.
   fallback` (stance PD), logged once per streak and counted, as the PD node does;
3. the controller observes the state (touchdown restarts);
4. MPC (unless disabled): :class:`jump_mpc.jumping_mpc.JumpingMpc` solved synchronously at
   every segment start and every ``1 / rate_hz`` of simulated time after it (1 kHz / 30 Hz is
   not an integer: a solve is due at the first tick at or after ``start + k / rate_hz``); its
   ``delta_tau`` is held until the next solve, stamped, and dropped by the controller when
   stale or solved for another segment. A failed solve (``ok`` false) gives no correction;
5. the controller's LowCmd steps :class:`a1_sim_bridge.sim_core.SimCore` by 1 ms.

The run ends when the robot has stood ``settle_s`` after the run ended, when it has fallen (the
trunk below ``FALLEN_TRUNK_HEIGHT_M`` over the lowest stone top, or any simulation fault), or
at ``max_time_s``. Per jump it records where each foot first touched down after the flight and
whether over the target stone; the verdict is DESIGN.md's success criterion. The evaluation
(touchdowns, landing errors, body contacts, falls) always uses MuJoCo's ground truth, whatever
the controller's state source; the estimator's error against it is recorded too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from a1_jump_bringup.ground_truth_state import GroundTruthStateSource
from a1_robot.config_paths import config_dir
from a1_robot.course import Course, Stone
from a1_robot.interfaces import JUMP_REFERENCE_KINDS
from a1_robot.joint_order import LEGS_SDK
from a1_robot.orientation import rpy_from_quaternion
from a1_robot.param_schema import load_param_file
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfig, load_robot_config
from a1_sim_bridge.contact_queries import (
    feet_in_contact,
    feet_on_stone,
    foot_positions_m,
)
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import (
    SimCore,
    SimulationFaultError,
    motor_targets,
)
from joint_pd_bridge.controller_config import ControllerConfig, load_controller_config
from joint_pd_bridge.estimated_state import EstimatedStateSource, expected_pair_contact
from joint_pd_bridge.estimator_settings import (
    ESTIMATOR_CONFIG_FILE,
    EstimatorSettings,
    load_estimator_settings,
)
from joint_pd_bridge.jump_controller import JumpController, TorqueCorrection
from joint_pd_bridge.planar_state import FRONT_LEGS_SDK, REAR_LEGS_SDK, PlanarState, StateError
from joint_pd_bridge.segment_tracker import JumpSegment, TrackerPhase
from joint_pd_bridge.state_estimator import StateEstimator
from jump_mpc.horizon_reference import JumpReference, ReferenceError
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_settings import MpcSettings, load_mpc_settings
from jump_planner.gait_library import GaitLibrary
from jump_planner.jump_sequencer import (
    JumpSequencer,
    PlannerEvent,
    ReferenceSegment,
    reference_samples,
)

FALLEN_TRUNK_HEIGHT_M = 0.10
"""Trunk origin this far or less above the lowest stone top (or below it): fallen, stop."""
STANDING_TRUNK_HEIGHT_M = 0.15
"""Trunk origin at least this far above the last stone's top at the end: standing."""
EARLY_TAKEOFF_S = 0.05
"""A jump's flight starts at most this long before the reference's take-off (earlier, all feet
off is a bounce during the push-off)."""
FLIGHT_CONFIRM_S = 0.02
"""All four feet must stay off this long for a flight (a rear foot chattering at lift-off is
not one); the flight's take-off time is the start of that interval."""
CALF_TIP_RADIUS_M = 0.035
"""A calf-box contact within this of its foot sphere's centre is the calf's tip, not the body:
the URDF's calf collision box (16 mm thick) runs down to the foot centre, so a landing foot that
sinks ~1 cm into the soft contact with its calf inclined touches the stone with the box's end,
in the foot's own footprint. Such contacts are reported apart (``calf_tip_contacts``) and are
not a body contact; anywhere else a calf, thigh, hip or the trunk touching terrain is."""
DEFAULT_SETTLE_S = 0.5
DEFAULT_START_DELAY_S = 0.1
EXTRA_TIME_S = 2.0
"""``max_time_s`` default: the nominal run's duration plus this."""
STATE_SOURCES = ("estimator", "ground-truth")
"""What the controller's state comes from (:class:`HarnessSettings`)."""
DEFAULT_STATE_SOURCE = "ground-truth"
"""Ground truth until the estimator-backed loop lands the courses. On the estimator (what the
robot runs) case1 lands 5 of 10 jumps: the leg odometry reads MuJoCo's creeping stance feet as
trunk motion, and the simulated accelerometer disagrees with the integrated motion, so the x and
vz errors grow jump after jump, and the swing targets (world-x footholds) and the MPC inherit
them (README's harness figures)."""


@dataclass(frozen=True)
class HarnessSettings:
    """Rates and timing of a run (defaults: the nodes' parameter files).

    Attributes:
        use_mpc: PD + MPC (``True``) or PD + feed-forward alone.
        mpc_rate_hz: MPC solve rate (``config/mpc_node.yaml``).
        mpc_horizon_steps: its horizon (same file).
        correction_timeout_s: the PD node's ``dtau_timeout_s`` (``config/pd_node.yaml``).
        lead_time_s: the planner's release lead (``config/gait_library_node.yaml``).
        start_delay_s: standing time before the start segment.
        settle_s: standing time after the run's end before the harness stops.
        max_time_s: hard stop (``None``: the nominal duration + :data:`EXTRA_TIME_S`).
        state_source: one of :data:`STATE_SOURCES`.
        loop_period_s: the PD loop period the estimator predicts rejected states over
            (``1 / loop_rate_hz`` of ``config/pd_node.yaml``).
        estimator_config: the estimator's settings file (``None``: ``config/estimator.yaml``).
    """

    use_mpc: bool
    mpc_rate_hz: float
    mpc_horizon_steps: int
    correction_timeout_s: float
    lead_time_s: float
    start_delay_s: float = DEFAULT_START_DELAY_S
    settle_s: float = DEFAULT_SETTLE_S
    max_time_s: float | None = None
    state_source: str = DEFAULT_STATE_SOURCE
    loop_period_s: float = 0.001
    estimator_config: Path | None = None

    def __post_init__(self) -> None:
        if self.state_source not in STATE_SOURCES:
            raise ValueError(f"state_source must be one of {STATE_SOURCES}, got "
                             f"{self.state_source!r}")

    @classmethod
    def from_config(
        cls,
        use_mpc: bool,
        directory: Path | None = None,
        state_source: str = DEFAULT_STATE_SOURCE,
    ) -> HarnessSettings:
        """Read the rates from the nodes' parameter files in ``directory`` (default config/)."""
        directory = config_dir() if directory is None else directory
        mpc = load_param_file(directory / "mpc_node.yaml", "mpc_node")
        pd = load_param_file(directory / "pd_node.yaml", "pd_node")
        planner = load_param_file(directory / "gait_library_node.yaml", "gait_library_node")
        return cls(
            use_mpc=use_mpc,
            mpc_rate_hz=float(mpc["rate_hz"]),
            mpc_horizon_steps=int(mpc["horizon_steps"]),
            correction_timeout_s=float(pd["dtau_timeout_s"]),
            lead_time_s=float(planner["lead_time_s"]),
            state_source=state_source,
            loop_period_s=1.0 / float(pd["loop_rate_hz"]),
            estimator_config=directory / ESTIMATOR_CONFIG_FILE,
        )


@dataclass
class JumpRecord:
    """One jump from stone ``from_stone`` to ``from_stone + 1`` (world x, m).

    Attributes:
        target_front_x_m, target_rear_x_m: the landing stone's footholds.
        landed_x_m: (4,) each foot's x at its first touchdown after the flight (NaN: none).
        landed_on_stone: (4,) bool, that touchdown was over the target stone.
        takeoff_s, touchdown_s: all feet off; first foot down again (NaN: none).
        max_abs_law_nm: the largest motor law magnitude asked during the jump (before the
            motors' 33.5 N m clamp).
        saturated_ticks: ticks where some motor's law exceeded its limit.
        body_contacts: robot geoms other than feet that touched terrain during the jump
            (calf tips excepted).
        calf_tip_contacts: calves that touched terrain at their tip only
            (:data:`CALF_TIP_RADIUS_M`).
        takeoff_pitch_error_rad: true minus reference pitch at the reference's take-off.
    """

    from_stone: int
    kind: str
    distance_m: float
    target_front_x_m: float
    target_rear_x_m: float
    landed_x_m: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    landed_on_stone: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype=bool))
    takeoff_s: float = math.nan
    touchdown_s: float = math.nan
    max_abs_law_nm: float = 0.0
    saturated_ticks: int = 0
    body_contacts: set[str] = field(default_factory=set)
    calf_tip_contacts: set[str] = field(default_factory=set)
    takeoff_pitch_error_rad: float = math.nan
    airborne: bool = False
    """The flight has begun (all four feet off); touchdowns count from then."""
    feet_off_since_s: float = math.nan
    """Start of the current all-feet-off interval (NaN: a foot is down)."""

    @property
    def landing_complete(self) -> bool:
        """Every foot has touched down after the flight."""
        return bool(np.all(np.isfinite(self.landed_x_m)))

    @property
    def landed(self) -> bool:
        """Every foot touched down over the target stone."""
        return bool(self.landed_on_stone.all())

    def landing_error_m(self) -> tuple[float, float]:
        """Return (front, rear) mean touchdown x minus the foothold x (NaN if not landed)."""
        front = float(np.mean(self.landed_x_m[list(FRONT_LEGS_SDK)])) - self.target_front_x_m
        rear = float(np.mean(self.landed_x_m[list(REAR_LEGS_SDK)])) - self.target_rear_x_m
        return front, rear


@dataclass
class StateErrorStats:
    """The controller's state minus MuJoCo's truth over a run (m, rad, m/s).

    Attributes:
        channels: names of the columns, ``x, z, pitch, vx, vz, yaw``.
        rms, max_abs: (6,) per channel.
        takeoff_velocity: (n, 2) ``vx, vz`` error at each jump's reference take-off.
        touchdown_z: (n,) ``z`` error at each touchdown restart (the landing stone's frame).
    """

    channels: tuple[str, ...]
    rms: np.ndarray
    max_abs: np.ndarray
    takeoff_velocity: np.ndarray
    touchdown_z: np.ndarray


STATE_ERROR_CHANNELS = ("x", "z", "pitch", "vx", "vz", "yaw")


@dataclass
class HarnessResult:
    """The outcome of one run."""

    course: Course
    use_mpc: bool
    jumps: list[JumpRecord]
    events: list[str]
    sim_time_s: float
    ended_standing: bool
    end_reason: str
    fault: str | None
    mpc_solves: int = 0
    mpc_failures: int = 0
    mpc_max_solve_s: float = 0.0
    corrections_dropped: int = 0
    max_abs_law_nm: float = 0.0
    torque_limit_nm: float = 0.0
    state_source: str = DEFAULT_STATE_SOURCE
    state_fallback_ticks: int = 0
    """Ticks the controller fell back to the stance PD for want of a trusted state."""
    state_error: StateErrorStats | None = None
    """The controller's state minus the truth (``None``: the state is the truth)."""

    @property
    def landings_ok(self) -> bool:
        """Whether every landing was good and the robot ended standing.

        Every jump landed all four feet on the next stone, nothing but feet (and calf tips)
        touched, and the robot stands on the last stone at the end.
        """
        return (
            self.fault is None
            and len(self.jumps) == self.course.num_jumps
            and all(j.landed and not j.body_contacts for j in self.jumps)
            and self.ended_standing
        )

    @property
    def torques_ok(self) -> bool:
        """Whether no motor was ever asked for more than its limit.

        The motors clamp what they apply, so the applied torque is always within it; this
        checks what the controller asked.
        """
        return self.max_abs_law_nm <= self.torque_limit_nm

    @property
    def success(self) -> bool:
        """DESIGN.md's criterion: :attr:`landings_ok` and :attr:`torques_ok`."""
        return self.landings_ok and self.torques_ok

    def failures(self) -> list[str]:
        """Why the run is not a success (empty if it is)."""
        reasons = []
        if self.fault:
            reasons.append(f"fault: {self.fault}")
        if len(self.jumps) < self.course.num_jumps:
            reasons.append(f"only {len(self.jumps)} of {self.course.num_jumps} jumps started")
        for j in self.jumps:
            if not j.landed:
                missed = [leg for leg, ok in zip(LEGS_SDK, j.landed_on_stone, strict=True)
                          if not ok]
                reasons.append(f"jump {j.from_stone}: feet {missed} not on stone "
                               f"{j.from_stone + 1}")
            if j.body_contacts:
                reasons.append(f"jump {j.from_stone}: body touched {sorted(j.body_contacts)}")
        if self.max_abs_law_nm > self.torque_limit_nm:
            ticks = sum(j.saturated_ticks for j in self.jumps)
            reasons.append(f"motor law reached {self.max_abs_law_nm:.1f} N m > "
                           f"{self.torque_limit_nm:.1f} N m on {ticks} ticks (clamped by the "
                           "motors)")
        if not self.ended_standing:
            reasons.append(f"not standing on the last stone at the end ({self.end_reason})")
        return reasons


def _segment_for_wire(segment: ReferenceSegment) -> JumpSegment:
    header = {
        "jump_index": float(segment.jump_index),
        "distance_m": segment.distance_m,
        "start_time_s": segment.start_time_s,
        "kind": float(JUMP_REFERENCE_KINDS.index(segment.kind)),
    }
    return JumpSegment.from_samples(header, reference_samples(segment))


class LockstepHarness:
    """One run of the stack over a course (module docstring).

    Args:
        course: the true course (the controllers see only its stones' x).
        settings: rates and timing.
        library: the gait library.
        robot: robot config (default ``config/robot.yaml``).
        controller_config: gains (default ``config/jump_controller.yaml``).
        mpc_settings: MPC weights (default ``config/mpc.yaml``).
        estimator_settings: the state estimator's (default: ``settings.estimator_config``);
            used only with ``settings.state_source == "estimator"``.
    """

    def __init__(
        self,
        course: Course,
        settings: HarnessSettings,
        library: GaitLibrary,
        robot: RobotConfig | None = None,
        controller_config: ControllerConfig | None = None,
        mpc_settings: MpcSettings | None = None,
        estimator_settings: EstimatorSettings | None = None,
    ) -> None:
        self.course = course
        self.settings = settings
        self.robot = load_robot_config() if robot is None else robot
        self.sim = build_sim_model(course, self.robot)
        self.core = SimCore(self.sim)
        self.model = PlanarModel()
        self.state_source: GroundTruthStateSource | EstimatedStateSource
        if settings.state_source == "estimator":
            if estimator_settings is None:
                estimator_settings = load_estimator_settings(settings.estimator_config)
            self.state_source = EstimatedStateSource(
                StateEstimator(estimator_settings, settings.loop_period_s, self.model),
                expected_contact=lambda: expected_pair_contact(self.controller.tracker,
                                                               self.core.sim_time_s),
            )
        else:
            self.state_source = GroundTruthStateSource(self.core)
        self._track_state_error = settings.state_source != "ground-truth"
        self._state_errors: list[np.ndarray] = []
        self._takeoff_velocity_errors: list[np.ndarray] = []
        self._touchdown_z_errors: list[float] = []
        config = load_controller_config() if controller_config is None else controller_config
        self.controller = JumpController(self.model, self.robot, config,
                                         settings.correction_timeout_s)
        self.mpc = None
        if settings.use_mpc:
            self.mpc = JumpingMpc(self.model,
                                  load_mpc_settings() if mpc_settings is None else mpc_settings,
                                  rate_hz=settings.mpc_rate_hz,
                                  horizon_steps=settings.mpc_horizon_steps)
        self.sequencer = JumpSequencer(library, settings.lead_time_s)
        front, rear = course.controller_view().footholds_x_m(self.robot.foot_span_m)
        self.sequencer.set_footholds(front, rear)
        self.stones: tuple[Stone, ...] = self.sim.stones
        self.torque_limit_nm = float(np.min(self.sim.torque_limit_nm_sdk))
        self._body_geoms = frozenset(int(g) for g in self.sim.body_geom_ids)
        self._terrain_geoms = frozenset(int(g) for g in self.sim.terrain_geom_ids)
        self._foot_of_body = {int(self.sim.model.geom_bodyid[g]): int(g)
                              for g in self.sim.foot_geom_ids_sdk_legs}
        self.trace: list[tuple[float, np.ndarray, np.ndarray]] = []
        """(time, measured q (world), reference q (reference frame)) every 10 ms, for plots."""

    def run(self) -> HarnessResult:
        """Run the course once; returns the per-jump records and the verdict."""
        settings = self.settings
        core, controller, tracker = self.core, self.controller, self.controller.tracker
        events: list[str] = []
        jumps: list[JumpRecord] = []
        references: dict[int, JumpReference] = {}
        correction: TorqueCorrection | None = None
        next_solve_s = math.inf
        mpc_solves = mpc_failures = dropped = 0
        mpc_max_solve_s = 0.0
        max_law = 0.0
        fault: str | None = None
        end_reason = "time limit"
        ended_at: float | None = None
        lowest_top = min(s.top_z_m for s in self.stones)
        max_time = settings.max_time_s
        if max_time is None:
            max_time = settings.start_delay_s + EXTRA_TIME_S + 0.6 * (self.course.num_jumps + 1)
        current: JumpRecord | None = None
        landing: list[JumpRecord] = []  # jumps whose four touchdowns are not all recorded

        def log(message: str) -> None:
            events.append(f"{core.sim_time_s:7.3f} s  {message}")

        for item in self.sequencer.begin(0, settings.start_delay_s):
            self._deliver(item, log)
        low_state = core.step(controller.fallback("standing before the run").cmd)
        fallback_ticks = 0
        in_fallback = False
        while core.sim_time_s < max_time:
            now = core.sim_time_s
            state: PlanarState | None
            try:
                state = self.state_source.read(low_state)
            except StateError as error:
                state = None
                fallback_ticks += 1
                if not in_fallback:
                    log(f"no trusted state, stance PD until there is: {error}")
                in_fallback = True
                output = controller.fallback(f"no state: {error}")
            else:
                if in_fallback:
                    log("trusted state again")
                in_fallback = False
                # planner: release on the followed segment's nominal clock, at the latest at
                # take-off
                active = tracker.active
                if not self.sequencer.done:
                    nominal_now = now
                    if active is not None and tracker.phase is TrackerPhase.JUMPING:
                        t_seg = now - active.start_s
                        nominal_now = active.segment.nominal_start_s + t_seg
                        takeoff = active.segment.takeoff_time_s
                        if takeoff is not None and t_seg >= takeoff and tracker.pending == 0:
                            nominal_now = math.inf
                    for item in self.sequencer.step(nominal_now):
                        self._deliver(item, log)
                for event in controller.observe(now, state):
                    log(event.message)
                    if event.started is not None:
                        segment = event.started.segment
                        if self._track_state_error and event.started.serial > 0:
                            self._touchdown_z_errors.append(
                                float(state.q[1] - core.ground_truth().position_m[2]))
                        if self.mpc is not None:
                            references[event.started.serial] = JumpReference(
                                self.model, segment.t, segment.q, segment.dq, segment.f,
                                segment.contact)
                            references.pop(event.started.serial - 2, None)
                            next_solve_s = now
                        if segment.takeoff_time_s is not None:
                            stone = self.stones[segment.jump_index + 1]
                            current = JumpRecord(segment.jump_index, segment.kind,
                                                 segment.distance_m, stone.front_foothold_x_m,
                                                 stone.rear_foothold_x_m)
                            jumps.append(current)
                            landing.append(current)
                    if event.ended:
                        ended_at = now
                        end_reason = event.message
                # MPC at its rate on the active segment
                if self.mpc is not None and now >= next_solve_s - 1e-9:
                    # the next due time after now (ticks without a state solve nothing: no
                    # burst of solves on consecutive ticks to catch up)
                    while next_solve_s <= now + 1e-9:
                        next_solve_s += 1.0 / settings.mpc_rate_hz
                    request = controller.mpc_input(now, state)
                    if request is not None:
                        try:
                            result = self.mpc.solve(references[request.active.serial],
                                                request.time_in_segment_s, request.q,
                                                request.v)
                        except ReferenceError as error:
                            log(f"MPC skipped: {error}")
                        else:
                            mpc_solves += 1
                            mpc_max_solve_s = max(mpc_max_solve_s, result.solve_time_s)
                            if result.ok:
                                correction = TorqueCorrection(result.delta_tau_nm, now,
                                                              request.active.serial)
                            else:
                                mpc_failures += 1
                                correction = None
                output = controller.command(now, state, correction)
            if output.correction_dropped is not None and output.contact_legs.any():
                dropped += 1
            if output.fault is not None and state is not None:
                log(f"controller fallback: {output.fault}")
            # evaluation (ground truth)
            law = motor_targets(output.cmd, core.data.qpos[self.sim.qpos_adr_sdk],
                                core.data.qvel[self.sim.dof_adr_sdk],
                                self.sim.torque_limit_nm_sdk).law_nm
            law_max = float(np.max(np.abs(law)))
            max_law = max(max_law, law_max)
            if current is not None:
                current.max_abs_law_nm = max(current.max_abs_law_nm, law_max)
                current.saturated_ticks += int(law_max > self.torque_limit_nm)
            if state is not None:
                self._record_tick(now, state, current)
            try:
                low_state = core.step(output.cmd)
            except SimulationFaultError as error:
                fault = str(error)
                end_reason = "simulation fault"
                break
            if current is not None:
                self._record_contacts(current, landing)
            trunk_z = core.ground_truth().position_m[2]
            if trunk_z < lowest_top + FALLEN_TRUNK_HEIGHT_M:
                end_reason = f"fallen: trunk at z = {trunk_z:.3f} m"
                log(end_reason)
                break
            if ended_at is not None and core.sim_time_s >= ended_at + settings.settle_s:
                break
        last = self.stones[-1]
        ended_standing = bool(
            fault is None
            and tracker.phase is TrackerPhase.STANDING
            and feet_on_stone(self.sim, core.data, last.index).all()
            and core.ground_truth().position_m[2] - last.top_z_m > STANDING_TRUNK_HEIGHT_M
        )
        return HarnessResult(
            course=self.course, use_mpc=settings.use_mpc, jumps=jumps, events=events,
            sim_time_s=core.sim_time_s, ended_standing=ended_standing, end_reason=end_reason,
            fault=fault, mpc_solves=mpc_solves, mpc_failures=mpc_failures,
            mpc_max_solve_s=mpc_max_solve_s, corrections_dropped=dropped,
            max_abs_law_nm=max_law, torque_limit_nm=self.torque_limit_nm,
            state_source=settings.state_source, state_fallback_ticks=fallback_ticks,
            state_error=self._state_error_stats(),
        )

    def _state_error_stats(self) -> StateErrorStats | None:
        if not self._track_state_error or not self._state_errors:
            return None
        errors = np.array(self._state_errors)
        return StateErrorStats(
            channels=STATE_ERROR_CHANNELS,
            rms=np.sqrt(np.mean(errors**2, axis=0)),
            max_abs=np.abs(errors).max(axis=0),
            takeoff_velocity=np.array(self._takeoff_velocity_errors).reshape(-1, 2),
            touchdown_z=np.array(self._touchdown_z_errors),
        )

    def _deliver(
        self, item: ReferenceSegment | PlannerEvent, log: Callable[[str], None]
    ) -> None:
        if isinstance(item, PlannerEvent):
            log(f"planner: {item.message}")
            return
        self.controller.add_segment(_segment_for_wire(item))
        log(f"planner: released {item.kind} D={item.distance_m:.3f} m from stone "
            f"{item.jump_index}")

    def _record_tick(self, now: float, state: PlanarState, current: JumpRecord | None) -> None:
        tracker = self.controller.tracker
        active = tracker.active
        if active is None or tracker.phase is not TrackerPhase.JUMPING:
            return
        t = now - active.start_s
        segment = active.segment
        i = segment.sample_index(t)
        truth_error = self._truth_error(state) if self._track_state_error else None
        if truth_error is not None:
            self._state_errors.append(truth_error)
        if current is not None and segment.takeoff_time_s is not None and math.isnan(
            current.takeoff_pitch_error_rad
        ) and t >= segment.takeoff_time_s:
            truth_pitch = rpy_from_quaternion(self.core.ground_truth().quaternion_wxyz)[1]
            current.takeoff_pitch_error_rad = float(truth_pitch - segment.q[i, 2])
            if truth_error is not None:
                self._takeoff_velocity_errors.append(truth_error[3:5].copy())
        if round(now * 1000) % 10 == 0:
            self.trace.append((now, state.q.copy(), segment.q[i].copy()))

    def _truth_error(self, state: PlanarState) -> np.ndarray:
        """Return the state minus the truth, :data:`STATE_ERROR_CHANNELS`."""
        truth = self.core.ground_truth()
        _, pitch, yaw = rpy_from_quaternion(truth.quaternion_wxyz)
        yaw_error = 0.0 if state.lateral is None else state.lateral.yaw_rad - yaw
        return np.array([
            state.q[0] - truth.position_m[0], state.q[1] - truth.position_m[2],
            state.q[2] - pitch, state.v[0] - truth.linear_velocity_mps[0],
            state.v[1] - truth.linear_velocity_mps[2], yaw_error,
        ])

    def _body_contacts(self, current: JumpRecord) -> None:
        """Add this step's non-foot robot-terrain contacts to the jump (calf tips apart)."""
        sim, data = self.sim, self.core.data
        model = sim.model
        for contact in data.contact[: data.ncon]:
            first, second = int(contact.geom[0]), int(contact.geom[1])
            if second in self._body_geoms and first in self._terrain_geoms:
                geom = second
            elif first in self._body_geoms and second in self._terrain_geoms:
                geom = first
            else:
                continue
            name = model.geom(geom).name
            foot = self._foot_of_body.get(int(model.geom_bodyid[geom]))
            if foot is not None and np.linalg.norm(
                contact.pos - data.geom_xpos[foot]
            ) <= CALF_TIP_RADIUS_M:
                current.calf_tip_contacts.add(name)
            else:
                current.body_contacts.add(name)

    def _past_takeoff_window(self) -> bool:
        """Whether an all-feet-off now is the jump's flight, not a bounce at its landing.

        The flight counts from :data:`EARLY_TAKEOFF_S` before the reference's take-off.
        """
        active = self.controller.tracker.active
        if active is None or active.segment.takeoff_time_s is None:
            return False
        t = self.core.sim_time_s - active.start_s
        return t >= active.segment.takeoff_time_s - EARLY_TAKEOFF_S

    def _record_contacts(self, current: JumpRecord, landing: list[JumpRecord]) -> None:
        """After a step: body contacts (the current jump), take-off, each foot's touchdown.

        A jump's touchdowns are recorded until all four feet are down or the next jump takes
        off (a foot still in the air then never landed).
        """
        sim, data = self.sim, self.core.data
        contact = feet_in_contact(sim, data)
        self._body_contacts(current)
        if not current.airborne:
            now = self.core.sim_time_s
            if contact.any() or not self._past_takeoff_window():
                current.feet_off_since_s = math.nan
            elif math.isnan(current.feet_off_since_s):
                current.feet_off_since_s = now
            elif now - current.feet_off_since_s >= FLIGHT_CONFIRM_S - 1e-9:
                current.airborne = True
                current.takeoff_s = current.feet_off_since_s
                landing[:] = [j for j in landing if j is current]
        positions = None
        for record in landing:
            if not record.airborne:
                continue
            new = contact & np.isnan(record.landed_x_m)
            if not new.any():
                continue
            if math.isnan(record.touchdown_s):
                record.touchdown_s = self.core.sim_time_s
            if positions is None:
                positions = foot_positions_m(sim, data)
            target = self.stones[record.from_stone + 1]
            for leg in np.flatnonzero(new):
                record.landed_x_m[leg] = positions[leg, 0]
                record.landed_on_stone[leg] = target.covers_xy(float(positions[leg, 0]),
                                                               float(positions[leg, 1]))
        landing[:] = [j for j in landing if not j.landing_complete]


def format_result(result: HarnessResult) -> str:
    """Return the per-jump table and the verdict as text."""
    lines = [
        f"course {result.course.name}: {result.course.num_jumps} jumps, "
        f"{'PD + MPC' if result.use_mpc else 'PD + feed-forward (no MPC)'}",
        " jump kind      D_m   front_target  front_FR  front_FL  rear_target  rear_RR  rear_RL"
        "  err_front_cm  err_rear_cm  pitch_err_to_deg  max|law|_Nm  sat_ticks  landed  body"
        "  calf_tips",
    ]
    for j in result.jumps:
        ef, er = j.landing_error_m()
        x = j.landed_x_m
        lines.append(
            f" {j.from_stone:4d} {j.kind:8s} {j.distance_m:5.3f}  {j.target_front_x_m:12.3f}"
            f"  {x[0]:8.3f}  {x[1]:8.3f}  {j.target_rear_x_m:11.3f}  {x[2]:7.3f}  {x[3]:7.3f}"
            f"  {100 * ef:12.1f}  {100 * er:11.1f}  {math.degrees(j.takeoff_pitch_error_rad):16.1f}"
            f"  {j.max_abs_law_nm:11.1f}  {j.saturated_ticks:9d}  {'yes' if j.landed else 'NO':>6s}"
            f"  {','.join(sorted(j.body_contacts)) or '-'}"
            f"  {','.join(sorted(j.calf_tip_contacts)) or '-'}"
        )
    if result.use_mpc:
        lines.append(f"MPC: {result.mpc_solves} solves, {result.mpc_failures} failed, max solve "
                     f"{1e3 * result.mpc_max_solve_s:.1f} ms; corrections dropped on "
                     f"{result.corrections_dropped} ticks")
    lines.append(f"state: {result.state_source}; stance-PD fallback for want of a trusted state on "
                 f"{result.state_fallback_ticks} ticks")
    stats = result.state_error
    if stats is not None:
        lines.append("state error vs truth (RMS / max): " + ", ".join(
            f"{name} {rms:.4f}/{peak:.4f}"
            for name, rms, peak in zip(stats.channels, stats.rms, stats.max_abs, strict=True)))
        lines.append("  at take-off vx, vz [m/s]: " + ", ".join(
            f"{vx:+.3f}/{vz:+.3f}" for vx, vz in stats.takeoff_velocity))
        lines.append("  z at touchdown restarts [mm]: " + ", ".join(
            f"{1e3 * z:+.1f}" for z in stats.touchdown_z))
    lines.append(f"simulated {result.sim_time_s:.3f} s; end: {result.end_reason}; ended standing "
                 f"on the last stone: {'yes' if result.ended_standing else 'no'}; max |motor law| "
                 f"{result.max_abs_law_nm:.1f} N m (limit {result.torque_limit_nm:.1f})")
    if result.success:
        verdict = "SUCCESS"
    elif result.landings_ok:
        verdict = "FAILED (torque limit only; every landing good): "
    else:
        verdict = "FAILED: "
    lines.append(verdict + "; ".join(result.failures()))
    return "\n".join(lines)
