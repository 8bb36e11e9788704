"""The simulated A1 as the wire sees it: one LowCmd in, one 1 ms MuJoCo step, one LowState out.

Pure (no rclpy, no sockets): :class:`SimCore` is shared by the UDP server of ``sim_node`` and by
any in-process harness, so both step the same robot the same way.

Motors (per SDK motor 0..11; slots 12..19 are ignored), as the A1's motor drivers apply a
command:

- mode ``MODE_SERVO`` (0x0A): ``tau + Kp (q_des - q) + Kd (dq_des - dq)``, clamped to the motor
  torque limit (33.5 N m, from the model). ``|q_des| >= POS_STOP_F`` disables the position term,
  ``|dq_des| >= VEL_STOP_F`` the velocity term.
- any other mode (0 = off, and modes this simulator does not know): no torque.

The drivers close that loop at tens of kHz, far above the 1 kHz command rate. To keep that
property with 1 ms steps the law is handed to MuJoCo as an affine actuator,
``force = ctrl - Kp q - Kd dq`` with ``ctrl = tau + Kp q_des + Kd dq_des``, integrated with
``implicitfast``: the damping term is implicit, so any ``Kd`` is stable (an explicit 1 ms law
goes unstable above ``Kd`` ~ 9 N m s/rad on the A1's calf with its foot in the air), and MuJoCo
leaves a saturated motor out of the implicit term, so the clamp is exact. :class:`SimCore`
therefore switches its own copy of the model's motors to affine bias without a control limit
(the force limit stays) and its integrator to ``implicitfast``.

LowState, after each step (SDK order; legs FR, FL, RR, RL):

- ``q``, ``dq`` (and ``q_raw``, ``dq_raw``, the same values): the joints after the step.
- ``tau_est``: the torque each motor applied during the step (after the clamp).
- IMU from the model's IMU site sensors: ``imu_quaternion`` (w, x, y, z) and ``imu_gyroscope``
  (body frame, rad/s) after the step; ``imu_rpy`` = roll, pitch, yaw (Z-Y-X Euler angles of the
  quaternion; positive pitch lowers the nose, as in :mod:`a1_robot.planar_model`);
  ``imu_accelerometer``: specific force in the body frame during the step (MuJoCo's
  accelerometer: +9.81 along body z standing level at rest, 0 in free fall).
- ``foot_force``: the normal contact force of the terrain on each foot during the step, in
  counts of :data:`FOOT_FORCE_COUNTS_PER_NEWTON` (1 count = 1 N). The real A1's foot sensors
  are uncalibrated raw values that drift; only the simulator has this scale.
- ``tick``: simulated time in microseconds (u32, wraps after ~71.6 min); ``mode``: the
  commanded modes; ``ddq``, ``ddq_raw``: 0 (raw, unscaled on the real robot); temperatures:
  :data:`SIM_TEMPERATURE_C`.

The robot starts standing at rest on a stone (:func:`mujoco_model.reset_standing`) and does not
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
from a1_sim_bridge.contact_queries import foot_contact_forces_n
from a1_sim_bridge.mujoco_model import (
    IMU_ACCELEROMETER_SENSOR,
    IMU_GYRO_SENSOR,
    IMU_QUAT_SENSOR,
    SimModel,
    reset_standing,
)

FOOT_FORCE_COUNTS_PER_NEWTON = 1.0
"""Scale of the simulated ``footForce``: counts per newton of foot normal force."""
SIM_TEMPERATURE_C = 25
"""Temperature the simulated IMU and motors report [deg C]."""
MICROSECONDS_PER_SECOND = 1_000_000
_U32 = 2**32


@dataclass(frozen=True)
class MotorTargets:
    """A LowCmd reduced to what MuJoCo applies per motor (SDK order, (12,) each).

    ``force = ctrl_nm - kp * q - kd * dq``, clamped to the motor limit.
    """

    ctrl_nm: np.ndarray
    kp: np.ndarray
    kd: np.ndarray


def motor_targets(cmd: LowCmd) -> MotorTargets:
    """Return the per-motor affine law of ``cmd`` for SDK motors 0..11 (see the module docstring).

    Raises:
        CommandValueError: if a q or dq of motors 0..11 is NaN (a target no motor can follow).
    """
    q_des = cmd.q[:NUM_MOTORS]
    dq_des = cmd.dq[:NUM_MOTORS]
    if np.isnan(q_des).any() or np.isnan(dq_des).any():
        raise CommandValueError("LowCmd q or dq of motors 0..11 is NaN")
    servo = cmd.mode[:NUM_MOTORS] == MODE_SERVO
    position_on = servo & (np.abs(q_des) < POS_STOP_F)
    velocity_on = servo & (np.abs(dq_des) < VEL_STOP_F)
    kp = np.where(position_on, cmd.kp[:NUM_MOTORS], 0.0)
    kd = np.where(velocity_on, cmd.kd[:NUM_MOTORS], 0.0)
    ctrl = (
        np.where(servo, cmd.tau[:NUM_MOTORS], 0.0)
        + kp * np.where(position_on, q_des, 0.0)
        + kd * np.where(velocity_on, dq_des, 0.0)
    )
    return MotorTargets(ctrl_nm=ctrl, kp=kp, kd=kd)


def rpy_from_quaternion(quaternion_wxyz: np.ndarray) -> np.ndarray:
    """Return roll, pitch, yaw [rad] (Z-Y-X Euler angles) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in quaternion_wxyz)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


