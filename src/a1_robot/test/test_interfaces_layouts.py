"""The flat labelled arrays of ``/a1/contacts``, ``/jump/tracker_state``, ``/jump/mpc_torque`` and
``/jump/payload_estimate``: channel counts, the encode/decode round trip and its refusals,
TrackerState, MpcTorque and PayloadEstimate to_array/from_array round trips and refusals, and
the mode and phase lists shared with the PD side's loop and reference tracker."""

import dataclasses

import numpy as np
import pytest

from a1_robot.interfaces import (
    A1_CONTACTS_LAYOUT,
    JUMP_REFERENCE_CHANNELS,
    JUMP_REFERENCE_KINDS,
    LOOP_MODES,
    MPC_TORQUE_LAYOUT,
    PAYLOAD_ESTIMATE_LAYOUT,
    TRACKER_PHASES,
    TRACKER_STATE_LAYOUT,
    ArrayLayoutError,
    MpcTorque,
    MultiArrayDim,
    PayloadEstimate,
    TrackerState,
    decode_channels,
    encode_channels,
)

Q = np.array([0.5, 0.3, -0.05, 0.8, -1.6, 0.75, -1.55])
V = np.array([1.2, -0.3, 0.4, 2.0, -3.0, 4.0, -5.0])


def tracker(**changes) -> TrackerState:
    values = dict(
        stamp_s=12.345, loop_mode="active", state_valid=True, phase="jumping",
        segments_received=3, pending_segments=1, serial=2, jump_index=4, kind="periodic",
        nominal_start_s=11.9, time_in_segment_s=0.445, takeoff_time_s=0.28, support_z_m=0.031,
        mpc_active=True, contact_front=False, contact_rear=True, q=Q.copy(), v=V.copy(),
    )
    values.update(changes)
    return TrackerState(**values)


def assert_same_tracker(a: TrackerState, b: TrackerState) -> None:
    for field in dataclasses.fields(TrackerState):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y, field.name
            assert type(x) is type(y), field.name


# ---- layouts

def test_channel_counts():
    assert A1_CONTACTS_LAYOUT.size == 9  # stamp, 4 contacts, 4 foot forces
    assert TRACKER_STATE_LAYOUT.size == 16 + 7 + 7
    assert MPC_TORQUE_LAYOUT.size == 6  # stamp, serial, 4 delta_tau


def test_layout_channels_are_unique_and_the_planar_names_are_the_references():
    for layout in (A1_CONTACTS_LAYOUT, TRACKER_STATE_LAYOUT, MPC_TORQUE_LAYOUT):
        assert len(set(layout.channels)) == layout.size
    assert TRACKER_STATE_LAYOUT.channels[16:] == JUMP_REFERENCE_CHANNELS.channels[1:15]
    assert A1_CONTACTS_LAYOUT.index("foot_force_RL_n") == 8
    with pytest.raises(KeyError, match="nope"):
        TRACKER_STATE_LAYOUT.index("nope")


def test_loop_modes_are_the_control_loops():
    from joint_pd_bridge import control_loop

    assert LOOP_MODES == (control_loop.INACTIVE, control_loop.STANDING_UP, control_loop.ACTIVE,
                          control_loop.ESTOPPED, control_loop.TRIPPED)
    assert LOOP_MODES == ("inactive", "standing_up", "active", "estopped", "tripped")


def test_tracker_phases_are_the_reference_trackers_in_order():
    from joint_pd_bridge.reference_tracker import TrackerPhase

    assert TRACKER_PHASES == tuple(phase.value for phase in TrackerPhase)


# ---- encode_channels / decode_channels

def test_channels_round_trip():
    values = np.arange(MPC_TORQUE_LAYOUT.size, dtype=np.float64) - 2.5
    dims, offset, data = encode_channels(MPC_TORQUE_LAYOUT, values)
    assert offset == 0 and len(dims) == 1
    assert dims[0].label == "channel:" + ",".join(MPC_TORQUE_LAYOUT.channels)
    assert dims[0].size == dims[0].stride == MPC_TORQUE_LAYOUT.size
    decoded = decode_channels(MPC_TORQUE_LAYOUT, dims, offset, data)
    np.testing.assert_array_equal(decoded, values)
    data[0] = 99.0
    assert decoded[0] == -2.5  # a copy


