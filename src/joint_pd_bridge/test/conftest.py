"""Fixtures of the estimator's unit tests: synthetic LowStates of the robot standing still."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from a1_robot.joint_order import NUM_MOTORS
from a1_robot.lowlevel import LowState
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import RobotConfig, load_robot_config
from joint_pd_bridge.estimator_settings import EstimatorSettings, load_estimator_settings

TICK_STEP_US = 1000
"""1 ms between LowStates, as at 1 kHz."""
STANDING_FORCE_COUNTS = 40
"""Each foot's force of the robot standing (well above the touchdown threshold)."""

StandingState = Callable[..., LowState]


@pytest.fixture(scope="session")
def robot() -> RobotConfig:
    return load_robot_config()


@pytest.fixture(scope="session")
def planar_model() -> PlanarModel:
    return PlanarModel()


@pytest.fixture(scope="session")
def estimator_settings() -> EstimatorSettings:
    return load_estimator_settings()


@pytest.fixture(scope="session")
def standing_state(robot: RobotConfig, planar_model: PlanarModel) -> StandingState:
    """``standing_state(tick, quaternion_wxyz=..., foot_force=...)``: the robot standing still.

    The joints at the configured stance angles, at rest; the accelerometer reads gravity's
    reaction (world +z in the body frame); each foot pushes :data:`STANDING_FORCE_COUNTS`
    unless ``foot_force`` says otherwise.
    """
    gravity = planar_model.params.gravity_m_s2

    def make(tick: int, quaternion_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
             foot_force: tuple[int, int, int, int] | None = None) -> LowState:
        state = LowState()
        state.q[:NUM_MOTORS] = robot.stance_joint_angles_sdk()
        state.imu_quaternion = np.array(quaternion_wxyz, dtype=np.float64)
        w, x, y, z = quaternion_wxyz
        state.imu_accelerometer = gravity * np.array(  # the third row of R(q)
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)])
        forces = (STANDING_FORCE_COUNTS,) * 4 if foot_force is None else foot_force
        state.foot_force = np.array(forces, dtype=np.int16)
        state.tick = tick
        return state

    return make