@dataclass(frozen=True)
class GroundTruth:
    """The trunk's true state (world frame, SI units), for evaluation only.

    Attributes:
        sim_time_s: simulated time.
        position_m: (3,) trunk body origin.
        quaternion_wxyz: (4,) trunk orientation.
        linear_velocity_mps: (3,) velocity of the trunk body origin, world frame.
        angular_velocity_radps: (3,) trunk angular velocity, world frame.
    """

    sim_time_s: float
    position_m: np.ndarray
    quaternion_wxyz: np.ndarray
    linear_velocity_mps: np.ndarray
    angular_velocity_radps: np.ndarray


@dataclass(frozen=True)
class StoneBox:
    """One stone's true solid as a box (world frame): centre and full size, metres."""

    index: int
    center_m: np.ndarray
    size_m: np.ndarray


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sensor = model.sensor(name)
    start = int(sensor.adr[0])
    return slice(start, start + int(sensor.dim[0]))


def _use_motor_driver_law(model: mujoco.MjModel, actuator_ids: np.ndarray) -> None:
    """Turn the torque motors into affine PD actuators integrated implicitly (module docstring)."""
    model.actuator_biastype[actuator_ids] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_biasprm[actuator_ids, :] = 0.0
    model.actuator_ctrllimited[actuator_ids] = 0  # ctrl carries Kp q_des + Kd dq_des too
    if not np.all(model.actuator_forcelimited[actuator_ids]):
        raise ValueError("the model's motors must be force limited (the motor torque clamp)")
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
        self._actuators = np.asarray(sim.actuator_id_sdk)
        self._qpos = np.asarray(sim.qpos_adr_sdk)
        self._dof = np.asarray(sim.dof_adr_sdk)
        _use_motor_driver_law(self.model, self._actuators)
        self._quat = _sensor_slice(self.model, IMU_QUAT_SENSOR)
        self._gyro = _sensor_slice(self.model, IMU_GYRO_SENSOR)
        self._accelerometer = _sensor_slice(self.model, IMU_ACCELEROMETER_SENSOR)
        self.data = mujoco.MjData(self.model)
        self.start_stone = start_stone
        self.steps = 0
        """Commands applied (= 1 ms steps) since the last reset."""
        self.reset()

    @property
    def timestep_s(self) -> float:
        """Physics step per command [s] (the model's, 1 ms)."""
        return float(self.model.opt.timestep)

    @property
    def sim_time_s(self) -> float:
        """Simulated time since the robot stood at rest [s]."""
        return float(self.data.time)

    def reset(self) -> None:
        """Stand the robot at rest on the start stone, time 0, motors without torque."""
        self.model.actuator_biasprm[self._actuators, :] = 0.0
        reset_standing(self.sim, self.data, self.start_stone)
        self.data.ctrl[:] = 0.0
        self.steps = 0

    def step(self, cmd: LowCmd) -> LowState:
        """Apply ``cmd`` for one physics step and return the robot's state after it.

        Raises:
            CommandValueError: if the command holds a NaN target (nothing is stepped).
        """
        targets = motor_targets(cmd)
        model, data = self.model, self.data
        model.actuator_biasprm[self._actuators, 1] = -targets.kp
        model.actuator_biasprm[self._actuators, 2] = -targets.kd
        data.ctrl[self._actuators] = targets.ctrl_nm
        # The previous mj_step1 (or reset's mj_forward) computed positions, velocities and
        # contacts at time t; mj_step2 applies the command, solves contacts and integrates to
        # t + dt. Forces and accelerations of the step are read before mj_step1 moves the
        # kinematics, contacts and position/velocity sensors on to t + dt.
        mujoco.mj_step2(model, data)
        foot_force_n = foot_contact_forces_n(self.sim, data)
        accelerometer = data.sensordata[self._accelerometer].copy()
        tau_applied = data.actuator_force[self._actuators].copy()
        mujoco.mj_step1(model, data)
        self.steps += 1
        return self._low_state(cmd, tau_applied, accelerometer, foot_force_n)

    def _low_state(
        self,
        cmd: LowCmd,
        tau_applied: np.ndarray,
        accelerometer: np.ndarray,
        foot_force_n: np.ndarray,
    ) -> LowState:
        data = self.data
        q = np.zeros(NUM_MOTOR_SLOTS)
        dq = np.zeros(NUM_MOTOR_SLOTS)
        tau_est = np.zeros(NUM_MOTOR_SLOTS)
        q[:NUM_MOTORS] = data.qpos[self._qpos]
        dq[:NUM_MOTORS] = data.qvel[self._dof]
        tau_est[:NUM_MOTORS] = tau_applied
        quaternion = data.sensordata[self._quat].copy()
        return LowState(
            imu_quaternion=quaternion,
            imu_gyroscope=data.sensordata[self._gyro].copy(),
            imu_accelerometer=accelerometer,
            imu_rpy=rpy_from_quaternion(quaternion),
            imu_temperature=SIM_TEMPERATURE_C,
            mode=np.array(cmd.mode, dtype=np.uint8),
            q=q,
            dq=dq,
            tau_est=tau_est,
            q_raw=q.copy(),
            dq_raw=dq.copy(),
            motor_temperature=np.full(NUM_MOTOR_SLOTS, SIM_TEMPERATURE_C, dtype=np.int8),
            foot_force=np.asarray(foot_force_n) * FOOT_FORCE_COUNTS_PER_NEWTON,
            tick=round(data.time * MICROSECONDS_PER_SECOND) % _U32,
        )

    def ground_truth(self) -> GroundTruth:
        """Return the trunk's true pose and twist now (world frame)."""
        data = self.data
        root_q = self.sim.root_qpos_adr
        root_v = self.sim.root_dof_adr
        quaternion = data.qpos[root_q + 3 : root_q + 7].copy()
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, quaternion)
        # A free joint's qvel: world-frame linear velocity, then body-frame angular velocity.
        angular_world = rotation.reshape(3, 3) @ data.qvel[root_v + 3 : root_v + 6]
        return GroundTruth(
            sim_time_s=float(data.time),
            position_m=data.qpos[root_q : root_q + 3].copy(),
            quaternion_wxyz=quaternion,
            linear_velocity_mps=data.qvel[root_v : root_v + 3].copy(),
            angular_velocity_radps=angular_world,
        )

    def stone_boxes(self) -> tuple[StoneBox, ...]:
        """Return each stone's true solid: its column, or for flat ground a 1 cm slab at its top."""
        model = self.model
        boxes = []
        for i, stone in enumerate(self.sim.stones):
            if len(self.sim.stone_geom_ids):
                geom = int(self.sim.stone_geom_ids[i])
                center = model.geom_pos[geom].copy()
                size = 2.0 * model.geom_size[geom]
            else:
                slab_m = 0.01
                center = np.array([stone.center_x_m, 0.0, stone.top_z_m - 0.5 * slab_m])
                size = np.array([stone.length_m, stone.width_m, slab_m])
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
