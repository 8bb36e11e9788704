"""The gait library node's core: which jump reference, when, and the policy for bad stones."""

from pathlib import Path

import numpy as np
import pytest

from a1_robot.course import course_from_mapping
from a1_robot.jump_reference import JumpReference
from a1_robot.robot_config import load_robot_config
from jump_planner.gait_library import GaitLibrary
from jump_planner.jump_sequencer import JumpSequencer, PlannerEvent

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


def references(items):
    return [item for _, item in items if isinstance(item, JumpReference)]


def fronts_of(course):
    front, _ = course.controller_view().footholds_x_m(SPAN)
    return front


def test_a_course_is_start_cycles_stop(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78, 0.71]}, "test")
    items = run(library, fronts_of(course))
    refs = references(items)
    assert [s.kind for s in refs] == ["start", "periodic", "periodic", "stop"]
    assert [s.jump_index for s in refs] == [0, 1, 2, 3]
    assert [s.distance_m for s in refs] == pytest.approx([0.67, 0.78, 0.71, 0.71])
    # Each reference starts where the previous one's time ends, and is released lead_time_s before.
    release = [t for t, item in items if isinstance(item, JumpReference)]
    for prev, ref, t in zip(refs, refs[1:], release[1:], strict=False):
        assert ref.start_time_s == pytest.approx(prev.start_time_s + prev.duration_s)
        assert ref.start_time_s - t == pytest.approx(LEAD_S, abs=0.0011)
    # Placed on the course: the start stands on stone 0; the cycle from stone i lands on i + 1.
    fronts = fronts_of(course)
    assert refs[0].q[0, 0] == pytest.approx(fronts[0] - SPAN / 2, abs=1e-9)
    for ref in refs[1:3]:
        assert ref.q[-1, 0] - ref.q[0, 0] == pytest.approx(ref.distance_m)
        assert ref.q[0, 0] == pytest.approx(
            library.interpolate(ref.distance_m).q[0, 0] + fronts[ref.jump_index])


def test_stone_heights_do_not_change_any_reference(library):
    flat = course_from_mapping({"distances_m": [0.67, 0.78, 0.71, 0.79]}, "flat")
    rough = course_from_mapping(
        {"distances_m": [0.67, 0.78, 0.71, 0.79], "heights_m": [-0.04, 0.0, 0.05, 0.03]}, "rough")
    # Through the simulator's stone geometry (which does carry the heights):
    a = [s.front_foothold_x_m for s in flat.stones(SPAN)]
    b = [s.front_foothold_x_m for s in rough.stones(SPAN)]
    assert [s.top_z_m for s in rough.stones(SPAN)] != [s.top_z_m for s in flat.stones(SPAN)]
    sa, sb = references(run(library, a)), references(run(library, b))
    assert len(sa) == len(sb) == 5
    for x, y in zip(sa, sb, strict=True):
        assert (x.kind, x.jump_index, x.distance_m, x.start_time_s) == (
            y.kind, y.jump_index, y.distance_m, y.start_time_s)
        np.testing.assert_array_equal(x.samples(), y.samples())


def test_a_stone_out_of_range_stops_the_run_on_the_current_stone(library):
    course = course_from_mapping({"distances_m": [0.7, 1.2, 0.7]}, "test")
    items = run(library, fronts_of(course))
    refs = references(items)
    assert [s.kind for s in refs] == ["start", "stop"]
    assert refs[1].jump_index == 1  # standing on stone 1; no reference for stone 2
    assert refs[1].distance_m == pytest.approx(0.7)
    events = [item for _, item in items if isinstance(item, PlannerEvent)]
    assert any(e.cannot_serve and "stone 2" in e.message and "1.200" in e.message for e in events)


def test_an_unservable_first_jump_sends_nothing(library):
    course = course_from_mapping({"distances_m": [0.4, 0.7]}, "test")
    items = run(library, fronts_of(course))
    assert references(items) == []
    assert any(isinstance(i, PlannerEvent) and i.cannot_serve for _, i in items)


