"""The gait library node's core: which segment, when, and the policy for unservable stones."""

from pathlib import Path

import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.interfaces import (
    JUMP_REFERENCE_CHANNELS,
    decode_jump_reference,
    encode_jump_reference,
)
from a1_robot.robot_config import load_robot_config
from jump_planner.gait_library import GaitLibrary
from jump_planner.jump_sequencer import (
    JumpSequencer,
    PlannerEvent,
    ReferenceSegment,
    reference_samples,
)

GAITS_DIR = Path(__file__).resolve().parents[3] / "gaits"
SPAN = load_robot_config().foot_span_m
LEAD_S = 0.15


@pytest.fixture(scope="module")
def library():
    return GaitLibrary.load(GAITS_DIR)


def run(library, fronts, start_stone=0, t0=10.0, dt=0.001, horizon_s=20.0):
    """Drive a sequencer like the node's timer; return [(release time, item)]."""
    seq = JumpSequencer(library, LEAD_S)
    seq.set_footholds(fronts, np.asarray(fronts) - SPAN)
    out = [(t0, item) for item in seq.begin(start_stone, t0)]
    t = t0
    while not seq.done and t < t0 + horizon_s:
        t += dt
        out += [(t, item) for item in seq.step(t)]
    return out


def segments(items):
    return [item for _, item in items if isinstance(item, ReferenceSegment)]


def fronts_of(course):
    front, _ = course.controller_view().footholds_x_m(SPAN)
    return front


def test_a_course_is_start_cycles_stop(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78, 0.71]}, "test")
    items = run(library, fronts_of(course))
    segs = segments(items)
    assert [s.kind for s in segs] == ["start", "periodic", "periodic", "stop"]
    assert [s.jump_index for s in segs] == [0, 1, 2, 3]
    assert [s.distance_m for s in segs] == pytest.approx([0.67, 0.78, 0.71, 0.71])
    # Each segment starts where the previous one's time ends, and is released lead_time_s before.
    release = [t for t, item in items if isinstance(item, ReferenceSegment)]
    for prev, seg, t in zip(segs, segs[1:], release[1:], strict=False):
        assert seg.start_time_s == pytest.approx(prev.start_time_s + prev.gait.duration_s)
        assert seg.start_time_s - t == pytest.approx(LEAD_S, abs=0.0011)
    # Placed on the course: the start stands on stone 0; the cycle from stone i lands on i + 1.
    fronts = fronts_of(course)
    assert segs[0].gait.q[0, 0] == pytest.approx(fronts[0] - SPAN / 2, abs=1e-9)
    for seg in segs[1:3]:
        assert seg.gait.q[-1, 0] - seg.gait.q[0, 0] == pytest.approx(seg.distance_m)
        assert seg.gait.q[0, 0] == pytest.approx(
            library.interpolate(seg.distance_m).q[0, 0] + fronts[seg.jump_index])


def test_stone_heights_do_not_change_any_reference(library):
    flat = course_from_mapping({"distances_m": [0.67, 0.78, 0.71, 0.79]}, "flat")
    rough = course_from_mapping(
        {"distances_m": [0.67, 0.78, 0.71, 0.79], "heights_m": [-0.04, 0.0, 0.05, 0.03]}, "rough")
    # Through the simulator's stone geometry (which does carry the heights):
    a = [s.front_foothold_x_m for s in flat.stones(SPAN)]
    b = [s.front_foothold_x_m for s in rough.stones(SPAN)]
    assert [s.top_z_m for s in rough.stones(SPAN)] != [s.top_z_m for s in flat.stones(SPAN)]
    sa, sb = segments(run(library, a)), segments(run(library, b))
    assert len(sa) == len(sb) == 5
    for x, y in zip(sa, sb, strict=True):
        assert (x.kind, x.jump_index, x.distance_m, x.start_time_s) == (
            y.kind, y.jump_index, y.distance_m, y.start_time_s)
        np.testing.assert_array_equal(reference_samples(x), reference_samples(y))


def test_a_stone_out_of_range_stops_the_run_on_the_current_stone(library):
    course = course_from_mapping({"distances_m": [0.7, 1.2, 0.7]}, "test")
    items = run(library, fronts_of(course))
    segs = segments(items)
    assert [s.kind for s in segs] == ["start", "stop"]
    assert segs[1].jump_index == 1  # standing on stone 1; no reference for stone 2
    assert segs[1].distance_m == pytest.approx(0.7)
    events = [item for _, item in items if isinstance(item, PlannerEvent)]
    assert any(e.cannot_serve and "stone 2" in e.message and "1.200" in e.message for e in events)


def test_an_unservable_first_jump_sends_nothing(library):
    course = course_from_mapping({"distances_m": [0.4, 0.7]}, "test")
    items = run(library, fronts_of(course))
    assert segments(items) == []
    assert any(isinstance(i, PlannerEvent) and i.cannot_serve for _, i in items)


