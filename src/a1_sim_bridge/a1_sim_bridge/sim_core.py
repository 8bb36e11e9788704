"""The simulated A1 as the wire sees it: one LowCmd in, one 1 ms MuJoCo step, one LowState out.

Pure (no rclpy, no sockets): :class:`SimCore` is shared by the UDP server of ``sim_node`` and by
any in-process harness, so both step the same robot the same way.

Motors (per SDK motor 0..11; slots 12..19 are ignored), as the A1's motor drivers apply a
command:

- mode ``MODE_SERVO`` (0x0A): ``tau + Kp (q_des - q) + Kd (dq_des - dq)``, clamped to the motor
  torque limit (33.5 N m: :attr:`SimModel.torque_limit_nm_sdk`, the URDF effort).
  ``|q_des| >= POS_STOP_F`` disables the position term, ``|dq_des| >= VEL_STOP_F`` the velocity
  term. Any signed Kp and Kd the wire carries is applied, negative ones included (positive
  feedback, bounded by the clamp, as on the real motor).
- any other mode (0 = off, and modes this simulator does not know): no torque.

The drivers close that loop at tens of kHz, far above the 1 kHz command rate. To keep that
property with 1 ms steps, :func:`motor_targets` evaluates the whole law at the step start and
hands it to MuJoCo as an affine actuator ``force = ctrl - Kd+ dq`` with
``ctrl = law + Kd+ dq`` and ``Kd+ = max(Kd, 0)``, integrated with ``implicitfast``:

- the damping ``Kd+`` is implicit in the velocity, so any positive ``Kd`` is stable (an
  explicit 1 ms law goes unstable above ``Kd`` ~ 9 N m s/rad on the A1's calf with its foot in
  the air);
- a negative ``Kd`` stays explicit, inside ``law``: in the implicit term it would make
  ``M - dt |Kd|`` indefinite and MuJoCo's step blow up (and reset the state) instead of
  applying the bounded torque the real motor applies;
- the position term is explicit either way (``implicitfast`` linearizes in velocity only);
- MuJoCo leaves a saturated motor out of the implicit term, so the clamp is exact;
- ``law`` is clipped to twice the torque limit before it goes into ``ctrl``: a clipped motor is
  saturated either way, so the clamped torque is the same, and ``ctrl`` stays far below
  MuJoCo's bad-control limit (1e10, beyond which it zeroes every control) for any wire value
  (``Kp`` 1024 with ``q_des`` just under PosStopF would be 2e12 N m): ``|ctrl| <= 67 + 2048
  |dq|`` N m, so only a joint already spinning at millions of rad/s (a broken simulation, a
  fault anyway) could reach it.

:class:`SimCore` therefore switches its own copy of the model's motors to affine bias without a
control limit, their force limit to :attr:`SimModel.torque_limit_nm_sdk` (the one torque limit
of the clamp and of the law's clip), and its integrator to ``implicitfast``.

LowState, after each step (SDK order; legs FR, FL, RR, RL):

- ``q``, ``dq`` (and ``q_raw``, ``dq_raw``, the same values): the joints after the step.
- ``tau_est``: the torque each motor applied during the step (after the clamp).
- IMU from the model's IMU site sensors: ``imu_quaternion`` (w, x, y, z) and ``imu_gyroscope``
  (body frame, rad/s) after the step; ``imu_rpy`` = roll, pitch, yaw (Z-Y-X Euler angles of the
  quaternion; positive pitch lowers the nose, as in :mod:`a1_robot.planar_model`);
  ``imu_accelerometer``: specific force in the body frame during the step, ``R^T (a + g z)``
  with ``R`` the IMU site's orientation at the start of the step and ``a`` its world
  acceleration over the step, ``(v(t + dt) - v(t)) / dt`` from the site's velocities (+9.81
  along body z standing level at rest, 0 in free fall). Not MuJoCo's accelerometer sensor: that
  reads the explicit acceleration, before ``implicitfast`` integrates the motors' damping, and
  so disagrees with the motion actually simulated whenever a motor damps (by ~0.08 m/s of
  vertical velocity over one push-off); an IMU must read the motion that happens.
- ``foot_force``: the normal contact force of the terrain on each foot during the step, in
  counts of :data:`FOOT_FORCE_COUNTS_PER_NEWTON` (1 count = 1 N). The real A1's foot sensors
  are uncalibrated raw values that drift; only the simulator has this scale.
- ``tick``: simulated time in microseconds (u32, wraps after ~71.6 min); ``mode``: the
  commanded modes; ``ddq``, ``ddq_raw``: 0 (raw, unscaled on the real robot); temperatures:
  :data:`SIM_TEMPERATURE_C` (``motor_temperature``, ``ddq``, ``ddq_raw`` and the zero
  ``wireless_remote`` are read-only arrays shared by every state, as they never change).

Health: after every step the core checks that MuJoCo neither warned of an instability
(:data:`FAULT_WARNINGS`: a singular or unsolvable inertia matrix, a NaN/huge position, velocity,
acceleration or control; for the first three MuJoCo also resets the state to the model's
origin and time 0) nor moved the time backwards, and that the state is finite. If it did, the
core is *faulted*: the step raises :class:`SimulationFaultError`, returns no state, and every later
step raises too until :meth:`SimCore.reset`. A faulted robot therefore stops answering, like a
robot whose motion controller died: its tick never goes backwards and a controller never sees a
teleported robot; it sees lost states (and ``sim_node`` reports ERROR). Every MuJoCo warning is
counted (:meth:`SimCore.health`); the two that only mean a full contact or constraint buffer are
counted without a fault.

The robot starts standing at rest on a stone (:meth:`SimCore.reset`: placed in the designed
stance, its contacts settled through this motor law under the standing command) and does not
move until the first command: the simulator never steps without one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from a1_robot.joint_order import NUM_MOTORS
from a1_robot.lowlevel import (
    MODE_SERVO,
    NUM_MOTOR_SLOTS,
    POS_STOP_F,
    VEL_STOP_F,
    CommandValueError,
    LowCmd,
    LowState,
)
from a1_robot.orientation import rpy_from_quaternion
from a1_sim_bridge.contact_queries import foot_contact_forces_n
from a1_sim_bridge.mujoco_model import IMU_GYRO_SENSOR, IMU_QUAT_SENSOR, SimModel
from a1_sim_bridge.standing import (
    CONTACT_SETTLE_S,
    SETTLE_DAMPING,
    place_standing,
    standing_lowcmd,
)

FOOT_FORCE_COUNTS_PER_NEWTON = 1.0
"""Scale of the simulated ``footForce``: counts per newton of foot normal force."""
SIM_TEMPERATURE_C = 25
"""Temperature the simulated IMU and motors report [deg C]."""
MICROSECONDS_PER_SECOND = 1_000_000
LAW_CLIP_FACTOR = 2.0
"""The motor law goes to MuJoCo clipped to this many torque limits (module docstring)."""
FLAT_GROUND_SLAB_M = 0.01
"""Thickness of the box :meth:`SimCore.stone_boxes` reports for a stone of a ``flat_ground``
course [m]: such a stone has no column (it is a patch of the floor), so its solid is given as
a thin slab whose top face is the stone's top, enough to draw it and to test a foot against it."""
_U32 = 2**32