def test_starts_from_the_stone_it_stands_on(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78, 0.71]}, "test")
    seq = JumpSequencer(library, LEAD_S)
    seq.set_footholds(*course.controller_view().footholds_x_m(SPAN))
    centres = course.controller_view().stone_centers_x_m()
    assert seq.nearest_stone(centres[1] + 0.03) == 1
    assert seq.nearest_stone(centres[2] - 0.2) == 2
    refs = references(run(library, fronts_of(course), start_stone=1))
    assert [s.kind for s in refs] == ["start", "periodic", "stop"]
    assert refs[0].jump_index == 1


def test_a_reference_survives_the_wire(library):
    (reference, *_) = references(run(library, fronts_of(
        course_from_mapping({"distances_m": [0.75]}, "test"))))
    got = JumpReference.decode(*reference.encode())
    assert (got.key, got.distance_m, got.start_time_s) == (
        reference.key, reference.distance_m, reference.start_time_s)
    np.testing.assert_array_equal(got.samples(), reference.samples())


def test_the_header_carries_the_measured_distance_also_from_a_kind_with_one_gait(library):
    """A kind with one gait serves any D within the library's tolerance of its own, as itself:
    the header still says the D measured on the course, not the gait's."""
    one_each = GaitLibrary.from_gaits(
        [g for items in library.gaits.values() for g in items if g.distance_m == 0.7])
    fronts = np.array([0.0, 0.7 + 4e-10, 1.4 + 3e-10])
    measured = np.diff(fronts).tolist()
    assert all(d != 0.7 for d in measured) and one_each.distances_m("start") == (0.7,)
    refs = references(run(one_each, fronts))
    assert [s.kind for s in refs] == ["start", "periodic", "stop"]
    assert [s.distance_m for s in refs] == [measured[0], measured[1], measured[1]]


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
    assert [s.kind for s in references(items)] == ["start", "periodic"]
    events = [i for _, i in items if isinstance(i, PlannerEvent)]
    assert len(events) == 1 and events[0].cannot_serve
    assert "cannot stop on stone 2" in events[0].message
    assert "has no stop gaits" in events[0].message


def test_a_library_without_cycles_stops_after_the_start(library):
    lib = GaitLibrary(gaits={k: library.gaits[k] for k in ("start", "stop")})  # unchecked
    course = course_from_mapping({"distances_m": [0.67, 0.78]}, "test")
    items = run(lib, fronts_of(course))
    assert [s.kind for s in references(items)] == ["start", "stop"]
    assert any(isinstance(i, PlannerEvent) and i.cannot_serve and "no periodic gaits" in i.message
               for _, i in items)


def test_a_library_without_starts_sends_nothing(library):
    course = course_from_mapping({"distances_m": [0.67, 0.78]}, "test")
    items = run(library_without(library, "start"), fronts_of(course))
    assert references(items) == []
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



def anchored_sequencer(library, fronts):
    seq = JumpSequencer(library, LEAD_S, max_anchor_shift_m=0.05)
    seq.set_footholds(fronts, np.asarray(fronts) - SPAN)
    return seq


def begun_at_the_first_periodic(library, fronts, start_feet_x_m=None):
    """A sequencer that has released the start and the periodic from stone 1."""
    seq = anchored_sequencer(library, fronts)
    (start,) = seq.begin(0, 10.0, start_feet_x_m)
    (periodic,) = seq.step(start.start_time_s + start.duration_s)
    return seq, start, periodic


FRONTS = np.array([0.2, 0.9, 1.68, 2.4])


@pytest.mark.parametrize("short_m", [0.03, 0.0, -0.02])
def test_the_start_is_planned_from_the_measured_front_feet(library, short_m):
    _, start, _ = begun_at_the_first_periodic(library, FRONTS, FRONTS[0] - short_m)
    assert start.distance_m == pytest.approx(FRONTS[1] - FRONTS[0] + short_m)
    expected = library.interpolate(start.distance_m, "start")
    assert start.q[0, 0] == pytest.approx(expected.q[0, 0] + FRONTS[0] - short_m)


