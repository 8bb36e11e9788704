"""Headless lockstep harness: the node graph's cores in one process, on MuJoCo's clock.

Pure (no rclpy, no sockets): composition and judging only. Per simulated millisecond it runs
what the four nodes run, through the messages they exchange:

1. pd_node's :class:`~joint_pd_bridge.control_loop.ControlLoop` ticks on the LowState of the last
   step with the newest reference and MPC correction (the state source: the estimator, as on the
   robot, or MuJoCo's truth for comparison, :data:`STATE_SOURCES`); its command steps
   :class:`~a1_sim_bridge.sim_core.SimCore`, the motor model sim_node runs;
2. the loop's tracker state goes through the ``/jump/tracker_state`` encoding to
   gait_library_node's :class:`~jump_planner.release_policy.ReleasePolicy` (the references it
   releases go through the ``/jump/reference`` encoding to the loop and the MPC) and to
   mpc_node's :class:`~jump_mpc.mpc_runner.MpcRunner` (its corrections through the
   ``/jump/mpc_torque`` encoding back to the loop, applied from the next tick: the graph's
   delivery is never faster);
3. :class:`~a1_sim_bridge.run_judge.RunJudge`, the judge sim_node runs too, judges each step from
   MuJoCo's ground truth.

The run ends when the robot has stood ``settle_s`` after the run ended, when it has fallen or the
simulation faulted, or at ``max_time_s``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from a1_jump_bringup.ground_truth_state import GroundTruthStateSource
from a1_jump_bringup.run_report import (
    TABLE_HEADER,
    format_summary,
    jump_row,
    percentiles,
    run_summary,
)
from a1_robot import interfaces
from a1_robot.config_paths import config_dir
from a1_robot.course import Course
from a1_robot.jump_reference import JumpReference
from a1_robot.orientation import pitch_from_quaternion, yaw_from_quaternion
from a1_robot.param_schema import load_param_file
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfig, load_robot_config
from a1_sim_bridge.mocap import MocapSettings, MocapSimulator, mocap_settings
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.run_judge import JumpRecord, RunJudge
from a1_sim_bridge.sim_core import SimCore, SimulationFaultError
from joint_pd_bridge.control_loop import ControlLoop, LoopOutput, LoopSettings
from joint_pd_bridge.controller_config import ControllerConfig, load_controller_config
from joint_pd_bridge.estimated_state import EstimatedStateSource
from joint_pd_bridge.estimator_settings import (
    ESTIMATOR_CONFIG_FILE,
    EstimatorSettings,
    load_estimator_settings,
)
from joint_pd_bridge.jump_controller import JumpController, TorqueCorrection
from joint_pd_bridge.planar_state import PlanarState
from joint_pd_bridge.state_estimator import StateEstimator
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_runner import MpcRunner
from jump_mpc.mpc_settings import MpcSettings, load_mpc_settings
from jump_planner.gait_library import GaitLibrary
from jump_planner.jump_sequencer import JumpSequencer, PlannerEvent
from jump_planner.release_policy import ReleasePolicy

DEFAULT_SETTLE_S = 0.5
EXTRA_TIME_S = 2.0
"""``max_time_s`` default: the nominal run's duration plus this."""
STATE_SOURCES = ("estimator", "ground-truth")
"""What the controller's state comes from (:class:`HarnessSettings`)."""
DEFAULT_STATE_SOURCE = "estimator"
"""The robot's own state, as on the robot (ground truth: a comparison mode)."""
STATE_ERROR_CHANNELS = ("x", "z", "pitch", "vx", "vz", "yaw")
MPC_WALL_TIME_LIMIT_S = 10.0
"""OSQP's wall-time cap in the harness, instead of ``config/mpc_node.yaml``'s: lockstep, a slow
solve never delays the simulation, so a loaded machine must not change a run (the iteration cap
stays). The nodes keep the file's cap: there a late correction is a stale one."""


def without_wall_time_cap(settings: MpcSettings) -> MpcSettings:
    """Return ``settings`` with OSQP's wall-time cap at :data:`MPC_WALL_TIME_LIMIT_S`.

    The harness's MPC and ``a1-jump replay --mpc``'s: a loaded machine must change neither a run
    nor its replay.
    """
    return dataclasses.replace(settings, osqp=dataclasses.replace(
        settings.osqp, time_limit_s=MPC_WALL_TIME_LIMIT_S))


