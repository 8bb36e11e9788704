"""Reference tracker: first start on the nominal clock, later starts at the measured touchdown,
the armed-touchdown rule, late-landing legs, the end of the run, re-anchored copies, refused
inputs."""

import numpy as np
import pytest

from a1_robot.jump_reference import JumpReference
from joint_pd_bridge.reference_tracker import ReferenceTracker, ReferenceTrackerError, TrackerPhase

STEP_S = 0.001
WINDOW_S = 0.02
BOTH, FRONT, REAR, NONE = (np.array(c) for c in ([1, 1], [1, 0], [0, 1], [0, 0]))
BOTH, FRONT, REAR, NONE = (c.astype(bool) for c in (BOTH, FRONT, REAR, NONE))


def reference(kind: str, contact_s: float, rear_lands_s: float, flight_s: float,
              nominal_start_s: float = 0.0, x0: float = 0.0, jump_index: int = 0,
              distance_m: float = 0.7) -> JumpReference:
    """A toy jump reference: front only until rear_lands_s, both until contact_s, then flight."""
    n = round((contact_s + flight_s) / STEP_S) + 1
    t = np.arange(n) * STEP_S
    down = t < contact_s if flight_s > 0 else np.ones(n, dtype=bool)  # a stop never lifts off
    contact = np.zeros((n, 2), dtype=bool)
    contact[down, 0] = True
    contact[(t >= rear_lands_s) & down, 1] = True
    q = np.tile([x0, 0.3, 0.0, 0.8, -1.6, 0.8, -1.6], (n, 1))
    q[:, 0] += t
    return JumpReference(jump_index, kind, distance_m, nominal_start_s, t, q, np.zeros((n, 7)),
                         np.zeros((n, 4)), np.zeros((n, 4)), contact)


def run(tracker: ReferenceTracker, start_s: float, end_s: float, contact: np.ndarray,
        support_z_m: float = 0.0) -> list:
    events = []
    for k in range(round((end_s - start_s) / STEP_S)):
        events += tracker.update(start_s + k * STEP_S, contact, support_z_m)
    return events


def test_first_reference_starts_at_its_nominal_time():
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3, nominal_start_s=0.1))
    assert run(tracker, 0.0, 0.1, BOTH) == []
    assert tracker.phase is TrackerPhase.WAITING
    events = tracker.update(0.1, BOTH, 0.02)
    assert events[0].started is not None and tracker.active.start_s == 0.1
    assert tracker.active.support_z_m == 0.02 and tracker.active.serial == 0


@pytest.mark.parametrize("touchdown_s", [0.52, 0.60, 0.75])  # early, nominal, late
def test_next_reference_starts_at_the_measured_touchdown(touchdown_s):
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    tracker.add(reference("periodic", 0.28, 0.08, 0.3, nominal_start_s=0.6))
    tracker.update(0.0, BOTH, 0.0)
    run(tracker, 0.001, 0.3, BOTH)
    assert run(tracker, 0.3, touchdown_s, NONE) == []  # airborne, no touchdown yet
    assert tracker.active.serial == 0 and tracker.active.start_s == 0.0  # still the start's clock
    events = tracker.update(touchdown_s, FRONT, 0.05)
    assert [e.started.serial for e in events if e.started] == [1]
    assert tracker.active.start_s == touchdown_s and tracker.active.support_z_m == 0.05


def test_a_contact_soon_after_take_off_is_not_a_touchdown():
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    tracker.add(reference("periodic", 0.28, 0.08, 0.3))
    tracker.update(0.0, BOTH, 0.0)
    run(tracker, 0.001, 0.3, BOTH)
    run(tracker, 0.3, 0.34, NONE)  # 40 ms off the ground, less than min_airborne_s
    assert tracker.update(0.34, FRONT, 0.0) == []  # a skim, not a landing
    assert tracker.active.serial == 0
    run(tracker, 0.341, 0.40, NONE)
    assert tracker.update(0.40, FRONT, 0.0)[0].started.serial == 1


