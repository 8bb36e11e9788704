"""The 1 kHz jumping controller: jump reference + measured state + MPC correction -> LowCmd.

Pure (no rclpy): the PD node and the lockstep harness call the same object every 1 ms.

Per tick, :meth:`JumpController.observe` first advances the :class:`~joint_pd_bridge.
reference_tracker.ReferenceTracker` (touchdown restarts, the support height of the reference's
frame), then :meth:`JumpController.command` builds the command from the active reference's
sample at the tick's time on the reference's clock:

- a leg pair the reference has in contact, and that has landed: ``tau = tau_d + delta_tau``
  feed-forward, the joint PD toward ``q_d, dq_d`` closed by the motor with the contact gains
  (eqs. 8-9; the run's start jump has its own Kd, and a pair's Kd blends in from the
  touchdown Kd over ``touchdown_ramp_s`` after it goes onto this law);
- otherwise: the Cartesian PD of eq. (10) toward the reference foot position and velocity (the
  planar model's feet at ``q_d, dq_d``; the last sample of a flight is the pre-landing foothold
  on the next stone), optionally with the reference torque and a light motor damping;
- when the state carries a :class:`~joint_pd_bridge.planar_state.LateralState`: contact
  pairs also get the lateral stabilizer's left/right thigh differential, and the hips the
  out-of-plane laws of :mod:`joint_pd_bridge.lateral_control` (stance: lateral force and yaw
  moment; swing: foot placement back on the stone's line); without one the hips are held at 0;
- waiting for the first reference or after the run: the stance PD of
  :func:`a1_robot.stance_command.stance_lowcmd`.

MPC correction: a :class:`TorqueCorrection` is used only if it was solved for the active
reference (its serial), is no older than ``correction_timeout_s`` and is finite; otherwise it is
dropped (PD + feed-forward alone) and the output says why.

Never NaN: every command goes through :func:`joint_pd_bridge.control_laws.pair_lowcmd`,
which refuses non-finite values; a law error makes the tick fall back to the stance PD with a
reason (:attr:`ControlOutput.fault`). The caller turns a state it cannot trust into
:meth:`JumpController.fallback`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.joint_order import LEG_PAIR
from a1_robot.jump_reference import JumpReference, in_reference_frame
from a1_robot.lowlevel import LowCmd
from a1_robot.planar_model import PlanarModel, PlanarModelError
from a1_robot.robot_config import RobotConfig
from a1_robot.sagittal_leg import foot_offset_m, thigh_joint_positions_in_trunk_m
from a1_robot.stance_command import stance_lowcmd
from a1_robot.urdf import foot_collision_radius_m
from joint_pd_bridge.control_laws import (
    PAIR_JOINTS,
    ControlLawError,
    feedforward_nm,
    pair_jacobian_index,
    pair_lowcmd,
    swing_pd_torques,
    yaw_differential_nm,
    yaw_differential_sdk,
)
from joint_pd_bridge.controller_config import ControllerConfig
from joint_pd_bridge.lateral_control import (
    LateralControlError,
    OutOfPlaneCommand,
    out_of_plane_command,
)
from joint_pd_bridge.planar_state import PAIR_CONTACT_PATTERNS, PlanarState
from joint_pd_bridge.reference_tracker import (
    ActiveReference,
    ReferenceTracker,
    TrackerEvent,
    TrackerPhase,
)

_POSITIONS = slice(0, 4)
"""The feet's positions ``[front x, front z, rear x, rear z]`` in ``feet_state``'s outputs."""
_FOOT_Z = (1, 3)
"""The feet's z within those positions (and their velocities)."""
_VELOCITIES = slice(4, 8)
"""Their velocities, the same order."""
_FEET_STATE_JACOBIAN = pair_jacobian_index(_VELOCITIES.stop)
"""The pairs' joint columns of the foot Jacobian in ``feet_state``'s outputs."""
_FOOT_JACOBIAN = pair_jacobian_index(0)
"""The same in ``foot_jacobians``' output."""