@dataclass(frozen=True)
class HarnessSettings:
    """Rates and timing of a run (defaults: the nodes' parameter files).

    Attributes:
        use_mpc: PD + MPC (``True``) or PD + feed-forward alone.
        mpc_rate_hz: MPC solve rate (``config/mpc_node.yaml``).
        mpc_horizon_steps: its horizon (same file).
        loop: the PD loop's settings (``config/pd_node.yaml``).
        lead_time_s: the planner's release lead (``config/gait_library_node.yaml``).
        start_delay_s: standing time before the start reference (same file).
        stance_anchor: where the planner plans references from (same file;
            :data:`jump_planner.release_policy.STANCE_ANCHORS`).
        max_anchor_shift_m: how far from their foothold the front feet are planned from (same
            file).
        max_reanchor_delay_s: how soon after a touchdown it may re-plan (same file).
        settle_s: standing time after the run's end before the harness stops.
        max_time_s: hard stop (``None``: the nominal duration + :data:`EXTRA_TIME_S`).
        state_source: one of :data:`STATE_SOURCES`.
        loop_period_s: the PD loop period (``1 / loop_rate_hz`` of ``config/pd_node.yaml``).
        estimator_config: the estimator's settings file (``None``: ``config/estimator.yaml``).
        mocap: the simulated motion capture fused by the estimator (``config/sim_node.yaml``'s
            ``mocap_*``, as sim_node publishes it); ``None``: proprioception alone.
    """

    use_mpc: bool
    mpc_rate_hz: float
    mpc_horizon_steps: int
    loop: LoopSettings
    lead_time_s: float
    start_delay_s: float
    stance_anchor: str
    max_anchor_shift_m: float
    max_reanchor_delay_s: float
    settle_s: float = DEFAULT_SETTLE_S
    max_time_s: float | None = None
    state_source: str = DEFAULT_STATE_SOURCE
    loop_period_s: float = 0.001
    estimator_config: Path | None = None
    mocap: MocapSettings | None = None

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
        mocap: bool = True,
    ) -> HarnessSettings:
        """Read the rates from the nodes' parameter files in ``directory`` (default config/).

        ``mocap``: simulate sim_node's motion capture (its ``mocap_*`` parameters; a rate of 0
        there means none either way).
        """
        directory = config_dir() if directory is None else directory
        mpc = load_param_file(directory / "mpc_node.yaml", "mpc_node")
        sim = load_param_file(directory / "sim_node.yaml", "sim_node")
        pd = load_param_file(directory / "pd_node.yaml", "pd_node")
        planner = load_param_file(directory / "gait_library_node.yaml", "gait_library_node")
        return cls(
            use_mpc=use_mpc,
            mpc_rate_hz=float(mpc["rate_hz"]),
            mpc_horizon_steps=int(mpc["horizon_steps"]),
            loop=LoopSettings.from_params(pd),
            lead_time_s=float(planner["lead_time_s"]),
            start_delay_s=float(planner["start_delay_s"]),
            stance_anchor=str(planner["stance_anchor"]),
            max_anchor_shift_m=float(planner["max_anchor_shift_m"]),
            max_reanchor_delay_s=float(planner["max_reanchor_delay_s"]),
            state_source=state_source,
            loop_period_s=1.0 / float(pd["loop_rate_hz"]),
            estimator_config=directory / ESTIMATOR_CONFIG_FILE,
            mocap=mocap_settings(sim) if mocap and float(sim["mocap_rate_hz"]) > 0 else None,
        )


@dataclass
class StateErrorStats:
    """The controller's state minus MuJoCo's truth over a run (m, rad, m/s).

    Attributes:
        channels: names of the columns, :data:`STATE_ERROR_CHANNELS`.
        rms, max_abs: (6,) per channel.
        touchdown_z: (n,) ``z`` error at each jump reference's start after the first (the landing
            stone's frame).
    """

    channels: tuple[str, ...]
    rms: np.ndarray
    max_abs: np.ndarray
    touchdown_z: np.ndarray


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
    failure_reasons: list[str]
    mpc_solves: int = 0
    mpc_failures: int = 0
    mpc_solve_times_s: tuple[float, ...] = ()
    mpc_max_friction_ratio: float = 0.0
    mpc_run_payload_kg: float | None = None
    """The standing robot's weighing the MPC started the run with (``None``: none)."""
    mpc_payload_weights: bool = False
    """Whether the MPC solved the run with the payload weights."""
    corrections_dropped: int = 0
    corrections_used: int = 0
    max_abs_law_nm: float = 0.0
    saturated_fraction: float = 0.0
    torque_limit_nm: float = 0.0
    pitch_rmse_rad: float = math.nan
    lateral_drift_m: float = 0.0
    state_source: str = DEFAULT_STATE_SOURCE
    state_fallback_ticks: int = 0
    """Ticks the controller fell back to the stance PD for want of a trusted state."""
    state_error: StateErrorStats | None = None
    """The controller's state minus the truth (``None``: the state is the truth)."""
    wall_time_s: float = math.nan

    @property
    def success(self) -> bool:
        """The success rule of docs/architecture.md (torque reported, not judged)."""
        return not self.failure_reasons

    @property
    def mpc_max_solve_s(self) -> float:
        """The longest MPC solve (s; 0 without solves)."""
        return max(self.mpc_solve_times_s, default=0.0)