def test_a_contact_before_the_reference_take_off_is_not_a_touchdown():
    tracker = ReferenceTracker(min_airborne_s=0.0, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    tracker.add(reference("periodic", 0.28, 0.08, 0.3))
    tracker.update(0.0, BOTH, 0.0)
    run(tracker, 0.001, 0.2, NONE)  # bouncing during the push-off
    assert run(tracker, 0.2, 0.29, FRONT) == []
    assert tracker.active.serial == 0


def test_a_late_rear_leg_is_landed_only_once_measured_down():
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    tracker.add(reference("periodic", 0.28, 0.08, 0.3))
    tracker.update(0.0, BOTH, 0.0)
    run(tracker, 0.001, 0.3, BOTH)
    run(tracker, 0.3, 0.6, NONE)
    tracker.update(0.6, FRONT, 0.0)
    assert tracker.landed == (True, False)
    run(tracker, 0.601, 0.7, FRONT)  # the reference has the rear down from 0.08 s: late
    assert tracker.landed == (True, False)
    tracker.update(0.7, BOTH, 0.0)
    assert tracker.landed == (True, True)


def test_a_stop_ends_the_run_when_it_runs_out():
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    stop = reference("stop", 0.5, 0.08, 0.0)
    assert stop.takeoff_time_s is None
    tracker.add(stop)
    tracker.update(0.0, FRONT, 0.0)
    assert run(tracker, 0.001, 0.5, BOTH) == []
    events = tracker.update(0.5, BOTH, 0.0)
    assert events[0].ended and tracker.phase is TrackerPhase.STANDING
    assert tracker.update(0.6, NONE, 0.0) == []


def test_a_touchdown_without_a_next_reference_ends_the_run():
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    tracker.update(0.0, BOTH, 0.0)
    run(tracker, 0.001, 0.3, BOTH)
    run(tracker, 0.3, 0.6, NONE)
    events = tracker.update(0.6, FRONT, 0.0)
    assert events[0].ended and "no next reference" in tracker.end_reason


@pytest.mark.parametrize(("now_s", "contact", "support_z_m", "problem"), [
    (0.1, BOTH, 0.0, "backwards"),  # 0.1 s after 0.2 s
    (float("nan"), BOTH, 0.0, "finite"),
    (0.3, np.array([True, True, False]), 0.0, "shape"),
    (0.3, BOTH, float("nan"), "support_z_m"),
])
def test_a_bad_clock_or_input_is_refused_and_changes_nothing(now_s, contact, support_z_m,
                                                             problem):
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    run(tracker, 0.0, 0.2, BOTH)
    active, sample = tracker.active, tracker.active.reference
    with pytest.raises(ReferenceTrackerError, match=problem):
        tracker.update(now_s, contact, support_z_m)
    assert tracker.active is active and tracker.active.reference is sample
    assert tracker.update(0.2, BOTH, 0.0) == []  # the same time again is fine



def landed_on_the_periodic(copy_in_queue: JumpReference | None = None) -> ReferenceTracker:
    """A tracker that followed a start and has just started its periodic at 0.6 s."""
    tracker = ReferenceTracker(min_airborne_s=0.05, reanchor_window_s=WINDOW_S)
    tracker.add(reference("start", 0.3, 0.0, 0.3))
    tracker.add(reference("periodic", 0.28, 0.08, 0.3, nominal_start_s=0.6, jump_index=1))
    if copy_in_queue is not None:
        tracker.add(copy_in_queue)
    tracker.update(0.0, BOTH, 0.0)
    run(tracker, 0.001, 0.3, BOTH)
    run(tracker, 0.3, 0.6, NONE)
    tracker.update(0.6, FRONT, 0.04)
    return tracker


@pytest.mark.parametrize("arrives_s", [0.6, 0.61, 0.62])
def test_a_copy_of_the_followed_reference_within_the_window_replaces_it(arrives_s):
    tracker = landed_on_the_periodic()
    run(tracker, 0.601, arrives_s + STEP_S / 2, FRONT)
    followed = tracker.active
    copy = reference("periodic", 0.28, 0.08, 0.3, nominal_start_s=0.6, jump_index=1,
                     distance_m=0.72)
    message = tracker.add(copy)
    assert message is not None and "re-anchored" in message and "0.700 -> 0.720" in message
    assert tracker.active.reference is copy and tracker.pending == 0
    assert (tracker.active.serial, tracker.active.start_s, tracker.active.support_z_m) == (
        followed.serial, followed.start_s, followed.support_z_m)


def test_a_copy_after_the_window_is_refused_and_the_followed_one_goes_on():
    tracker = landed_on_the_periodic()
    run(tracker, 0.601, 0.6 + WINDOW_S + 0.002, FRONT)
    followed = tracker.active
    with pytest.raises(ReferenceTrackerError, match="after its start"):
        tracker.add(reference("periodic", 0.28, 0.08, 0.3, nominal_start_s=0.6, jump_index=1,
                              distance_m=0.72))
    assert tracker.active is followed and tracker.pending == 0


def test_a_copy_of_a_queued_reference_replaces_it_in_the_queue():
    copy = reference("periodic", 0.28, 0.08, 0.3, nominal_start_s=0.6, jump_index=1,
                     distance_m=0.72)
    tracker = landed_on_the_periodic(copy_in_queue=copy)
    assert tracker.active.reference is copy and tracker.pending == 0


def test_a_copy_of_a_reference_followed_before_is_never_a_second_jump():
    tracker = landed_on_the_periodic()
    with pytest.raises(ReferenceTrackerError, match="already followed"):
        tracker.add(reference("start", 0.3, 0.0, 0.3))
    assert tracker.pending == 0


def test_a_reference_of_another_jump_is_queued_not_swapped_in():
    tracker = landed_on_the_periodic()
    assert tracker.add(reference("periodic", 0.28, 0.08, 0.3, nominal_start_s=0.9,
                                 jump_index=2)) is None
    assert tracker.pending == 1 and tracker.active.reference.jump_index == 1
