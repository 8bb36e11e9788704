"""The standing command: stance targets, standing gains, gravity feed-forward, unused slots idle."""

import dataclasses

import numpy as np
import pytest

from a1_robot.lowlevel import MODE_SERVO, LowCmd, decode_lowcmd, encode_lowcmd
from a1_robot.robot_config import load_robot_config
from a1_robot.robot_description import VARIANTS
from a1_robot.stance_command import stance_lowcmd
from a1_robot.static_stance import static_stance


@pytest.fixture(scope="module")
def robot():
    return load_robot_config()


@pytest.mark.parametrize("gravity_feedforward", [True, False])
def test_motors_servo_to_the_stance_with_the_configured_gains(robot, gravity_feedforward):
    cmd = stance_lowcmd(robot, gravity_feedforward=gravity_feedforward)
    kp, kd = robot.standing_gains_sdk()
    assert np.all(cmd.mode[:12] == MODE_SERVO)
    np.testing.assert_array_equal(cmd.q[:12], robot.stance_joint_angles_sdk())
    np.testing.assert_array_equal(cmd.dq[:12], np.zeros(12))
    np.testing.assert_array_equal(cmd.kp[:12], kp)
    np.testing.assert_array_equal(cmd.kd[:12], kd)
    assert np.all(cmd.kp[:12] > 0) and np.all(cmd.kd[:12] > 0)


def test_the_feed_forward_is_the_static_stance_of_the_configured_robot(robot):
    cmd = stance_lowcmd(robot)
    expected = static_stance(robot.stance_joint_angles_sdk(), robot.variant).joint_torques_nm_sdk
    np.testing.assert_allclose(cmd.tau[:12], expected, rtol=0, atol=1e-12)
    assert np.abs(cmd.tau[:12]).max() > 0.5  # a real load, not zeros


def test_the_feed_forward_follows_the_variant(robot):
    others = [v for v in VARIANTS.values() if v != robot.variant]
    assert others, "need a second variant to compare"
    other = dataclasses.replace(robot, variant=others[0])
    assert not np.allclose(stance_lowcmd(other).tau[:12], stance_lowcmd(robot).tau[:12])


def test_pd_only_leaves_tau_at_zero(robot):
    np.testing.assert_array_equal(stance_lowcmd(robot, gravity_feedforward=False).tau, 0.0)


def test_unused_slots_keep_the_sdk_defaults(robot):
    cmd, default = stance_lowcmd(robot), LowCmd()
    for name in ("mode", "q", "dq", "tau", "kp", "kd"):
        np.testing.assert_array_equal(getattr(cmd, name)[12:], getattr(default, name)[12:], name)


def test_the_command_survives_the_wire(robot):
    cmd = stance_lowcmd(robot)
    wire = decode_lowcmd(encode_lowcmd(cmd))
    np.testing.assert_allclose(wire.q[:12], cmd.q[:12], atol=1e-6)
    np.testing.assert_allclose(wire.tau[:12], cmd.tau[:12], atol=1 / 256)
    np.testing.assert_allclose(wire.kp[:12], cmd.kp[:12], atol=1 / 32)