MUJOCO_WARNING_NAMES: tuple[str, ...] = tuple(
    name.removeprefix("mjWARN_").lower()
    for name, value in sorted(mujoco.mjtWarning.__members__.items(), key=lambda item: int(item[1]))
    if name != "mjNWARNING"
)
"""MuJoCo's warning kinds by index (``inertia``, ``contactfull``, ..., ``badctrl``)."""
FAULT_WARNINGS: tuple[mujoco.mjtWarning, ...] = (
    mujoco.mjtWarning.mjWARN_INERTIA,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
"""MuJoCo warnings after which the simulated state is not the robot's: the core faults."""
_SITE = mujoco.mjtObj.mjOBJ_SITE
_FAULT_WARNING_INDICES = np.array([int(w) for w in FAULT_WARNINGS], dtype=np.intp)


class SimulationFaultError(RuntimeError):
    """The simulation became invalid (unstable, reset by MuJoCo, not finite); nothing answers.

    Raised by the step that detected it and by every later step until :meth:`SimCore.reset`.
    """


@dataclass(frozen=True)
class SimHealth:
    """The core's health since it was built.

    Attributes:
        fault: why the core is faulted, or ``None``.
        faults: how many times it faulted (each one cleared by a reset).
        mujoco_warnings: count of each MuJoCo warning kind (:data:`MUJOCO_WARNING_NAMES`).
    """

    fault: str | None
    faults: int
    mujoco_warnings: dict[str, int]


@dataclass(frozen=True)
class MotorTargets:
    """A LowCmd reduced to what MuJoCo applies per motor (SDK order, (12,) each).

    Attributes:
        law_nm: the motor law at the step start, before the clamp.
        ctrl_nm: the affine actuator's control: ``force = ctrl_nm - kd_implicit * dq``,
            clamped to the motor limit by MuJoCo.
        kd_implicit: the non-negative part of each enabled Kd (integrated implicitly).
    """

    law_nm: np.ndarray
    ctrl_nm: np.ndarray
    kd_implicit: np.ndarray


def motor_targets(
    cmd: LowCmd, q: np.ndarray, dq: np.ndarray, torque_limit_nm: np.ndarray
) -> MotorTargets:
    """Return the per-motor law of ``cmd`` for SDK motors 0..11 (see the module docstring).

    Args:
        cmd: the command.
        q: (12,) joint positions at the step start [rad], SDK order.
        dq: (12,) joint velocities at the step start [rad/s], SDK order.
        torque_limit_nm: (12,) motor torque limits [N m], SDK order.

    Raises:
        CommandValueError: if a q or dq of motors 0..11 is NaN (a target no motor can follow).
    """
    law, ctrl, kd_implicit = _motor_law(
        cmd, q.tolist(), dq.tolist(),
        [LAW_CLIP_FACTOR * limit for limit in np.asarray(torque_limit_nm).tolist()])
    return MotorTargets(law_nm=np.array(law), ctrl_nm=np.array(ctrl),
                        kd_implicit=np.array(kd_implicit))


def _motor_law(
    cmd: LowCmd, q: list[float], dq: list[float], bounds_nm: list[float]
) -> tuple[list[float], list[float], list[float]]:
    """:func:`motor_targets` in plain floats: ``(law, ctrl, kd_implicit)`` (12,) lists.

    ``bounds_nm``: the law's clip per motor, :data:`LAW_CLIP_FACTOR` times its torque limit.
    Two dozen numpy calls on (12,) arrays cost more than the loop, and each element goes
    through the same operations (a disabled term is numpy's 0.0 * 0.0; the clip's min/max give
    numpy's minimum/maximum, NaN included).
    """
    q_des_all = cmd.q[:NUM_MOTORS].tolist()
    dq_des_all = cmd.dq[:NUM_MOTORS].tolist()
    for name, values in (("q", q_des_all), ("dq", dq_des_all)):
        # a sum is NaN if a term is (or +inf meets -inf): then look at each
        if math.isnan(sum(values)) and any(map(math.isnan, values)):
            motors = [motor for motor, value in enumerate(values) if math.isnan(value)]
            raise CommandValueError(f"LowCmd {name} of motors {motors} is NaN")
    modes = cmd.mode[:NUM_MOTORS].tolist()
    taus, kps, kds = (cmd.tau[:NUM_MOTORS].tolist(), cmd.kp[:NUM_MOTORS].tolist(),
                      cmd.kd[:NUM_MOTORS].tolist())
    if (modes.count(MODE_SERVO) == NUM_MOTORS and max(map(abs, q_des_all)) < POS_STOP_F
            and max(map(abs, dq_des_all)) < VEL_STOP_F):
        # every motor a servo with both terms on (the controller's commands): the loop below
        # reduced to its taken branches, the same operations in the same order
        law = [tau + kp * (q_des - q_m) + kd * (dq_des - dq_m) for tau, kp, q_des, q_m, kd,
               dq_des, dq_m in zip(taus, kps, q_des_all, q, kds, dq_des_all, dq, strict=True)]
        kd_implicit = [kd if kd > 0.0 or kd != kd else 0.0 for kd in kds]
        ctrl = [(value if -bound <= value <= bound else min(max(value, -bound), bound))
                + implicit * dq_m
                for value, bound, implicit, dq_m in zip(law, bounds_nm, kd_implicit, dq,
                                                        strict=True)]
        return law, ctrl, kd_implicit
    law, ctrl, kd_implicit = [], [], []
    for mode, q_des, dq_des, tau, kp, kd, q_m, dq_m, bound in zip(
        modes, q_des_all, dq_des_all, taus, kps, kds, q, dq, bounds_nm, strict=True,
    ):
        servo = mode == MODE_SERVO
        position = kp * (q_des - q_m) if servo and abs(q_des) < POS_STOP_F else 0.0
        velocity_on = servo and abs(dq_des) < VEL_STOP_F
        kd = kd if velocity_on else 0.0
        value = (tau if servo else 0.0) + position + (kd * (dq_des - dq_m) if velocity_on else 0.0)
        implicit = kd if kd > 0.0 or math.isnan(kd) else 0.0  # np.maximum(kd, 0.0): -0.0 -> 0.0
        clipped = value if -bound <= value <= bound else min(max(value, -bound), bound)
        law.append(value)
        ctrl.append(clipped + implicit * dq_m)
        kd_implicit.append(implicit)
    return law, ctrl, kd_implicit


def rotation_matrix(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """Return the (3, 3) rotation (body to world) of a unit quaternion (w, x, y, z)."""
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(quaternion_wxyz, dtype=np.float64))
    return rotation.reshape(3, 3)


@dataclass(frozen=True)
class GroundTruth:
    """The trunk's true state (world frame, SI units), for evaluation only.

    Attributes:
        sim_time_s: simulated time.
        position_m: (3,) trunk body origin.
        quaternion_wxyz: (4,) trunk orientation.
        linear_velocity_m_s: (3,) velocity of the trunk body origin, world frame.
        angular_velocity_rad_s: (3,) trunk angular velocity, world frame.
    """

    sim_time_s: float
    position_m: np.ndarray
    quaternion_wxyz: np.ndarray
    linear_velocity_m_s: np.ndarray
    angular_velocity_rad_s: np.ndarray

    def body_frame_twist(self) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(linear_m_s, angular_rad_s)``: the same twist expressed in the trunk frame.

        nav_msgs/Odometry's convention (the twist is in ``child_frame_id``).
        """
        world_to_body = rotation_matrix(self.quaternion_wxyz).T
        return world_to_body @ self.linear_velocity_m_s, world_to_body @ self.angular_velocity_rad_s


@dataclass(frozen=True)
class StoneBox:
    """One stone's true solid as a box (world frame): centre and full size, metres."""

    index: int
    center_m: np.ndarray
    size_m: np.ndarray


def _as_index(ids: np.ndarray | list[int]) -> slice | np.ndarray:
    """Return ``ids`` as a slice if they are consecutive and ascending, else as an index array.

    The A1 model's motors, joints and dofs are consecutive: a slice indexes a MuJoCo array
    several times faster than an index array, and selects the same elements.
    """
    array = np.asarray(ids, dtype=np.intp)
    if array.size and np.array_equal(array, np.arange(array[0], array[0] + array.size)):
        return slice(int(array[0]), int(array[0]) + array.size)
    return array


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sensor = model.sensor(name)
    start = int(sensor.adr[0])
    return slice(start, start + int(sensor.dim[0]))


def _use_motor_driver_law(
    model: mujoco.MjModel, actuator_ids: np.ndarray, torque_limit_nm: np.ndarray
) -> None:
    """Turn the torque motors into affine PD actuators integrated implicitly (module docstring).

    Args:
        model: the model to reconfigure (the core's own).
        actuator_ids: (12,) the motors, SDK order.
        torque_limit_nm: (12,) their torque limits [N m]: MuJoCo's force clamp is set to them.
    """
    if not np.all(model.actuator_gear[actuator_ids, 0] == 1.0):
        raise ValueError("the model's motors must drive their joints with gear 1")
    if not np.all(torque_limit_nm > 0.0):
        raise ValueError(f"motor torque limits must be positive, got {torque_limit_nm}")
    model.actuator_biastype[actuator_ids] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_biasprm[actuator_ids, :] = 0.0
    model.actuator_ctrllimited[actuator_ids] = 0  # ctrl carries the law plus Kd+ dq
    model.actuator_forcelimited[actuator_ids] = 1  # the motor torque clamp
    model.actuator_forcerange[actuator_ids, 0] = -torque_limit_nm
    model.actuator_forcerange[actuator_ids, 1] = torque_limit_nm
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST


class SimCore:
    """A MuJoCo A1 stepped once per LowCmd (see the module docstring).

    Not thread-safe: the owner serializes :meth:`step`, :meth:`reset` and reads of :attr:`data`.
    """

    def __init__(self, sim: SimModel, start_stone: int = 0) -> None:
        """Take ownership of ``sim.model`` (its motors are reconfigured) and stand the robot up.

        Args:
            sim: a model from :func:`a1_sim_bridge.mujoco_model.build_sim_model`, used by this
                core only.
            start_stone: the stone the robot starts standing on.
        """
        self.sim = sim
        self.model = sim.model
        self._actuators = _as_index(sim.actuator_id_sdk)
        self._qpos = _as_index(sim.qpos_adr_sdk)
        self._dof = _as_index(sim.dof_adr_sdk)
        self._torque_limit_nm = np.asarray(sim.torque_limit_nm_sdk)
        self._law_bounds_nm = [LAW_CLIP_FACTOR * limit for limit in self._torque_limit_nm.tolist()]
        _use_motor_driver_law(self.model, np.asarray(sim.actuator_id_sdk), self._torque_limit_nm)
        self._motor_temperature_c = np.full(NUM_MOTOR_SLOTS, SIM_TEMPERATURE_C, dtype=np.int8)
        self._zero_ddq = np.zeros(NUM_MOTOR_SLOTS, dtype=np.int16)
        self._zero_remote = LowState().wireless_remote
        for constant in (self._motor_temperature_c, self._zero_ddq, self._zero_remote):
            constant.setflags(write=False)
        self._imu_velocity = np.empty(6)  # mj_objectVelocity's output: [angular; linear]
        self._step_s = float(self.model.opt.timestep)
        """The physics step [s] (read once: the core owns its model)."""
        self._gravity = self.model.opt.gravity.tolist()
        self._kd_implicit: list[float] | None = None
        """The implicit damping last written to the motors (``None``: unknown)."""
        self._quat = _sensor_slice(self.model, IMU_QUAT_SENSOR)
        self._gyro = _sensor_slice(self.model, IMU_GYRO_SENSOR)
        self.data = mujoco.MjData(self.model)
        self._warning_counts = self.data.warning.number
        """MuJoCo's warning counters (a live view of the data's: one read per step)."""
        self.start_stone = start_stone
        self.steps = 0
        """Commands applied (= 1 ms steps) since the last reset."""
        self.last_law_nm: np.ndarray | None = None
        """(12,) the motor law of the last step before the clamp (SDK order; ``None``: none)."""
        self.fault: str | None = None
        """Why the core is faulted (module docstring), or ``None``."""
        self._faults = 0
        self._warnings_total = np.zeros(len(MUJOCO_WARNING_NAMES), dtype=np.int64)
        self._warnings_seen = np.zeros(len(MUJOCO_WARNING_NAMES), dtype=np.int64)
        self._warnings_seen_bytes = b""
        self.reset()

    @property
    def timestep_s(self) -> float:
        """Physics step per command [s] (the model's, 1 ms)."""
        return float(self.model.opt.timestep)

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the robot stood at rest [s]."""
        return float(self.data.time)

    def health(self) -> SimHealth:
        """Return the fault state and the MuJoCo warning counts since the core was built."""
        return SimHealth(
            fault=self.fault,
            faults=self._faults,
            mujoco_warnings=dict(zip(MUJOCO_WARNING_NAMES, self._warnings_total.tolist(),
                                     strict=True)),
        )

    def reset(self, settle_s: float = CONTACT_SETTLE_S) -> None:
        """Stand the robot at rest on the start stone, time 0, motors without torque.

        The robot is placed in the designed stance, feet just touching
        (:func:`a1_sim_bridge.standing.place_standing`), and its contacts settle for
        ``settle_s`` under the standing command (:func:`a1_sim_bridge.standing.standing_lowcmd`)
        through the motor law, with :data:`~a1_sim_bridge.standing.SETTLE_DAMPING` on every
        degree of freedom; then the velocities and the time are zeroed. The settle is only the
        feet sinking into the soft contacts: capped at ``CONTACT_SETTLE_S`` so a stance check
        measured from the designed height cannot hide a sag in it. Clears a fault.

        Raises:
            ValueError: if ``settle_s`` is not in ``[0, CONTACT_SETTLE_S]``.
            SimulationFaultError: if standing up was itself unstable.
        """
        if not 0.0 <= settle_s <= CONTACT_SETTLE_S:
            raise ValueError(f"settle_s must be in [0, {CONTACT_SETTLE_S}] s, got {settle_s}")
        model, data = self.model, self.data
        self._warnings_seen[:] = 0  # mj_resetData clears MuJoCo's counters
        place_standing(self.sim, data, self.start_stone)
        standing = standing_lowcmd(self.sim, self.start_stone)
        model_damping = model.dof_damping.copy()
        model.dof_damping[:] = SETTLE_DAMPING
        try:
            for _ in range(round(settle_s / model.opt.timestep)):
                self._command_motors(standing)
                mujoco.mj_step(model, data)
        finally:
            model.dof_damping[:] = model_damping
        data.qvel[:] = 0.0
        data.time = 0.0
        mujoco.mj_forward(model, data)
        model.actuator_biasprm[self._actuators, :] = 0.0
        self._kd_implicit = None
        data.ctrl[:] = 0.0
        self.steps = 0
        self.last_law_nm = None
        self.fault = None
        self._check_health(time_before_s=-math.inf, when="standing the robot up")

    def step(self, cmd: LowCmd) -> LowState:
        """Apply ``cmd`` for one physics step and return the robot's state after it.

        Raises:
            CommandValueError: if the command holds a NaN target (nothing is stepped).
            SimulationFaultError: if the simulation is or became invalid (no state; module
                docstring).
        """
        if self.fault is not None:
            raise SimulationFaultError(self.fault)
        model, data = self.model, self.data
        self.last_law_nm = np.array(self._command_motors(cmd))
        time_before_s = data.time
        imu_rotation = data.site_xmat[self.sim.imu_site_id].tolist()  # (9,) R, row-major
        imu_velocity_before = self._imu_site_linear_velocity()
        # The previous mj_step1 (or reset's mj_forward) computed positions, velocities and
        # contacts at time t; mj_step2 applies the command, solves contacts and integrates to
        # t + dt. Forces and accelerations of the step are read before mj_step1 moves the
        # kinematics, contacts and position/velocity sensors on to t + dt.
        mujoco.mj_step2(model, data)
        foot_force_n = foot_contact_forces_n(self.sim, data)
        tau_est = np.zeros(NUM_MOTOR_SLOTS)
        tau_est[:NUM_MOTORS] = data.actuator_force[self._actuators]
        mujoco.mj_step1(model, data)
        timestep_s = self._step_s
        # R^T (a - g) in plain floats, a = (v(t + dt) - v(t)) / dt (the same operations as
        # the numpy expression, without its calls on 3-vectors)
        gx, gy, gz = self._gravity
        (ax, ay, az), (bx, by, bz) = self._imu_site_linear_velocity(), imu_velocity_before
        fx = (ax - bx) / timestep_s - gx
        fy = (ay - by) / timestep_s - gy
        fz = (az - bz) / timestep_s - gz
        r = imu_rotation
        accelerometer = [r[0] * fx + r[3] * fy + r[6] * fz, r[1] * fx + r[4] * fy + r[7] * fz,
                         r[2] * fx + r[5] * fy + r[8] * fz]
        warnings = self._warning_counts.tobytes()
        if data.time <= time_before_s or warnings != self._warnings_seen_bytes:
            self._check_health(time_before_s, when="a step")
        sensors = data.sensordata.tolist()
        # one sum is finite exactly when every term is (short of an overflow past 1e308, a
        # broken state anyway): one test instead of one per value
        if not math.isfinite(sum(sensors) + sum(accelerometer) + sum(foot_force_n.tolist())):
            self._fail("a step produced a non-finite sensor reading")
        self.steps += 1
        return self._low_state(cmd, tau_est, np.array(accelerometer), foot_force_n, sensors)

    def _command_motors(self, cmd: LowCmd) -> list[float]:
        """Hand ``cmd``'s motor law at the state now to MuJoCo (module docstring); returns it.

        Raises:
            CommandValueError: if the command holds a NaN target (nothing is written).
        """
        data = self.data
        law, ctrl, kd_implicit = _motor_law(cmd, data.qpos[self._qpos].tolist(),
                                            data.qvel[self._dof].tolist(), self._law_bounds_nm)
        if kd_implicit != self._kd_implicit:  # the gains change with the phase, not each step
            self.model.actuator_biasprm[self._actuators, 2] = [-kd for kd in kd_implicit]
            self._kd_implicit = kd_implicit
        data.ctrl[self._actuators] = ctrl
        return law

    def _imu_site_linear_velocity(self) -> list[float]:
        """The IMU site's linear velocity (3,) in the world, from the last velocity stage."""
        velocity = self._imu_velocity  # [angular; linear], world orientation, at the site
        mujoco.mj_objectVelocity(
            self.model, self.data, _SITE, self.sim.imu_site_id, velocity, 0
        )
        return velocity[3:].tolist()

    def _check_health(self, time_before_s: float, when: str) -> None:
        """Count new MuJoCo warnings; fault on an instability or a reset (module docstring)."""
        data = self.data
        now = data.warning.number.astype(np.int64)
        # MuJoCo's reset zeroes its counters before it counts the warning that caused it.
        new = np.where(now >= self._warnings_seen, now - self._warnings_seen, now)
        self._warnings_total += new
        self._warnings_seen = now
        self._warnings_seen_bytes = data.warning.number.tobytes()
        reasons = []
        for index in _FAULT_WARNING_INDICES[new[_FAULT_WARNING_INDICES] > 0]:
            text = mujoco.mju_warningText(int(index), int(data.warning.lastinfo[index]))
            reasons.append(f"MuJoCo {MUJOCO_WARNING_NAMES[index]}: {text}")
        if data.time <= time_before_s:
            reasons.append(
                f"simulated time went back from {time_before_s:.6f} s to {data.time:.6f} s "
                "(MuJoCo reset the state)"
            )
        if reasons:
            self._fail(f"{when} at t = {max(time_before_s, 0.0):.3f} s: " + "; ".join(reasons))

    def _fail(self, reason: str) -> None:
        self.fault = reason
        self._faults += 1
        raise SimulationFaultError(reason)

    def _low_state(
        self,
        cmd: LowCmd,
        tau_est: np.ndarray,
        accelerometer: np.ndarray,
        foot_force_n: np.ndarray,
        sensors: list[float],
    ) -> LowState:
        """Return the LowState after a step; ``tau_est`` (20,) and the arrays become its own.

        ``sensors``: the model's sensor data after the step, as floats (the IMU's are read
        from it).
        """
        data = self.data
        q = np.zeros(NUM_MOTOR_SLOTS)
        dq = np.zeros(NUM_MOTOR_SLOTS)
        q[:NUM_MOTORS] = data.qpos[self._qpos]
        dq[:NUM_MOTORS] = data.qvel[self._dof]
        quaternion = sensors[self._quat]
        return LowState(
            imu_quaternion=np.array(quaternion),
            imu_gyroscope=np.array(sensors[self._gyro]),
            imu_accelerometer=accelerometer,
            imu_rpy=rpy_from_quaternion(quaternion),
            imu_temperature=SIM_TEMPERATURE_C,
            mode=np.array(cmd.mode, dtype=np.uint8),
            q=q,
            dq=dq,
            ddq=self._zero_ddq,
            tau_est=tau_est,
            q_raw=q.copy(),
            dq_raw=dq.copy(),
            ddq_raw=self._zero_ddq,
            motor_temperature=self._motor_temperature_c,
            foot_force=(foot_force_n if FOOT_FORCE_COUNTS_PER_NEWTON == 1.0  # x 1.0: as is
                        else np.multiply(foot_force_n, FOOT_FORCE_COUNTS_PER_NEWTON)),
            tick=round(data.time * MICROSECONDS_PER_SECOND) % _U32,
            wireless_remote=self._zero_remote,
        )

    def trunk_pose(self) -> list[float]:
        """Return the trunk's true ``[x, y, z, qw, qx, qy, qz]`` now (world frame; m).

        Plain floats: the per-step judge's read, without :meth:`ground_truth`'s copies and
        rotation.
        """
        root_q = self.sim.root_qpos_adr
        return self.data.qpos[root_q : root_q + 7].tolist()

    def trunk_linear_velocity(self) -> list[float]:
        """Return the trunk origin's true velocity ``[vx, vy, vz]`` now (world frame; m/s)."""
        root_v = self.sim.root_dof_adr
        return self.data.qvel[root_v : root_v + 3].tolist()

    def ground_truth(self) -> GroundTruth:
        """Return the trunk's true pose and twist now (world frame)."""
        data = self.data
        root_q = self.sim.root_qpos_adr
        root_v = self.sim.root_dof_adr
        quaternion = data.qpos[root_q + 3 : root_q + 7].copy()
        # A free joint's qvel: world-frame linear velocity, then body-frame angular velocity.
        angular_world = rotation_matrix(quaternion) @ data.qvel[root_v + 3 : root_v + 6]
        return GroundTruth(
            sim_time_s=float(data.time),
            position_m=data.qpos[root_q : root_q + 3].copy(),
            quaternion_wxyz=quaternion,
            linear_velocity_m_s=data.qvel[root_v : root_v + 3].copy(),
            angular_velocity_rad_s=angular_world,
        )

    def stone_boxes(self) -> tuple[StoneBox, ...]:
        """Return each stone's true solid: its column, or for flat ground a slab at its top.

        The slab is :data:`FLAT_GROUND_SLAB_M` thick.
        """
        model = self.model
        boxes = []
        for i, stone in enumerate(self.sim.stones):
            if len(self.sim.stone_geom_ids):
                geom = int(self.sim.stone_geom_ids[i])
                center = model.geom_pos[geom].copy()
                size = 2.0 * model.geom_size[geom]
            else:
                center = np.array(
                    [stone.center_x_m, 0.0, stone.top_z_m - 0.5 * FLAT_GROUND_SLAB_M]
                )
                size = np.array([stone.length_m, stone.width_m, FLAT_GROUND_SLAB_M])
            boxes.append(StoneBox(index=stone.index, center_m=center, size_m=size))
        return tuple(boxes)


def true_course(sim: SimModel) -> dict[str, object]:
    """Return the course as the simulator built it, JSON-ready (for evaluation only)."""
    course = sim.course
    return {
        "name": course.name,
        "distances_m": list(course.distances_m),
        "heights_m": list(course.heights_m),
        "payload_kg": course.payload_kg,
        "front_box_height_m": course.front_box_height_m,
        "margin_m": course.margin_m,
        "stone_width_m": course.stone_width_m,
        "flat_ground": course.flat_ground,
        "landing_tolerance_m": course.landing_tolerance_m,
        "robot_variant": sim.variant.name,
        "stones": [
            {
                "index": stone.index,
                "center_x_m": stone.center_x_m,
                "top_z_m": stone.top_z_m,
                "length_m": stone.length_m,
                "width_m": stone.width_m,
                "front_foothold_x_m": stone.front_foothold_x_m,
                "rear_foothold_x_m": stone.rear_foothold_x_m,
            }
            for stone in sim.stones
        ],
    }