def test_encode_refuses_the_wrong_length():
    with pytest.raises(ArrayLayoutError, match=r"\(6,\)"):
        encode_channels(MPC_TORQUE_LAYOUT, np.zeros(5))
    with pytest.raises(ArrayLayoutError):
        encode_channels(MPC_TORQUE_LAYOUT, np.zeros((1, 6)))


def test_decode_refuses_another_layouts_labels():
    dims, offset, data = encode_channels(A1_CONTACTS_LAYOUT, np.zeros(A1_CONTACTS_LAYOUT.size))
    with pytest.raises(ArrayLayoutError, match="labels"):
        decode_channels(TRACKER_STATE_LAYOUT, dims, offset, data)
    renamed = [MultiArrayDim(dims[0].label.replace("contact_FR", "contact_XX"), dims[0].size,
                             dims[0].stride)]
    with pytest.raises(ArrayLayoutError, match="labels"):
        decode_channels(A1_CONTACTS_LAYOUT, renamed, offset, data)
    with pytest.raises(ArrayLayoutError, match="labels"):
        decode_channels(A1_CONTACTS_LAYOUT, dims * 2, offset, data)
    with pytest.raises(ArrayLayoutError, match="labels"):
        decode_channels(A1_CONTACTS_LAYOUT, [], offset, data)


def test_decode_refuses_a_wrong_length_size_or_offset():
    layout = A1_CONTACTS_LAYOUT
    dims, offset, data = encode_channels(layout, np.ones(layout.size))
    with pytest.raises(ArrayLayoutError, match="length"):
        decode_channels(layout, dims, offset, data[:-1])
    with pytest.raises(ArrayLayoutError, match="length"):
        decode_channels(layout, dims, offset, np.append(data, 0.0))
    with pytest.raises(ArrayLayoutError, match="offset"):
        decode_channels(layout, dims, 1, data)
    wrong_size = [MultiArrayDim(dims[0].label, layout.size + 1, dims[0].stride)]
    with pytest.raises(ArrayLayoutError):
        decode_channels(layout, wrong_size, offset, data)


# ---- TrackerState

def test_tracker_state_round_trips_through_its_array_and_the_wire_encoding():
    state = tracker()
    values = state.to_array()
    assert values.shape == (TRACKER_STATE_LAYOUT.size,)
    assert values[TRACKER_STATE_LAYOUT.index("loop_mode")] == LOOP_MODES.index("active")
    assert values[TRACKER_STATE_LAYOUT.index("kind")] == JUMP_REFERENCE_KINDS.index("periodic")
    assert values[TRACKER_STATE_LAYOUT.index("contact_front")] == 0.0
    np.testing.assert_array_equal(values[TRACKER_STATE_LAYOUT.index("x_m"):][:7], Q)
    np.testing.assert_array_equal(values[TRACKER_STATE_LAYOUT.index("vx_m_s"):], V)
    assert_same_tracker(TrackerState.from_array(values), state)
    wire = decode_channels(TRACKER_STATE_LAYOUT, *encode_channels(TRACKER_STATE_LAYOUT, values))
    assert_same_tracker(TrackerState.from_array(wire), state)


@pytest.mark.parametrize("mode", LOOP_MODES)
@pytest.mark.parametrize("phase", TRACKER_PHASES)
def test_every_mode_and_phase_round_trips(mode, phase):
    state = tracker(loop_mode=mode, phase=phase)
    assert_same_tracker(TrackerState.from_array(state.to_array()), state)


def test_no_active_reference_and_no_takeoff_round_trip():
    state = tracker(serial=-1, jump_index=-1, kind="start", takeoff_time_s=None,
                    state_valid=False, mpc_active=False, phase="waiting")
    values = state.to_array()
    assert values[TRACKER_STATE_LAYOUT.index("takeoff_time_s")] == -1.0
    back = TrackerState.from_array(values)
    assert back.takeoff_time_s is None and back.serial == -1
    assert_same_tracker(back, state)


