"""Joint-order maps between the SDK motor order and Pinocchio's order."""

import re

import numpy as np
import pytest

from a1_robot.joint_order import (
    NUM_MOTORS,
    SDK_JOINT_NAMES,
    JointOrderMap,
    permutation,
)
from a1_robot.robot_description import pinocchio_joint_names, pinocchio_model


@pytest.fixture(scope="module")
def pin_map():
    return JointOrderMap(pinocchio_joint_names(pinocchio_model()))


def test_sdk_order_is_fr_fl_rr_rl_hip_thigh_calf():
    assert NUM_MOTORS == 12
    assert SDK_JOINT_NAMES[0] == "FR_hip_joint"
    assert SDK_JOINT_NAMES[2] == "FR_calf_joint"
    assert SDK_JOINT_NAMES[3] == "FL_hip_joint"
    assert SDK_JOINT_NAMES[7] == "RR_thigh_joint"
    assert SDK_JOINT_NAMES[11] == "RL_calf_joint"


def test_pinocchio_names_follow_its_velocity_indices():
    model = pinocchio_model()
    for k, name in enumerate(pinocchio_joint_names(model)):
        assert model.joints[model.getJointId(name)].idx_v == 6 + k


def test_sdk_motor_0_is_pinocchio_index_3(pin_map):
    x_pin = pin_map.from_sdk(np.arange(12.0))
    assert pin_map.other_names[3] == "FR_hip_joint"
    assert x_pin[3] == 0.0  # SDK motor 0 (FR hip)
    assert x_pin[0] == 3.0  # Pinocchio 0 is FL hip = SDK motor 3
    assert pin_map.to_sdk(x_pin)[0] == 0.0


def test_maps_carry_every_name_to_its_place(pin_map):
    sdk = np.array(SDK_JOINT_NAMES)
    other = np.array(pin_map.other_names)
    np.testing.assert_array_equal(sdk[pin_map.sdk_to_other], other)
    np.testing.assert_array_equal(other[pin_map.other_to_sdk], sdk)


def test_maps_round_trip(pin_map):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, 3, 12))
    np.testing.assert_array_equal(pin_map.to_sdk(pin_map.from_sdk(x)), x)
    np.testing.assert_array_equal(pin_map.from_sdk(pin_map.to_sdk(x)), x)
    assert not np.array_equal(pin_map.from_sdk(x), x)


def test_permutation_rejects_mismatched_names():
    with pytest.raises(ValueError, match="joint name lists differ"):
        permutation(["a", "b"], ["a", "c"])
    with pytest.raises(ValueError, match="joint name lists differ"):
        permutation(["a", "a"], ["a", "a"])
    with pytest.raises(ValueError, match="joint name lists differ"):
        JointOrderMap(SDK_JOINT_NAMES[:11])


@pytest.mark.parametrize("shape", [(11,), (13,), (12, 3), (), (0,)])
def test_maps_refuse_an_array_whose_last_axis_is_not_12(pin_map, shape):
    bad = np.zeros(shape)
    for convert in (pin_map.to_sdk, pin_map.from_sdk):
        with pytest.raises(ValueError, match=re.escape(f"12 joints, got shape {shape}")):
            convert(bad)


def test_maps_reorder_batches_along_the_last_axis(pin_map):
    batch = np.arange(36.0).reshape(3, 12)
    np.testing.assert_array_equal(pin_map.to_sdk(pin_map.from_sdk(batch)), batch)
    np.testing.assert_array_equal(pin_map.from_sdk(batch)[1], pin_map.from_sdk(batch[1]))