class LockstepHarness:
    """One run of the stack over a course (module docstring).

    Args:
        course: the true course (the controllers see only its stones' x).
        settings: rates and timing.
        library: the gait library.
        robot: robot config (default ``config/robot.yaml``).
        controller_config: gains (default ``config/jump_controller.yaml``).
        mpc_settings: MPC weights (default ``config/mpc_node.yaml``).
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
        config = load_controller_config() if controller_config is None else controller_config
        controller = JumpController(self.model, self.robot, config,
                                    settings.loop.correction_timeout_s)
        self.state_source: GroundTruthStateSource | EstimatedStateSource
        if settings.state_source == "estimator":
            if estimator_settings is None:
                estimator_settings = load_estimator_settings(settings.estimator_config)
            self.state_source = EstimatedStateSource(
                StateEstimator(estimator_settings, settings.loop_period_s, self.model))
        else:
            self.state_source = GroundTruthStateSource(self.core)
        self.mocap = (MocapSimulator(settings.mocap, self.core.timestep_s)
                      if settings.mocap is not None and settings.state_source == "estimator"
                      else None)
        """The simulated motion capture the estimator fuses (``None``: proprioception alone)."""
        self.loop = ControlLoop(controller, self.state_source, self.robot, settings.loop)
        if isinstance(self.state_source, EstimatedStateSource):
            self.state_source.expected_contact = self.loop.expected_contact
            self.state_source.robot_time = lambda: self.loop.now_s
        self.controller = controller
        self.runner: MpcRunner | None = None
        if settings.use_mpc:
            mpc_settings = load_mpc_settings() if mpc_settings is None else mpc_settings
            mpc = JumpingMpc(self.model, without_wall_time_cap(mpc_settings),
                             rate_hz=settings.mpc_rate_hz,
                             horizon_steps=settings.mpc_horizon_steps)
            self.runner = MpcRunner(mpc, self.model)
        sequencer = JumpSequencer(library, settings.lead_time_s, settings.max_anchor_shift_m)
        sequencer.set_footholds(*course.controller_view().footholds_x_m(self.robot.foot_span_m))
        self.policy = ReleasePolicy(sequencer, settings.start_delay_s, self.model,
                                    settings.stance_anchor, settings.max_reanchor_delay_s)
        self.judge = RunJudge(self.sim, self.core)
        self.trace: list[tuple[float, np.ndarray]] = []
        """(time, the controller's q (world)) every 10 ms, for plots."""
        self._state_errors: list[list[float]] = []
        self._touchdown_z_errors: list[float] = []
        self._last_serial = -1

    def run(self, recorder: Callable[..., None] | None = None) -> HarnessResult:
        """Run the course once; returns the per-jump records and the verdict.

        ``recorder``: called after each tick as ``recorder(self, now_s, low_state, output,
        reference, correction)`` (the bag of :mod:`a1_jump_bringup.headless_recorder`).
        """
        settings, core, loop, judge = self.settings, self.core, self.loop, self.judge
        events: list[str] = []
        reference: JumpReference | None = None
        correction: TorqueCorrection | None = None
        fault: str | None = None
        end_reason = "time limit"
        max_time = settings.max_time_s
        if max_time is None:
            max_time = (settings.start_delay_s + EXTRA_TIME_S
                        + 0.6 * (self.course.num_jumps + 1))

        def log(message: str) -> None:
            events.append(f"{core.sim_time_s:7.3f} s  {message}")

        wall_start = time.perf_counter()
        loop.activate()
        low_state = core.step(loop.tick(None, 0.0).cmd)
        now = core.sim_time_s  # simulated time moves only in core.step
        while now < max_time:
            output = loop.tick(low_state, now, reference, correction)
            for message in output.messages:
                log(message)
            if output.tracker is not None:
                tracker = interfaces.TrackerState.from_array(
                    _through_the_wire(interfaces.TRACKER_STATE_LAYOUT, output.tracker.to_array()))
                reference = self._release(tracker, reference, log)
                correction = self._solve(tracker, correction)
                judge.observe(tracker)
                self._record_state(now, output, tracker)
            if output.payload is not None and self.runner is not None:
                self.runner.add_payload_estimate(interfaces.PayloadEstimate.from_array(
                    _through_the_wire(interfaces.PAYLOAD_ESTIMATE_LAYOUT,
                                      output.payload.to_array())))
            if recorder is not None:
                recorder(self, now, low_state, output, reference, correction)
            try:
                low_state = core.step(output.cmd)
            except SimulationFaultError as error:
                fault = str(error)
                end_reason = "simulation fault"
                break
            now = core.sim_time_s
            if self.mocap is not None:
                for sample in self.mocap.after_step(core.steps, now, core.ground_truth):
                    self.state_source.add_pose(sample.stamp_s, sample.position_m)
            fallen = judge.after_step()
            if fallen is not None:
                end_reason = fallen
                log(fallen)
                break
            if judge.run_ended_s is not None and now >= judge.run_ended_s + settings.settle_s:
                end_reason = "run ended"
                break
        ended_standing = bool(fault is None and judge.run_ended_s is not None
                              and judge.standing_on_last_stone())
        failures = ([f"fault: {fault}"] if fault else []) + judge.failures(
            self.course.num_jumps, ended_standing, end_reason)
        counters = self.runner.counters if self.runner is not None else None
        return HarnessResult(
            course=self.course, use_mpc=settings.use_mpc, jumps=judge.jumps, events=events,
            sim_time_s=core.sim_time_s, ended_standing=ended_standing, end_reason=end_reason,
            fault=fault, failure_reasons=failures,
            mpc_solves=counters.solves if counters else 0,
            mpc_failures=counters.failures if counters else 0,
            mpc_solve_times_s=tuple(counters.solve_times_s) if counters else (),
            mpc_max_friction_ratio=counters.max_friction_ratio if counters else 0.0,
            mpc_run_payload_kg=counters.run_payload_kg if counters else None,
            mpc_payload_weights=bool(counters and counters.payload_weight_runs),
            corrections_dropped=loop.events.ticks.get("correction_dropped", 0),
            corrections_used=loop.events.ticks.get("correction_used", 0),
            max_abs_law_nm=judge.max_abs_law_nm, saturated_fraction=judge.saturated_fraction,
            torque_limit_nm=judge.torque_limit_nm, pitch_rmse_rad=judge.pitch_rmse_rad,
            lateral_drift_m=judge.max_lateral_m, state_source=settings.state_source,
            state_fallback_ticks=loop.events.ticks.get("state_fallback", 0),
            state_error=self._state_error_stats(),
            wall_time_s=time.perf_counter() - wall_start,
        )

    def _release(self, tracker: interfaces.TrackerState, reference: JumpReference | None,
                 log: Callable[[str], None]) -> JumpReference | None:
        """The planner's releases at ``tracker``, through the ``/jump/reference`` encoding."""
        for item in self.policy.step(tracker):
            if isinstance(item, PlannerEvent):
                log(f"planner: {item.message}")
                continue
            reference = JumpReference.decode(*item.encode())  # as the nodes decode it
            if self.runner is not None:
                self.runner.add_reference(reference)
            self.judge.add_reference(reference)
            log(f"planner: released {item.kind} D={item.distance_m:.3f} m from stone "
                f"{item.jump_index}")
        return reference

    def _solve(self, tracker: interfaces.TrackerState,
               correction: TorqueCorrection | None) -> TorqueCorrection | None:
        """The MPC at ``tracker`` (if due), through the ``/jump/mpc_torque`` encoding."""
        if self.runner is None:
            return correction
        torque = self.runner.step(tracker)
        if torque is None:
            return correction
        wire = interfaces.MpcTorque.from_array(
            _through_the_wire(interfaces.MPC_TORQUE_LAYOUT, torque.to_array()))
        return TorqueCorrection(wire.delta_tau_nm, wire.stamp_s, wire.serial)

    def _record_state(self, now: float, output: LoopOutput,
                      tracker: interfaces.TrackerState) -> None:
        state = output.state
        if state is None:
            return
        if round(now * 1000) % 10 == 0:
            self.trace.append((now, state.q.copy()))
        if isinstance(self.state_source, GroundTruthStateSource):
            return
        if tracker.phase == "jumping":
            self._state_errors.append(self._truth_error(state))
        if tracker.serial > 0 and tracker.serial != self._last_serial:
            self._touchdown_z_errors.append(float(state.q[1] - self.core.trunk_pose()[2]))
        self._last_serial = max(self._last_serial, tracker.serial)

    def _truth_error(self, state: PlanarState) -> list[float]:
        """Return the state minus the truth, :data:`STATE_ERROR_CHANNELS`.

        Plain floats from the trunk's pose and velocity (every jumping tick: no
        :meth:`SimCore.ground_truth` object, no numpy call per channel).
        """
        x, _, z, *quaternion = self.core.trunk_pose()
        vx, _, vz = self.core.trunk_linear_velocity()
        q, v = state.q.tolist(), state.v.tolist()
        yaw_error = (0.0 if state.lateral is None
                     else state.lateral.yaw_rad - yaw_from_quaternion(quaternion))
        return [q[0] - x, q[1] - z, q[2] - pitch_from_quaternion(quaternion), v[0] - vx,
                v[1] - vz, yaw_error]

    def _state_error_stats(self) -> StateErrorStats | None:
        if not self._state_errors:
            return None
        errors = np.array(self._state_errors)
        return StateErrorStats(
            channels=STATE_ERROR_CHANNELS,
            rms=np.sqrt(np.mean(errors**2, axis=0)),
            max_abs=np.abs(errors).max(axis=0),
            touchdown_z=np.array(self._touchdown_z_errors),
        )


def _through_the_wire(layout: interfaces.ArrayLayout, values: np.ndarray) -> np.ndarray:
    """``values`` encoded as their Float64MultiArray and decoded again, as a node receives them."""
    return interfaces.decode_channels(layout, *interfaces.encode_channels(layout, values))


def summary_of(result: HarnessResult, mode: str = "headless") -> dict:
    """Return the run summary of a headless run (:func:`a1_jump_bringup.run_report.run_summary`)."""
    return run_summary(
        course=result.course.name, mode=mode, state=result.state_source,
        jumps=[j.to_dict() for j in result.jumps], jumps_planned=result.course.num_jumps,
        failures=result.failure_reasons, max_asked_nm=result.max_abs_law_nm,
        saturated_fraction=result.saturated_fraction,
        max_friction_ratio=result.mpc_max_friction_ratio,
        pitch_rmse_rad=result.pitch_rmse_rad, lateral_drift_m=result.lateral_drift_m,
        mpc_solve_ms=percentiles(result.mpc_solve_times_s, 1e3, ("p50", "p99")),
        pd_period_us=None, pd_compute_us=None,
        real_time_factor=result.sim_time_s / result.wall_time_s, bag=None,
    )


def format_result(result: HarnessResult) -> str:
    """Return the per-jump table, the run's figures and the verdict as text."""
    lines = [f"course {result.course.name}: {result.course.num_jumps} jumps, "
             f"{'PD + MPC' if result.use_mpc else 'PD + feed-forward (no MPC)'}, state "
             f"{result.state_source}", TABLE_HEADER]
    lines += [jump_row(j.to_dict()) for j in result.jumps]
    if result.use_mpc:
        lines.append(f"MPC: {result.mpc_solves} solves, {result.mpc_failures} failed, max solve "
                     f"{1e3 * result.mpc_max_solve_s:.1f} ms; corrections used on "
                     f"{result.corrections_used} ticks, dropped on {result.corrections_dropped}")
        weighed = ("no weighing of the standing robot" if result.mpc_run_payload_kg is None
                   else f"the standing robot weighed {result.mpc_run_payload_kg:+.3f} kg of "
                        "payload")
        lines.append(f"MPC weights: {'payload' if result.mpc_payload_weights else 'nominal'} "
                     f"({weighed})")
    lines.append(f"stance-PD fallback for want of a trusted state on "
                 f"{result.state_fallback_ticks} ticks")
    stats = result.state_error
    if stats is not None:
        lines.append("state error vs truth (RMS / max): " + ", ".join(
            f"{name} {rms:.4f}/{peak:.4f}"
            for name, rms, peak in zip(stats.channels, stats.rms, stats.max_abs, strict=True)))
        lines.append("  z at touchdown restarts [mm]: " + ", ".join(
            f"{1e3 * z:+.1f}" for z in stats.touchdown_z))
    lines.append(f"simulated {result.sim_time_s:.3f} s; end: {result.end_reason}; ended standing "
                 f"on the last stone: {'yes' if result.ended_standing else 'no'}")
    lines.append(format_summary(summary_of(result)))
    return "\n".join(lines)