def test_a_takeoff_at_time_zero_is_not_none():
    back = TrackerState.from_array(tracker(takeoff_time_s=0.0).to_array())
    assert back.takeoff_time_s == 0.0


def test_from_array_copies_q_and_v():
    values = tracker().to_array()
    back = TrackerState.from_array(values)
    values[16] = 99.0
    assert back.q[0] == Q[0]


@pytest.mark.parametrize("channel", ["stamp_s", "support_z_m", "x_m", "rear_calf_rad_s",
                                     "takeoff_time_s"])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_tracker_state_refuses_a_non_finite_value(channel, bad):
    values = tracker().to_array()
    values[TRACKER_STATE_LAYOUT.index(channel)] = bad
    with pytest.raises(ArrayLayoutError, match="finite"):
        TrackerState.from_array(values)


@pytest.mark.parametrize(
    ("channel", "value"),
    [
        ("loop_mode", len(LOOP_MODES)), ("loop_mode", -1.0), ("loop_mode", 1.5),
        ("phase", len(TRACKER_PHASES)), ("phase", 0.25),
        ("kind", len(JUMP_REFERENCE_KINDS)), ("kind", -1.0), ("kind", 2.5),
    ],
)
def test_tracker_state_refuses_an_index_that_names_nothing(channel, value):
    values = tracker().to_array()
    values[TRACKER_STATE_LAYOUT.index(channel)] = value
    with pytest.raises(ArrayLayoutError, match=channel):
        TrackerState.from_array(values)


def test_tracker_state_refuses_the_wrong_length():
    values = tracker().to_array()
    with pytest.raises(ArrayLayoutError):
        TrackerState.from_array(values[:-1])
    with pytest.raises(ArrayLayoutError):
        TrackerState.from_array(np.append(values, 0.0))


def test_to_array_refuses_a_name_that_is_not_in_the_lists():
    with pytest.raises(ValueError):
        tracker(loop_mode="flying").to_array()


# ---- MpcTorque

def test_mpc_torque_round_trips():
    torque = MpcTorque(stamp_s=3.25, serial=7, delta_tau_nm=np.array([0.5, -1.0, 2.0, -0.25]))
    values = torque.to_array()
    np.testing.assert_array_equal(values, [3.25, 7.0, 0.5, -1.0, 2.0, -0.25])
    wire = decode_channels(MPC_TORQUE_LAYOUT, *encode_channels(MPC_TORQUE_LAYOUT, values))
    back = MpcTorque.from_array(wire)
    assert back.stamp_s == 3.25 and back.serial == 7 and isinstance(back.serial, int)
    np.testing.assert_array_equal(back.delta_tau_nm, torque.delta_tau_nm)


def test_mpc_torque_keeps_non_finite_values_for_the_consumer_and_a_nan_serial_is_none():
    back = MpcTorque.from_array(np.array([1.0, np.nan, np.nan, 0.0, 0.0, np.inf]))
    assert back.serial == -1
    assert np.isnan(back.delta_tau_nm[0]) and np.isinf(back.delta_tau_nm[3])


def test_mpc_torque_refuses_the_wrong_length():
    with pytest.raises(ArrayLayoutError):
        MpcTorque.from_array(np.zeros(5))


# ---- PayloadEstimate

def test_payload_estimate_round_trips():
    estimate = PayloadEstimate(stamp_s=0.95, payload_kg=1.25, window_s=0.3)
    values = estimate.to_array()
    np.testing.assert_array_equal(values, [0.95, 1.25, 0.3])
    wire = decode_channels(PAYLOAD_ESTIMATE_LAYOUT,
                           *encode_channels(PAYLOAD_ESTIMATE_LAYOUT, values))
    assert PayloadEstimate.from_array(wire) == estimate


@pytest.mark.parametrize("values", [np.array([1.0, np.nan, 0.3]), np.array([np.inf, 1.0, 0.3]),
                                    np.zeros(2), np.zeros(4)])
def test_payload_estimate_refuses_a_non_finite_value_or_the_wrong_length(values):
    with pytest.raises(ArrayLayoutError):
        PayloadEstimate.from_array(values)
