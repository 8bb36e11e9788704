"""The estimator-backed planar state source: the estimate's numbers, or the fallback."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.jump_reference import JumpReference
from a1_robot.orientation import rpy_from_quaternion, yaw_from_quaternion
from a1_robot.planar_model import PlanarModel
from a1_robot.stance_command import stance_lowcmd
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore
from joint_pd_bridge.controller_config import load_controller_config
from joint_pd_bridge.estimated_state import (
    EstimatedStateSource,
    expected_pair_contact,
    lateral_from_estimate,
)
from joint_pd_bridge.estimator_settings import load_estimator_settings
from joint_pd_bridge.jump_controller import JumpController
from joint_pd_bridge.planar_state import StateError
from joint_pd_bridge.reference_tracker import ReferenceTracker
from joint_pd_bridge.state_estimator import StateEstimator

PERIOD_S = 0.001


@pytest.fixture(scope="module")
def model() -> PlanarModel:
    return PlanarModel()


def standing_core() -> SimCore:
    course = course_from_mapping({"distances_m": [0.6], "flat_ground": True}, "test")
    return SimCore(build_sim_model(course))


def about_z(yaw_rad: float) -> np.ndarray:
    return np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])


def test_a_valid_estimate_gives_its_own_numbers_and_a_heading_hold(model):
    core = standing_core()
    cmd = stance_lowcmd(core.sim.robot)
    calls = []
    source = EstimatedStateSource(
        StateEstimator(load_estimator_settings(), PERIOD_S, model),
        expected_contact=lambda: calls.append(1) or (True, True),
    )
    for _ in range(20):
        state = source.read(core.step(cmd))
    estimate = source.last
    assert len(calls) == 20  # asked once per read
    np.testing.assert_array_equal(state.q, estimate.q)
    np.testing.assert_array_equal(state.v, estimate.v)
    np.testing.assert_array_equal(state.foot_contact, estimate.foot_contact_sdk)
    np.testing.assert_array_equal(state.pair_contact_any, estimate.contact)
    assert state.lateral is not None and state.lateral.y_m == 0.0  # y is not estimated
    assert state.lateral.yaw_rad == pytest.approx(
        yaw_from_quaternion(estimate.quaternion_wxyz), abs=1e-12)
    # the course's frame: the truth's x, z within the estimator's mm
    truth = core.ground_truth()
    assert state.q[0] == pytest.approx(truth.position_m[0], abs=2e-3)
    assert state.q[1] == pytest.approx(truth.position_m[2], abs=2e-3)
    assert state.lateral.yaw_rad == pytest.approx(
        rpy_from_quaternion(truth.quaternion_wxyz)[2], abs=1e-3)


def test_yaw_and_its_world_rate():
    def lateral(quaternion_wxyz: np.ndarray, gyroscope_body_rad_s: list[float]):
        """The lateral state of an estimate with this orientation and body rate (y, v_y: 0)."""
        return lateral_from_estimate(SimpleNamespace(  # the two fields it reads
            quaternion_wxyz=quaternion_wxyz,
            angular_velocity_body_rad_s=np.array(gyroscope_body_rad_s)))

    assert lateral(about_z(0.4), [0.0, 0.0, 0.0]).yaw_rad == pytest.approx(0.4, abs=1e-12)
    # a body turning about its own z while pitched 90 deg nose-down (its z along world +x)
    # turns about world +x: a roll rate, no yaw
    pitched = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])
    turning = lateral(pitched, [0.0, 0.0, 1.0])
    assert turning.yaw_rate_rad_s == pytest.approx(0.0, abs=1e-12)
    assert turning.roll_rate_rad_s == pytest.approx(1.0, abs=1e-12)
    assert lateral(pitched, [-1.0, 0.0, 0.0]).yaw_rate_rad_s == pytest.approx(1.0, abs=1e-12)
    assert lateral(about_z(1.0), [0.0, 0.0, 0.7]).yaw_rate_rad_s == pytest.approx(0.7)


def test_an_invalid_estimate_raises_and_the_controller_falls_back(model):
    core = standing_core()
    source = EstimatedStateSource(StateEstimator(load_estimator_settings(), PERIOD_S, model))
    state = core.step(stance_lowcmd(core.sim.robot))
    state.foot_force = np.zeros(4)  # never initialized: no estimate at all
    with pytest.raises(StateError, match=r"not valid.*initialized False"):
        source.read(state)
    assert not source.last.valid
    controller = JumpController(model, core.sim.robot, load_controller_config(), 0.1)
    output = controller.fallback("no state")
    stance = stance_lowcmd(core.sim.robot)
    np.testing.assert_allclose(output.cmd.q, stance.q)
    assert output.fault == "no state"


def test_an_estimate_too_old_raises(model):
    core = standing_core()
    cmd = stance_lowcmd(core.sim.robot)
    estimator = StateEstimator(load_estimator_settings(), PERIOD_S, model)
    source = EstimatedStateSource(estimator)
    source.read(core.step(cmd))
    good = core.step(cmd)
    limit = round(estimator.settings.max_age_s / PERIOD_S)
    bad = dataclasses.replace(good, imu_quaternion=np.zeros(4))
    # every message names the age: valid while younger than the limit (the predicted state),
    # refused at it (one tick of float accumulation either way)
    for _ in range(limit - 1):
        assert source.read(bad).q.shape == (7,)
    with pytest.raises(StateError, match="age"):
        for _ in range(3):
            source.read(bad)
    assert source.last.age_s >= estimator.settings.max_age_s - 1e-9
    assert source.read(core.step(cmd)).q.shape == (7,)  # valid again with real data


def _reference(contact: np.ndarray) -> JumpReference:
    n = len(contact)
    t = np.arange(n) * 0.01
    return JumpReference(jump_index=0, distance_m=0.6, start_time_s=0.0, kind="start", t=t,
                         q=np.zeros((n, 7)), dq=np.zeros((n, 7)), tau=np.zeros((n, 4)),
                         f=np.zeros((n, 4)), contact=contact)


def test_the_expected_contact_is_the_reference_phase():
    tracker = ReferenceTracker(0.05, reanchor_window_s=0.02)
    assert expected_pair_contact(tracker, 0.0) == (True, True)  # waiting: standing
    contact = np.array([[True, True], [False, True], [False, False], [False, False]])
    tracker.add(_reference(contact))
    tracker.update(0.0, np.array([True, True]), 0.0)
    assert expected_pair_contact(tracker, 0.0) == (True, True)
    assert expected_pair_contact(tracker, 0.01) == (False, True)
    assert expected_pair_contact(tracker, 0.025) == (False, False)