def test_starts_from_the_stone_it_stands_on(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78, 0.71]}, "test")
    seq = JumpSequencer(library, LEAD_S)
    seq.set_footholds(*course.controller_view().footholds_x_m(SPAN))
    centres = course.controller_view().stone_centers_x_m()
    assert seq.nearest_stone(centres[1] + 0.03) == 1
    assert seq.nearest_stone(centres[2] - 0.2) == 2
    segs = segments(run(library, fronts_of(course), start_stone=1))
    assert [s.kind for s in segs] == ["start", "periodic", "stop"]
    assert segs[0].jump_index == 1


def test_reference_layout_round_trip(library):
    (seg, *_) = segments(run(library, fronts_of(
        course_from_mapping({"distances_m": [0.75]}, "test"))))
    samples = reference_samples(seg)
    assert samples.shape == (seg.gait.num_samples, JUMP_REFERENCE_CHANNELS.size)
    header = {"jump_index": 0.0, "distance_m": 0.75, "start_time_s": 10.0, "kind": 0.0}
    dims, offset, data = encode_jump_reference(header, samples)
    assert "tau_front_thigh_nm" in dims[1].label and "start_time_s" in dims[0].label
    got_header, got = decode_jump_reference(dims, offset, data)
    assert got_header == header
    np.testing.assert_array_equal(got, samples)
    assert got[:, JUMP_REFERENCE_CHANNELS.index("x_m")] == pytest.approx(seg.gait.q[:, 0])


def test_bad_stones_are_rejected(library):
    seq = JumpSequencer(library, LEAD_S)
    for bad in ([0.0], [0.0, 0.0], [0.0, np.nan], [1.0, 0.5]):
        with pytest.raises(ValueError, match="stones"):
            seq.set_footholds(np.array(bad), np.array(bad) - SPAN)
    with pytest.raises(ValueError, match="rear foothold behind"):
        seq.set_footholds(np.array([0.0, 1.0]), np.array([0.1, 0.6]))
    with pytest.raises(ValueError, match="stones"):
        seq.set_footholds(np.array([0.0, 1.0]), np.array([-0.4]))
    assert not seq.has_stones


def library_without(library, kind):
    """The same gaits without ``kind`` (the sequencer must cope; the node refuses it)."""
    gaits = [g for k, items in library.gaits.items() if k != kind for g in items]
    return GaitLibrary.from_gaits(gaits, required_kinds=())


def test_a_library_without_stops_ends_the_run_with_an_event(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78]}, "test")
    items = run(library_without(library, "stop"), fronts_of(course))
    assert [s.kind for s in segments(items)] == ["start", "periodic"]
    events = [i for _, i in items if isinstance(i, PlannerEvent)]
    assert len(events) == 1 and events[0].cannot_serve
    assert "cannot stop on stone 2" in events[0].message
    assert "has no stop gaits" in events[0].message


def test_a_library_without_cycles_stops_after_the_start(library):
    lib = GaitLibrary(gaits={k: library.gaits[k] for k in ("start", "stop")})  # unchecked
    course = course_from_mapping({"distances_m": [0.67, 0.78]}, "test")
    items = run(lib, fronts_of(course))
    assert [s.kind for s in segments(items)] == ["start", "stop"]
    assert any(isinstance(i, PlannerEvent) and i.cannot_serve and "no periodic gaits" in i.message
               for _, i in items)


def test_a_library_without_starts_sends_nothing(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78]}, "test")
    items = run(library_without(library, "start"), fronts_of(course))
    assert segments(items) == []
    assert [i.cannot_serve for _, i in items] == [True, False]
    assert "no start gaits" in items[0][1].message


def test_abort_ends_the_run(library):
    seq = JumpSequencer(library, LEAD_S)
    seq.set_footholds(*course_from_mapping({"distances_m": [0.7, 0.7]}, "t")
                      .controller_view().footholds_x_m(SPAN))
    seq.begin(0, 0.0)
    (event,) = seq.abort("test")
    assert seq.done and event.cannot_serve and "test" in event.message
    assert seq.step(100.0) == []


def test_reference_layout_rejects_foreign_messages():
    from a1_robot.interfaces import JumpReferenceLayoutError, MultiArrayDim

    header = {"jump_index": 0.0, "distance_m": 0.75, "start_time_s": 1.0, "kind": 1.0}
    dims, offset, data = encode_jump_reference(header, np.zeros((3, JUMP_REFERENCE_CHANNELS.size)))
    with pytest.raises(JumpReferenceLayoutError, match="header keys"):
        encode_jump_reference({"jump_index": 0.0}, np.zeros((3, JUMP_REFERENCE_CHANNELS.size)))
    with pytest.raises(JumpReferenceLayoutError, match="samples must be"):
        encode_jump_reference(header, np.zeros((3, 4)))
    with pytest.raises(JumpReferenceLayoutError, match="data length"):
        decode_jump_reference(dims, offset, data[:-1])
    renamed = [dims[0], MultiArrayDim("channel:a,b", dims[1].size, dims[1].stride)]
    with pytest.raises(JumpReferenceLayoutError, match="channel labels"):
        decode_jump_reference(renamed, offset, data)
