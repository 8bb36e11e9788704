"""The gait library node's release timing from the PD loop's tracker states: when a run begins
and on which stone, the start delay, the next release lead_time_s before its start on the
followed reference's clock, the immediate release past take-off (never doubled while one is in
transit), the abort when the loop leaves ``active``, and each reference planned again from the
measured stance."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from a1_robot.interfaces import TrackerState
from a1_robot.jump_reference import JumpReference
from a1_robot.planar_model import PlanarModel
from a1_robot.robot_config import load_robot_config
from jump_planner.gait_library import GaitLibrary
from jump_planner.jump_sequencer import JumpSequencer, PlannerEvent
from jump_planner.release_policy import ReleasePolicy

GAITS = Path(__file__).resolve().parents[3] / "gaits"
SPAN_M = load_robot_config().foot_span_m
FRONTS = np.array([0.2, 0.9, 1.6, 2.3])
MIDDLES = FRONTS - SPAN_M / 2
DELAY_S = 0.5
STAMP_S = 5.0
START_S = STAMP_S + DELAY_S


@pytest.fixture(scope="module")
def library():
    return GaitLibrary.load(GAITS)


@pytest.fixture(scope="module")
def durations(library):
    """(start, periodic) durations of the 0.7 m gaits (take-offs at 0.4 s and 0.28 s)."""
    start, periodic = library.interpolate(0.7, "start"), library.interpolate(0.7, "periodic")
    return start.duration_s, periodic.duration_s


def make_policy(library, lead_time_s=0.15, stones=True) -> ReleasePolicy:
    sequencer = JumpSequencer(library, lead_time_s)
    if stones:
        sequencer.set_footholds(FRONTS, FRONTS - SPAN_M)
    return ReleasePolicy(sequencer, DELAY_S)


def tracker(**changes) -> TrackerState:
    """A loop standing armed on stone 0, waiting for its first jump reference."""
    q = np.zeros(7)
    q[0] = changes.pop("x", MIDDLES[0])
    values = dict(
        stamp_s=STAMP_S, loop_mode="active", state_valid=True, phase="waiting",
        segments_received=0, pending_segments=0, serial=-1, jump_index=-1, kind="start",
        nominal_start_s=0.0, time_in_segment_s=0.0, takeoff_time_s=None, support_z_m=0.0,
        mpc_active=False, contact_front=True, contact_rear=True, q=q, v=np.zeros(7),
    )
    values.update(changes)
    return TrackerState(**values)


def following(serial: int, nominal_start_s: float, t: float, kind="start", jump_index=0,
              takeoff_s=0.4, received=1, pending=0, late_s=0.0) -> TrackerState:
    """The loop ``t`` into reference ``serial``, whose measured start was ``late_s`` late."""
    return tracker(phase="jumping", serial=serial, jump_index=jump_index, kind=kind,
                   nominal_start_s=nominal_start_s, time_in_segment_s=t,
                   takeoff_time_s=takeoff_s, stamp_s=nominal_start_s + late_s + t,
                   segments_received=received, pending_segments=pending, mpc_active=True)


def references_of(items) -> list[JumpReference]:
    return [item for item in items if isinstance(item, JumpReference)]


@pytest.mark.parametrize("delay", [-0.1, math.nan, math.inf])
def test_the_start_delay_must_be_finite_and_not_negative(library, delay):
    with pytest.raises(ValueError, match="start_delay_s"):
        ReleasePolicy(JumpSequencer(library, 0.15), delay)


# ---- begin

@pytest.mark.parametrize(
    "changes",
    [{"loop_mode": "inactive"}, {"loop_mode": "standing_up"}, {"loop_mode": "tripped"},
     {"phase": "jumping"}, {"phase": "standing"}, {"state_valid": False}],
)
def test_nothing_begins_unless_the_loop_is_active_waiting_and_trusted(library, changes):
    policy = make_policy(library)
    assert not ReleasePolicy.ready(tracker(**changes))
    assert policy.step(tracker(**changes)) == []
    assert not policy.sequencer.started and not policy.sequencer.done
    assert policy.released == 0
    assert ReleasePolicy.ready(tracker())


def test_nothing_begins_without_stones(library):
    policy = make_policy(library, stones=False)
    assert policy.step(tracker()) == []
    assert not policy.sequencer.started


def test_the_run_begins_on_the_stone_nearest_the_trunk_after_the_start_delay(library):
    policy = make_policy(library)
    items = policy.step(tracker(x=MIDDLES[1] + 0.1))
    assert len(items) == 1
    start = items[0]
    assert isinstance(start, JumpReference)
    assert start.kind == "start" and start.jump_index == 1
    assert start.distance_m == pytest.approx(FRONTS[2] - FRONTS[1])
    assert start.start_time_s == pytest.approx(START_S)
    assert policy.released == 1
    assert policy.step(tracker(x=MIDDLES[1] + 0.1, stamp_s=STAMP_S + 0.001)) == []  # begun once


def test_the_first_stone_is_the_default_for_a_trunk_behind_it(library):
    items = make_policy(library).step(tracker(x=-2.0))
    assert items[0].jump_index == 0


# ---- next releases

def test_while_the_start_has_not_begun_the_next_release_runs_on_the_robot_clock(
    library, durations
):
    lead = 0.15
    policy = make_policy(library, lead)
    policy.step(tracker())
    release_s = START_S + durations[0] - lead
    assert policy.step(tracker(stamp_s=release_s - 0.002)) == []
    items = policy.step(tracker(stamp_s=release_s + 0.001))
    assert [s.kind for s in references_of(items)] == ["periodic"]


def test_the_next_release_is_lead_time_before_its_start_on_the_followed_references_clock(
    library, durations
):
    lead = 0.4  # longer than the start's 0.3 s flight: released before the take-off
    policy = make_policy(library, lead)
    policy.step(tracker())
    t_release = durations[0] - lead  # 0.3 s into the start reference
    # the loop started the reference 0.25 s late: its stamps are ahead of the reference's clock
    assert policy.step(following(0, START_S, t_release - 0.001, late_s=0.25)) == []
    items = policy.step(following(0, START_S, t_release + 0.001, late_s=0.25))
    periodic = references_of(items)
    assert [s.kind for s in periodic] == ["periodic"]
    assert periodic[0].jump_index == 1
    assert periodic[0].start_time_s == pytest.approx(START_S + durations[0])
    assert policy.released == 2


def test_past_takeoff_with_nothing_pending_it_releases_at_once_but_never_twice(
    library, durations
):
    policy = make_policy(library, lead_time_s=0.15)  # its lead point, 0.55 s, is in flight
    policy.step(tracker())
    assert policy.step(following(0, START_S, 0.399)) == []
    items = policy.step(following(0, START_S, 0.400))  # the take-off: at once
    assert [s.kind for s in references_of(items)] == ["periodic"]
    assert policy.released == 2
    # the release is in transit: the loop has not received it yet
    assert policy.step(following(0, START_S, 0.401, received=1, pending=0)) == []
    assert policy.step(following(0, START_S, 0.450, received=1, pending=0)) == []
    # it arrived and waits for the touchdown
    assert policy.step(following(0, START_S, 0.451, received=2, pending=1)) == []
    assert policy.released == 2
    # the touchdown starts it: the next one is released at its take-off
    periodic_start = START_S + durations[0]
    assert policy.step(following(1, periodic_start, 0.279, kind="periodic", jump_index=1,
                                 takeoff_s=0.28, received=2)) == []
    items = policy.step(following(1, periodic_start, 0.280, kind="periodic", jump_index=1,
                                  takeoff_s=0.28, received=2))
    assert [(s.kind, s.jump_index) for s in references_of(items)] == [("periodic", 2)]
    assert policy.released == 3


def test_the_run_ends_with_a_stop_on_the_last_stone(library, durations):
    policy = make_policy(library)
    policy.step(tracker())
    kinds = []
    for serial in range(3):
        items = policy.step(following(serial, START_S + serial, 0.4, received=serial + 1,
                                      takeoff_s=0.28 if serial else 0.4))
        kinds += [(s.kind, s.jump_index) for s in references_of(items)]
        if serial == 2:
            assert any(isinstance(i, PlannerEvent) and "stopping on stone 3" in i.message
                       for i in items)
    assert kinds == [("periodic", 1), ("periodic", 2), ("stop", 3)]
    assert policy.sequencer.done and policy.released == 4
    assert policy.step(following(3, START_S + 3, 0.1, kind="stop", received=4)) == []


def test_nominal_time_is_the_stamp_unless_following_a_reference(library):
    policy = make_policy(library)
    assert policy.nominal_time_s(tracker(stamp_s=7.0)) == 7.0
    assert policy.nominal_time_s(tracker(stamp_s=7.0, phase="standing")) == 7.0
    state = following(0, 6.0, 0.2, late_s=0.5)
    assert policy.nominal_time_s(state) == pytest.approx(6.2)
    assert policy.nominal_time_s(following(0, 6.0, 0.41, takeoff_s=0.4, received=0)) == math.inf


# ---- abort

@pytest.mark.parametrize("mode", ["inactive", "estopped", "tripped", "standing_up"])
def test_a_loop_leaving_active_aborts_the_run_with_an_event(library, mode):
    policy = make_policy(library)
    policy.step(tracker())
    items = policy.step(tracker(loop_mode=mode, stamp_s=STAMP_S + 0.1))
    assert len(items) == 1 and isinstance(items[0], PlannerEvent)
    assert f"left active ({mode})" in items[0].message and items[0].cannot_serve
    assert policy.sequencer.done
    assert policy.step(following(0, START_S, 0.45)) == []  # nothing more, even active again
    assert policy.released == 1


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


REANCHOR_DELAY_S = 0.005


def anchored_policy(library, model, stance_anchor, fronts=FRONTS) -> ReleasePolicy:
    sequencer = JumpSequencer(library, 0.15)
    sequencer.set_footholds(fronts, fronts - SPAN_M)
    return ReleasePolicy(sequencer, DELAY_S, model, stance_anchor, REANCHOR_DELAY_S)


@pytest.mark.parametrize(("stance_anchor", "model_given"), [
    ("feet", True), ("", True), ("start", False), ("touchdowns", False)])
def test_an_unknown_anchor_or_one_without_a_model_is_refused(library, model, stance_anchor,
                                                             model_given):
    sequencer = JumpSequencer(library, 0.15)
    with pytest.raises(ValueError, match="stance_anchor"):
        ReleasePolicy(sequencer, DELAY_S, model if model_given else None, stance_anchor)


def landed_short(library, model, policy, short_m=0.02):
    """Begin (standing 1 cm ahead of stone 0's foothold), release the periodic, land it
    ``short_m`` short of stone 1's foothold; returns (start, periodic, touchdown state)."""
    standing = library.interpolate(0.7, "start").placed(0, 0.0, FRONTS[0] + 0.01,
                                                        distance_m=0.7).q[0]
    (start,) = references_of(policy.step(tracker(q=standing)))
    assert policy.step(replace(following(0, START_S, 0.0), q=standing)) == []  # a start: begun
    (periodic,) = references_of(policy.step(following(0, START_S, 0.4)))
    landed = periodic.q[0].copy()
    landed[0] -= short_m
    assert model.foot_positions(landed)[0, 0] == pytest.approx(FRONTS[1] - short_m)
    touchdown = replace(following(1, periodic.start_time_s, 0.0, kind="periodic", jump_index=1,
                                  takeoff_s=0.28, received=2), q=landed)
    return start, periodic, touchdown


def test_anchored_at_the_start_the_start_is_planned_from_the_standing_feet_only(library, model):
    policy = anchored_policy(library, model, "start")
    start, _, touchdown = landed_short(library, model, policy)
    assert start.distance_m == pytest.approx(FRONTS[1] - FRONTS[0] - 0.01)
    assert start.q[0, 0] == pytest.approx(
        library.interpolate(start.distance_m, "start").q[0, 0] + FRONTS[0] + 0.01)
    assert policy.step(touchdown) == []  # the landing changes nothing


def test_anchored_at_touchdowns_each_reference_is_planned_again_from_the_landed_feet(
    library, model
):
    policy = anchored_policy(library, model, "touchdowns")
    start, periodic, touchdown = landed_short(library, model, policy, short_m=0.02)
    assert start.distance_m == pytest.approx(FRONTS[1] - FRONTS[0] - 0.01)
    (copy,) = references_of(policy.step(touchdown))
    assert (copy.key, copy.start_time_s) == (periodic.key, periodic.start_time_s)
    assert copy.distance_m == pytest.approx(periodic.distance_m + 0.02)
    assert policy.released == 3
    assert policy.step(replace(touchdown, time_in_segment_s=0.001)) == []  # once per reference
    in_flight = replace(touchdown, serial=2, contact_front=False)
    assert policy.step(in_flight) == []  # no stance measured: nothing re-planned


def test_a_touchdown_first_seen_late_is_not_re_planned(library, model):
    policy = anchored_policy(library, model, "touchdowns")
    _, _, touchdown = landed_short(library, model, policy)
    late = replace(touchdown, time_in_segment_s=REANCHOR_DELAY_S + 0.001)
    (event,) = policy.step(late)
    assert isinstance(event, PlannerEvent) and "not re-planned" in event.message
    assert policy.step(replace(late, time_in_segment_s=0.007)) == []  # once per reference


def test_anchored_at_touchdowns_the_stop_is_re_planned_after_the_last_release(library, model):
    fronts = FRONTS[:2]  # one jump: start, then the stop on stone 1
    policy = anchored_policy(library, model, "touchdowns", fronts)
    standing = library.interpolate(0.7, "start").placed(0, 0.0, fronts[0],
                                                        distance_m=0.7).q[0]
    policy.step(tracker(q=standing))
    (stop,) = references_of(policy.step(following(0, START_S, 0.4)))
    assert stop.kind == "stop" and policy.sequencer.done
    landed = stop.q[0].copy()
    landed[0] -= 0.02
    touchdown = replace(following(1, stop.start_time_s, 0.0, kind="stop", jump_index=1,
                                  takeoff_s=None, received=2), q=landed)
    (copy,) = references_of(policy.step(touchdown))
    assert (copy.key, copy.start_time_s, copy.distance_m) == (
        stop.key, stop.start_time_s, stop.distance_m)
    np.testing.assert_allclose(copy.q[:, 0], stop.q[:, 0] - 0.02)