@pytest.mark.parametrize("short_m", [0.03, -0.02])
def test_a_periodic_is_planned_again_from_its_measured_touchdown(library, short_m):
    seq, _, periodic = begun_at_the_first_periodic(library, FRONTS)
    (copy,) = seq.reanchor(1, FRONTS[1] - short_m)
    assert (copy.key, copy.start_time_s) == (periodic.key, periodic.start_time_s)
    assert copy.distance_m == pytest.approx(FRONTS[2] - FRONTS[1] + short_m)
    expected = library.interpolate(copy.distance_m, "periodic")
    np.testing.assert_allclose(copy.q[:, 0], expected.q[:, 0] + FRONTS[1] - short_m)
    np.testing.assert_array_equal(copy.q[:, 1:], expected.q[:, 1:])
    # its trunk travels the measured D (to stone 2's foothold); the next jump is as before
    assert copy.q[-1, 0] - copy.q[0, 0] == pytest.approx(copy.distance_m)
    (after,) = seq.step(copy.start_time_s + copy.duration_s)
    assert (after.jump_index, after.start_time_s) == (2, copy.start_time_s + copy.duration_s)
    assert seq.reanchor(1, FRONTS[1]) == []  # no longer the last released


def test_the_stop_keeps_the_landed_jumps_distance_and_is_placed_at_the_measured_feet(library):
    fronts = FRONTS[:3]
    seq, _, _ = begun_at_the_first_periodic(library, fronts)
    (copy,) = seq.reanchor(1, fronts[1] - 0.02)
    stop, _ = seq.step(copy.start_time_s + copy.duration_s)
    assert stop.kind == "stop" and stop.distance_m == pytest.approx(copy.distance_m)
    (stop_copy,) = seq.reanchor(2, fronts[2] + 0.01)
    assert (stop_copy.key, stop_copy.distance_m) == (stop.key, stop.distance_m)
    np.testing.assert_allclose(stop_copy.q[:, 0], stop.q[:, 0] + 0.01)


@pytest.mark.parametrize("shift_m", [-0.051, 0.06, np.nan])
def test_a_stance_far_from_its_foothold_keeps_the_plan_or_starts_nothing(library, shift_m):
    seq, _, _ = begun_at_the_first_periodic(library, FRONTS)
    (event,) = seq.reanchor(1, FRONTS[1] + shift_m)
    assert isinstance(event, PlannerEvent) and "planned from the foothold" in event.message
    seq = anchored_sequencer(library, FRONTS)
    (event,) = seq.begin(0, 10.0, FRONTS[0] + shift_m)  # standing that far off: no jump
    assert isinstance(event, PlannerEvent) and event.cannot_serve and seq.done
    assert "no jump (put the robot on its foothold)" in event.message
    assert seq.step(100.0) == []


def test_a_measured_distance_the_library_cannot_serve_keeps_the_stones_plan(library):
    fronts = np.array([0.2, 0.9, 1.78])  # 0.88 m: 3 cm short needs 0.91 m, out of range
    seq, _, periodic = begun_at_the_first_periodic(library, fronts)
    (event,) = seq.reanchor(1, fronts[1] - 0.03)
    assert isinstance(event, PlannerEvent) and "kept the stones' D = 0.880 m" in event.message
    stop, _ = seq.step(periodic.start_time_s + periodic.duration_s)
    assert stop.distance_m == pytest.approx(0.88)


@pytest.mark.parametrize("shift_m", [-0.01, np.nan, np.inf])
def test_a_bad_anchor_shift_is_refused(library, shift_m):
    with pytest.raises(ValueError, match="max_anchor_shift_m"):
        JumpSequencer(library, LEAD_S, max_anchor_shift_m=shift_m)
