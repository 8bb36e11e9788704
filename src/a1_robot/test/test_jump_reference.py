"""The jump reference: its checks, its derived timings, and its /jump/reference encoding."""

import dataclasses
import math

import numpy as np
import pytest

from a1_robot.interfaces import (
    JUMP_REFERENCE_CHANNELS,
    JUMP_REFERENCE_HEADER,
    JUMP_REFERENCE_KINDS,
    MultiArrayDim,
)
from a1_robot.jump_reference import JumpReference, JumpReferenceError, in_reference_frame

STEP_S = 0.001


def toy(n: int = 40, flight_from: int | None = 30, **header: object) -> JumpReference:
    """A reference of ``n`` samples, every column distinct; both pairs down before the flight."""
    t = np.arange(n) * STEP_S
    values = np.arange(n * 22, dtype=np.float64).reshape(n, 22) / 7.0
    contact = np.ones((n, 2), dtype=bool)
    if flight_from is not None:
        contact[flight_from:] = False
        contact[: flight_from // 3, 1] = False  # the rear lands after the front
    fields = {"jump_index": 2, "kind": "periodic", "distance_m": 0.73, "start_time_s": 4.25}
    fields.update(header)
    return JumpReference(**fields, t=t, q=values[:, :7], dq=values[:, 7:14],
                         tau=values[:, 14:18], f=values[:, 18:22], contact=contact)


def test_the_encoding_is_the_layout_and_decodes_to_the_same_reference():
    reference = toy()
    dims, offset, data = reference.encode()
    assert offset == JUMP_REFERENCE_HEADER.size == 4
    assert dims[0].label == "sample|header:" + ",".join(JUMP_REFERENCE_HEADER.channels)
    assert dims[1].label == "channel:" + ",".join(JUMP_REFERENCE_CHANNELS.channels)
    assert (dims[0].size, dims[0].stride, dims[1].size) == (40, 40 * 25, 25)
    kind = float(JUMP_REFERENCE_KINDS.index("periodic"))
    assert data[:4].tolist() == [2.0, 0.73, 4.25, kind]
    samples = data[4:].reshape(40, 25)
    named = {name: samples[:, i] for i, name in enumerate(JUMP_REFERENCE_CHANNELS.channels)}
    np.testing.assert_array_equal(named["t_s"], reference.t)
    np.testing.assert_array_equal(named["pitch_rad"], reference.q[:, 2])
    np.testing.assert_array_equal(named["rear_calf_rad_s"], reference.dq[:, 6])
    np.testing.assert_array_equal(named["tau_front_calf_nm"], reference.tau[:, 1])
    np.testing.assert_array_equal(named["f_rear_z_n"], reference.f[:, 3])
    np.testing.assert_array_equal(named["contact_rear"], reference.contact[:, 1])
    got = JumpReference.decode(dims, offset, data)
    assert (got.key, got.distance_m, got.start_time_s) == ((2, "periodic"), 0.73, 4.25)
    for name in ("t", "q", "dq", "tau", "f", "contact"):
        np.testing.assert_array_equal(getattr(got, name), getattr(reference, name))
    assert got.contact.dtype == np.bool_
    np.testing.assert_array_equal(got.samples(), reference.samples())


def test_the_reference_frame_measures_z_from_the_support_and_copies():
    q = np.array([0.4, 0.33, 0.02, 0.8, -1.6, 0.8, -1.6])
    for given in (q, q.tolist()):
        shifted = in_reference_frame(given, 0.05)
        assert type(shifted) is type(given) and shifted is not given
        assert shifted[1] == 0.33 - 0.05 and list(shifted[:1]) + list(shifted[2:]) == \
            list(given[:1]) + list(given[2:])
        assert given[1] == 0.33  # the caller's q is left as it was


def test_derived_timings():
    reference = toy()
    assert reference.sample_step_s == pytest.approx(STEP_S)
    assert reference.takeoff_index == 30
    assert reference.takeoff_time_s == pytest.approx(0.030)
    assert reference.duration_s == pytest.approx(0.039)
    assert reference.sample_index(0.0104) == 10 and reference.sample_index(5.0) == 39
    assert reference.sample_index(-1.0) == 0
    standing = toy(flight_from=None, kind="stop")
    assert standing.takeoff_index is None and standing.takeoff_time_s is None


def test_time_to_touchdown_counts_down_to_each_pairs_next_contact():
    # front down 0..2, air 3..5; rear down 1..3, air 4..5 (lands 1 step after the front)
    t = np.arange(6) * 0.01
    contact = np.array([[1, 0], [1, 1], [1, 1], [0, 1], [0, 0], [0, 0]], dtype=bool)
    reference = JumpReference(0, "periodic", 0.7, 0.0, t, np.zeros((6, 7)), np.zeros((6, 7)),
                              np.zeros((6, 4)), np.zeros((6, 4)), contact)
    ttd = reference.time_to_touchdown_s
    np.testing.assert_allclose(ttd[:, 0], [0, 0, 0, 0.02, 0.01, 0.0], atol=1e-12)
    # rear: down at 1..3; before it (sample 0) 0.01 away; after its last contact, the
    # reference's end plus its landing lag here (0.01)
    np.testing.assert_allclose(ttd[:, 1], [0.01, 0, 0, 0, 0.02, 0.01], atol=1e-12)
    assert not ttd.flags.writeable


def test_the_arrays_are_read_only_copies():
    q = np.zeros((5, 7))
    reference = JumpReference(0, "start", 0.7, 0.0, np.arange(5) * STEP_S, q, q, np.zeros((5, 4)),
                              np.zeros((5, 4)), np.ones((5, 2), dtype=bool))
    q[0, 0] = 1.0
    assert reference.q[0, 0] == 0.0
    for name in ("t", "q", "dq", "tau", "f", "contact"):
        assert not getattr(reference, name).flags.writeable, name
    with pytest.raises(dataclasses.FrozenInstanceError):
        reference.kind = "stop"


def _with(reference: JumpReference, **changes: object) -> JumpReference:
    fields = {f.name: getattr(reference, f.name) for f in dataclasses.fields(reference) if f.init}
    fields.update(changes)
    return JumpReference(**fields)


def _nan_at(array: np.ndarray, index: tuple[int, ...]) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array[index] = math.nan
    return array


@pytest.mark.parametrize(("changes", "problem"), [
    ({"kind": "hop"}, "kind 'hop' not in"),
    ({"jump_index": 1.5}, "jump_index must be an integer"),
    ({"jump_index": True}, "jump_index must be an integer"),
    ({"distance_m": math.inf}, "distance_m must be a finite number"),
    ({"start_time_s": "soon"}, "start_time_s must be a finite number"),
    ({"q": _nan_at(toy().q, (10, 2))}, r"q has a non-finite value at index \[10, 2\]"),
    ({"f": toy().f[:, :3]}, r"reference f must have shape \(40, 4\)"),
    ({"tau": toy().tau[:-1]}, r"reference tau must have shape \(40, 4\)"),
    ({"dq": np.full((40, 7), "x")}, "dq is not numeric"),
    ({"contact": toy().contact.astype(float)}, "contact must be boolean"),
    ({"t": toy().t + 0.5}, "start at 0"),
    ({"t": _nan_at(toy().t, (0,))}, r"t has a non-finite value at index \[0\]"),
    ({"t": np.where(np.arange(40) == 5, toy().t + 3e-4, toy().t)}, "uniform step"),
    ({"t": -toy().t}, "uniform step"),
])
def test_construction_refuses_what_no_consumer_may_follow(changes, problem):
    with pytest.raises(JumpReferenceError, match=problem):
        _with(toy(), **changes)


def test_construction_needs_two_samples():
    with pytest.raises(JumpReferenceError, match="at least 2 samples"):
        toy(n=1, flight_from=None)


def _message(reference: JumpReference, header: dict | None = None,
             samples: np.ndarray | None = None) -> tuple[list[MultiArrayDim], int, np.ndarray]:
    dims, offset, data = reference.encode()
    data = data.copy()
    if header is not None:
        for name, value in header.items():
            data[JUMP_REFERENCE_HEADER.index(name)] = value
    if samples is not None:
        data[offset:] = samples.ravel()
    return dims, offset, data


def _nan_channel(reference: JumpReference, channel: str) -> np.ndarray:
    return _nan_at(reference.samples(), (3, JUMP_REFERENCE_CHANNELS.index(channel)))


@pytest.mark.parametrize(("header", "channel", "problem"), [
    ({"kind": 3.0}, None, "kind 3.0 names no jump reference"),
    ({"kind": 1.5}, None, "kind 1.5 names no jump reference"),
    ({"kind": math.nan}, None, "names no jump reference"),
    ({"jump_index": 1.5}, None, "jump_index 1.5"),
    ({"distance_m": math.nan}, None, "distance_m must be a finite number"),
    ({"start_time_s": math.inf}, None, "start_time_s must be a finite number"),
    (None, "contact_front", "contact has a non-finite value"),
    (None, "z_m", r"q has a non-finite value at index \[3, 1\]"),
    (None, "vx_m_s", r"dq has a non-finite value at index \[3, 0\]"),
    (None, "tau_rear_calf_nm", r"tau has a non-finite value at index \[3, 3\]"),
    (None, "f_rear_z_n", r"f has a non-finite value at index \[3, 3\]"),
    (None, "t_s", r"t has a non-finite value at index \[3\]"),
])
def test_decoding_refuses_a_bad_header_or_sample_and_names_it(header, channel, problem):
    reference = toy()
    samples = None if channel is None else _nan_channel(reference, channel)
    with pytest.raises(JumpReferenceError, match=problem):
        JumpReference.decode(*_message(reference, header, samples))


def test_decoding_refuses_another_layout():
    dims, offset, data = toy().encode()
    with pytest.raises(JumpReferenceError, match="data length"):
        JumpReference.decode(dims, offset, data[:-1])
    with pytest.raises(JumpReferenceError, match="data length"):
        JumpReference.decode(dims, offset + 1, data)
    with pytest.raises(JumpReferenceError, match="expected 2 dimensions"):
        JumpReference.decode(dims[:1], offset, data)
    renamed = [dims[0], MultiArrayDim("channel:a,b", dims[1].size, dims[1].stride)]
    with pytest.raises(JumpReferenceError, match="channel labels"):
        JumpReference.decode(renamed, offset, data)
    reordered = [MultiArrayDim("sample|header:kind,jump_index,distance_m,start_time_s",
                               dims[0].size, dims[0].stride), dims[1]]
    with pytest.raises(JumpReferenceError, match="header labels"):
        JumpReference.decode(reordered, offset, data)
    unlabelled = [MultiArrayDim("rows|" + dims[0].label.partition("|")[2], dims[0].size,
                                dims[0].stride), dims[1]]
    with pytest.raises(JumpReferenceError, match=r"does not begin with 'sample\|'"):
        JumpReference.decode(unlabelled, offset, data)


def test_decoding_refuses_a_channel_count_or_sample_count_not_the_layouts():
    reference = toy()
    dims, offset, data = reference.encode()
    channels = JUMP_REFERENCE_CHANNELS.size
    # the layout's labels over one more (NaN) column: the lengths agree, the columns do not
    wide = np.column_stack((reference.samples(), np.full(40, math.nan)))
    wider = [MultiArrayDim(dims[0].label, 40, wide.size),
             MultiArrayDim(dims[1].label, channels + 1, channels + 1)]
    with pytest.raises(JumpReferenceError, match=r"dims\[1\] size 26 is not the layout's 25 "):
        JumpReference.decode(wider, offset, np.concatenate((data[:offset], wide.ravel())))
    # the 40 samples' numbers as 20 rows of 50: every other sample would decode as a reference
    folded = [MultiArrayDim(dims[0].label, 20, data.size - offset),
              MultiArrayDim(dims[1].label, 2 * channels, 2 * channels)]
    with pytest.raises(JumpReferenceError, match=r"dims\[1\] size 50 "):
        JumpReference.decode(folded, offset, data)
    negative = [MultiArrayDim(dims[0].label, -1, -channels), dims[1]]
    with pytest.raises(JumpReferenceError, match=r"dims\[0\] size -1 is not a number"):
        JumpReference.decode(negative, offset, data[:offset])