@dataclass(frozen=True)
class TorqueCorrection:
    """The MPC's ``delta_tau`` (4,) per motor, solved at ``stamp_s`` for reference ``serial``."""

    delta_tau_nm: np.ndarray
    stamp_s: float
    serial: int


@dataclass(frozen=True)
class ControlOutput:
    """One tick's command and how it was made.

    Attributes:
        cmd: the LowCmd to send (always finite).
        phase: the tracker's phase.
        contact_legs: (2,) bool [front, rear], pairs on the contact law this tick.
        correction_used: whether an MPC correction was added.
        correction_dropped: why a given correction was not used (``None``: used or none given).
        fault: why the tick fell back to the stance PD (``None``: normal).
    """

    cmd: LowCmd
    phase: TrackerPhase
    contact_legs: np.ndarray
    correction_used: bool = False
    correction_dropped: str | None = None
    fault: str | None = None


class JumpController:
    """The jumping controller of one robot (see the module docstring). Not thread-safe.

    Args:
        model: the planar model (kinematics of the nominal robot).
        robot: the robot config (stance PD).
        config: the controller's gains.
        correction_timeout_s: an MPC correction older than this is dropped (the PD node's
            ``dtau_timeout_s``).
    """

    def __init__(
        self,
        model: PlanarModel,
        robot: RobotConfig,
        config: ControllerConfig,
        correction_timeout_s: float,
    ) -> None:
        if not (np.isfinite(correction_timeout_s) and correction_timeout_s >= 0.0):
            raise ValueError(
                f"correction_timeout_s must be finite >= 0, got {correction_timeout_s}"
            )
        self.model = model
        self._torque_limit_nm = float(min(model.params.joint_torque_limit_nm))
        """The URDF's motor torque limit (33.5 N m): the feed-forward is clipped to it."""
        self.config = config
        self.correction_timeout_s = float(correction_timeout_s)
        self.tracker = self.new_tracker()
        self._stance = stance_lowcmd(robot)
        self._foot_radius_m = foot_collision_radius_m()
        thighs = thigh_joint_positions_in_trunk_m()
        thighs_x = thighs[:, 0].tolist()
        self._hip_x_m = (thighs_x[LEG_PAIR.index(0)], thighs_x[LEG_PAIR.index(1)])
        """(front, rear) hips' x in the trunk frame (the thigh joints sit on the hip axes)."""
        self._foot_half_width_m = float(np.abs(thighs[:, 1]).mean())
        """The feet's distance from the centre line, under their thigh joints (the roll lever)."""
        self._gains_of: dict[tuple[tuple[bool, bool], bool],
                             tuple[list[float], list[float]]] = {}
        self._gains_config: ControllerConfig | None = None
        self._swing_gains_of: tuple[ControllerConfig | None, tuple[list[float], list[float]]] = (
            None, ([], []))
        data = model.create_data()  # evaluated in place, plain floats (the 1 kHz path)
        self._feet_state = data.bind("feet_state")
        self._foot_positions = data.bind("foot_positions")
        self._foot_jacobians = data.bind("foot_jacobians")
        self._contact_since_s: list[float | None] = [None, None]
        """When each pair (front, rear) went onto the contact law (``None``: not on it)."""
        self._contact_arrays = {pattern: np.array(pattern) for pattern in PAIR_CONTACT_PATTERNS}
        for array in self._contact_arrays.values():
            array.setflags(write=False)

    def _swing_gains(self) -> tuple[list[float], list[float]]:
        """Return the swing feet's Cartesian ``(kp, kd)`` (2,) as floats (cached per config)."""
        config = self.config
        if self._swing_gains_of[0] is not config:
            self._swing_gains_of = (config, (config.swing_kp_n_per_m.tolist(),
                                             config.swing_kd_n_s_per_m.tolist()))
        return self._swing_gains_of[1]

    def _joint_gains(
        self, contact_legs: tuple[bool, bool], start: bool
    ) -> tuple[list[float], list[float]]:
        """Return the motors' ``(kp, kd)`` (4,) for pairs on the contact law or the swing law.

        ``start``: the reference is the run's start jump (its contact legs get the start
        jump's Kd). Cached per contact pattern and kind (rebuilt if :attr:`config` is
        replaced): the values the per-tick ``np.where`` of the gains gave, without those numpy
        calls.
        """
        if self._gains_config is not self.config:
            self._gains_of.clear()
            self._gains_config = self.config
        gains = self._gains_of.get((contact_legs, start))
        if gains is None:
            config = self.config
            contact_joints = np.repeat(contact_legs, PAIR_JOINTS)
            contact_kd = (config.start_contact_kd_nm_s_per_rad if start
                          else config.contact_kd_nm_s_per_rad)
            gains = (
                np.where(contact_joints, np.tile(config.contact_kp_nm_per_rad, 2),
                         np.tile(config.swing_joint_kp_nm_per_rad, 2)).tolist(),
                np.where(contact_joints, np.tile(contact_kd, 2),
                         np.tile(config.swing_joint_kd_nm_s_per_rad, 2)).tolist(),
            )
            self._gains_of[(contact_legs, start)] = gains
        return gains

    def _touchdown_damping(
        self, now_s: float, contact_legs: tuple[bool, bool], kd: list[float]
    ) -> list[float]:
        """Return the motors' Kd (4,) with each pair just put on the contact law still blending.

        A pair's contact Kd starts at the touchdown Kd and reaches its contact Kd
        ``touchdown_ramp_s`` later: the joints arrive with the impact's velocity, and a stiff
        damping there asks for its whole torque in one tick (README, *The robust loop*). Any
        onset counts: a touchdown, a late landing, the run's first reference (from standing)
        and the first jumping tick after a fallback.
        """
        since = self._contact_since_s
        for pair, on_contact in enumerate(contact_legs):
            if not on_contact:
                since[pair] = None
            elif since[pair] is None:
                since[pair] = now_s
        config = self.config
        ramp_s = config.touchdown_ramp_s
        weights = [(pair, (now_s - began) / ramp_s) for pair, began in enumerate(since)
                   if began is not None and 0.0 <= now_s - began < ramp_s]
        if not weights:
            return kd
        kd = list(kd)  # the cached list stays as it is
        touchdown_kd = config.touchdown_kd_nm_s_per_rad.tolist()
        for pair, weight in weights:
            for joint in range(PAIR_JOINTS):
                motor = PAIR_JOINTS * pair + joint
                kd[motor] = touchdown_kd[joint] + weight * (kd[motor] - touchdown_kd[joint])
        return kd

    # ---- references and phase
    def new_tracker(self) -> ReferenceTracker:
        """A tracker for a new run, with this controller's touchdown settings."""
        return ReferenceTracker(self.config.touchdown_min_airborne_s,
                                self.config.reanchor_window_s)

    def add_reference(self, reference: JumpReference) -> str | None:
        """Queue the next jump reference (or replace it: :meth:`ReferenceTracker.add`)."""
        return self.tracker.add(reference)

    def support_height_m(self, state: PlanarState) -> float:
        """Return the measured height of the support under the feet, for a reference starting now.

        Waiting (the run's first reference): the rear pair's feet. The rear feet push last, so
        the jump takes off from their surface: with the front feet on a box (the paper's
        experiment) the flight is then planned from the surface it really leaves (the mean of
        both pairs would put that 2.5 cm above a 5 cm box's floor: README, *The robust loop*).
        Later (a touchdown): the front pair's feet, the ones that just landed.
        """
        _, front_z, _, rear_z = self._foot_positions.values(state.q)
        if self.tracker.phase is TrackerPhase.WAITING:
            return rear_z - self._foot_radius_m
        return front_z - self._foot_radius_m

    def observe(self, now_s: float, state: PlanarState) -> list[TrackerEvent]:
        """Advance the reference tracker to ``now_s`` (touchdown detection); returns its events."""
        return self.tracker.update(now_s, state.pair_contact_any, self.support_height_m(state))

    def mpc_reference(self, now_s: float) -> ActiveReference | None:
        """Return the reference the MPC solves for at ``now_s``, or ``None``.

        ``None``: no reference followed, or past its contacts (in flight, or after its end).
        The tracker state says so (``mpc_active``); the MPC takes the state in the reference's
        frame (:func:`a1_robot.jump_reference.in_reference_frame`).
        """
        active = self.tracker.active
        if self.tracker.phase is not TrackerPhase.JUMPING or active is None:
            return None
        t = now_s - active.start_s
        reference = active.reference
        if reference.takeoff_time_s is not None and t >= reference.takeoff_time_s:
            return None  # in flight the correction acts on no leg
        if t > reference.duration_s:
            return None
        return active

    def _out_of_plane_torques(
        self, command: OutOfPlaneCommand, pair_jacobians: list[float] | None, q: list[float]
    ) -> list[float]:
        """Return (12,) SDK torques: the hips' feed-forward, each foot's vertical force ``-J^T f``.

        ``J`` is the world-frame foot Jacobian of the leg's pair (the planar model's: one leg's
        geometry), so a foot pushed down ``f`` newtons harder gets ``-J_z^T f``;
        ``pair_jacobians`` (:func:`~joint_pd_bridge.control_laws.pair_jacobian_index`'s layout)
        if this tick has them already, else they are evaluated at ``q`` when a force needs them.
        """
        out = [0.0] * (3 * len(LEG_PAIR))
        for leg, (pair, hip_tau, force) in enumerate(zip(
                LEG_PAIR, command.hip_tau_nm, command.vertical_force_n, strict=True)):
            out[3 * leg] = hip_tau
            if force != 0.0:
                if pair_jacobians is None:
                    values = self._foot_jacobians.values(q)
                    pair_jacobians = [values[k] for k in _FOOT_JACOBIAN]
                jz_thigh, jz_calf = pair_jacobians[4 * pair + 2 : 4 * pair + 4]
                out[3 * leg + 1] = -jz_thigh * force
                out[3 * leg + 2] = -jz_calf * force
        return out

    def _swing_targets(
        self, q: list[float], v: list[float], q_d: np.ndarray, dq_d: np.ndarray,
        world_target: list[float], world_velocity: list[float],
        time_to_touchdown_s: list[float], world_frame_s: float,
    ) -> tuple[list[float], list[float]]:
        """Return the swing feet's (4,) targets and velocities, trunk frame to world frame.

        Far from its touchdown a swing foot follows the reference in the trunk's frame (the
        reference joint angles on the measured trunk): a world-frame target there feeds a trunk
        pitch error back into it (to hold the feet where the reference has them the legs swing
        against the error, and their reaction torque on the trunk grows it). Over the last
        ``world_frame_s`` before the pair's touchdown it blends linearly into eq. (10)'s
        world-frame foothold target.
        """
        weights = [min(max(1.0 - remaining / world_frame_s, 0.0), 1.0)
                   for remaining in time_to_touchdown_s]
        if min(weights) >= 1.0:
            return world_target, world_velocity
        trunk = self._feet_state.values([*q[:3], *q_d[3:].tolist(), *v[:3], *dq_d[3:].tolist()])
        blend = [weights[k // 2] for k in range(4)]
        return tuple(  # type: ignore[return-value]
            [w * world + (1.0 - w) * on_trunk
             for w, world, on_trunk in zip(blend, worlds, trunk[part], strict=True)]
            for worlds, part in ((world_target, _POSITIONS), (world_velocity, _VELOCITIES)))

    def _late_reach(
        self, late_s: float, target: list[float], velocity: list[float]
    ) -> tuple[list[float], list[float]]:
        """Return the swing targets (4,) and velocities ``late_s`` into the late reach.

        The stone is lower than planned for: both feet's targets go down at
        ``swing_late_reach_m_s``, at most ``swing_late_reach_max_m``.
        """
        config = self.config
        speed, most = config.swing_late_reach_m_s, config.swing_late_reach_max_m
        reach, descending = speed * late_s, speed
        if reach >= most:
            reach, descending = most, 0.0
        target, velocity = list(target), list(velocity)
        for z in _FOOT_Z:
            target[z] -= reach
            velocity[z] -= descending
        return target, velocity

    def _foot_depths_m(self, q: list[float]) -> tuple[float, float]:
        """Return the (front, rear) feet's ground contact depth below their hip axes [m]."""
        radius = self._foot_radius_m
        return (radius - foot_offset_m(q[3], q[4])[1], radius - foot_offset_m(q[5], q[6])[1])

    # ---- commands
    def fallback(self, reason: str) -> ControlOutput:
        """Return the safe command (stance PD) for a tick that cannot be computed."""
        self._contact_since_s = [None, None]
        return ControlOutput(self._stance_cmd(), self.tracker.phase, np.zeros(2, dtype=bool),
                             fault=reason)

    def _stance_cmd(self) -> LowCmd:
        stance = self._stance
        return LowCmd(q=stance.q.copy(), dq=stance.dq.copy(), tau=stance.tau.copy(),
                      kp=stance.kp.copy(), kd=stance.kd.copy())

    def _usable_correction(
        self, now_s: float, correction: TorqueCorrection | None, serial: int
    ) -> tuple[np.ndarray | None, str | None]:
        if correction is None:
            return None, None
        if correction.serial != serial:
            return None, f"solved for reference {correction.serial}, active is {serial}"
        age = now_s - correction.stamp_s
        if not math.isfinite(age):  # a NaN stamp would pass both comparisons below
            return None, f"stamp {correction.stamp_s} is not finite"
        if age > self.correction_timeout_s + 1e-12 or age < -1e-12:
            timeout_ms = 1e3 * self.correction_timeout_s
            return None, f"stale: {1e3 * age:.1f} ms old (timeout {timeout_ms:.0f} ms)"
        delta = np.asarray(correction.delta_tau_nm, dtype=np.float64)
        if delta.shape != (4,) or not all_finite(delta):
            return None, f"not 4 finite torques: {delta.tolist()}"
        return delta, None

    def command(
        self, now_s: float, state: PlanarState, correction: TorqueCorrection | None = None
    ) -> ControlOutput:
        """Return this tick's command (call :meth:`observe` first in the same tick)."""
        tracker = self.tracker
        active = tracker.active
        if tracker.phase is not TrackerPhase.JUMPING or active is None:
            self._contact_since_s = [None, None]
            return ControlOutput(self._stance_cmd(), tracker.phase, np.zeros(2, dtype=bool))
        delta, dropped = self._usable_correction(now_s, correction, active.serial)
        try:
            return self._jump_command(now_s, state, active, delta, dropped)
        except (ControlLawError, PlanarModelError, LateralControlError) as error:
            return self.fallback(f"control law failed: {error}")

    def _jump_command(
        self,
        now_s: float,
        state: PlanarState,
        active: ActiveReference,
        delta: np.ndarray | None,
        dropped: str | None,
    ) -> ControlOutput:
        """The command of a jumping tick, in plain floats.

        Its inputs were checked where they came in (the state, the reference, the correction,
        the gains): the one finiteness test is the command's (:func:`~joint_pd_bridge.
        control_laws.pair_lowcmd`).
        """
        config = self.config
        reference = active.reference
        i = reference.sample_index(now_s - active.start_s)
        reference_contact = reference.contact[i].tolist()
        landed = self.tracker.landed
        contact_pattern = (reference_contact[0] and landed[0], reference_contact[1] and landed[1])
        q_d, dq_d = reference.q[i], reference.dq[i]
        q = in_reference_frame(state.q.tolist(), active.support_z_m)
        tau_d = reference.tau[i].tolist()
        feedforward = feedforward_nm(tau_d, None if delta is None else delta.tolist(),
                                     config.max_delta_tau_nm)
        # per motor (4,), plain floats: the per-pair choices below are two-way selections
        tau = feedforward
        pair_jacobians = None
        if not all(contact_pattern):
            reference_feet = self._feet_state.values([*q_d.tolist(), *dq_d.tolist()])
            target, target_velocity = reference_feet[_POSITIONS], reference_feet[_VELOCITIES]
            v = state.v.tolist()
            if config.swing_world_frame_s > 0.0:
                target, target_velocity = self._swing_targets(
                    q, v, q_d, dq_d, target, target_velocity,
                    reference.time_to_touchdown_s[i].tolist(), config.swing_world_frame_s)
            late_s = (now_s - active.start_s - reference.duration_s
                      - config.swing_late_reach_after_s)
            if late_s > 0.0 and config.swing_late_reach_m_s > 0.0:
                target, target_velocity = self._late_reach(late_s, target, target_velocity)
            feet = self._feet_state.values(q + v)
            pair_jacobians = [feet[k] for k in _FEET_STATE_JACOBIAN]
            swing_kp, swing_kd = self._swing_gains()
            swing = swing_pd_torques(feet[_POSITIONS], feet[_VELOCITIES], pair_jacobians, target,
                                     target_velocity, swing_kp, swing_kd)
            if config.swing_reference_feedforward:
                # tau_d is a swing torque only where the reference itself swings; where it has
                # the leg down (a late landing) tau_d is a stance torque, not for a leg in the air
                swing = [torque + (0.0 if reference_contact[j // PAIR_JOINTS] else tau_d[j])
                         for j, torque in enumerate(swing)]
            tau = [feedforward[j] if contact_pattern[j // PAIR_JOINTS] else swing[j]
                   for j in range(len(swing))]
        kp, kd = self._joint_gains(contact_pattern, reference.kind == "start")
        kd = self._touchdown_damping(now_s, contact_pattern, kd)
        extra = None
        hip_q = None
        lateral = state.lateral
        if lateral is not None:
            out_of_plane = out_of_plane_command(
                lateral, contact_pattern, self._foot_depths_m(q), self._hip_x_m,
                self._foot_half_width_m, config.hip_lateral)
            hip_q = list(out_of_plane.hip_q_rad)
            extra = self._out_of_plane_torques(out_of_plane, pair_jacobians, q)
            if any(contact_pattern):
                delta_yaw = yaw_differential_nm(
                    lateral.y_m, lateral.yaw_rad, lateral.yaw_rate_rad_s,
                    config.yaw_kp_nm_per_rad, config.yaw_kd_nm_s_per_rad,
                    config.lateral_to_yaw_rad_per_m, config.max_yaw_target_rad,
                    config.max_differential_nm,
                )
                extra = [value + yaw for value, yaw in zip(
                    extra, yaw_differential_sdk(contact_pattern, delta_yaw), strict=True)]
        cmd = pair_lowcmd(q_d[3:].tolist(), dq_d[3:].tolist(), kp, kd, tau,
                          config.hip_kp_nm_per_rad, config.hip_kd_nm_s_per_rad,
                          self._torque_limit_nm, extra, hip_q)
        used = delta is not None and any(contact_pattern)
        return ControlOutput(cmd, TrackerPhase.JUMPING, self._contact_arrays[contact_pattern],
                             correction_used=used, correction_dropped=dropped)
