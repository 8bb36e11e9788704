"""mpc_node's core: when a solve is due on the robot clock, the jump references it keeps by
``(jump_index, kind)`` and the ones it refuses, and what a solve (or a failed or skipped one)
publishes. TrackerState samples are built directly; references come from the gait library
through the jump sequencer, as the gait library node sends them."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from a1_robot.interfaces import PayloadEstimate, TrackerState
from a1_robot.jump_reference import JumpReference
from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import HorizonError
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_runner import REFERENCES_KEPT, MpcRunner
from jump_mpc.mpc_settings import load_mpc_settings
from jump_planner.gait_library import GaitLibrary
from jump_planner.jump_sequencer import JumpSequencer

GAITS = Path(__file__).resolve().parents[3] / "gaits"
RATE_HZ = 30.0
START_S = 10.0
"""Robot time of the start reference's planned start (and, in these tests, its measured one)."""
FRONTS = np.array([0.2, 0.9, 1.6, 2.3])
SPAN_M = 0.361


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def settings():
    """config/mpc_node.yaml's MPC settings, without its 10 ms wall-time cap: on a loaded test
    machine a solve that runs out of wall time fails, and these tests are about the schedule,
    not the clock."""
    settings = load_mpc_settings()
    return dataclasses.replace(settings, osqp=dataclasses.replace(settings.osqp,
                                                                  time_limit_s=10.0))


@pytest.fixture(scope="module")
def references():
    """The run's first two references: start from stone 0, periodic from stone 1."""
    sequencer = JumpSequencer(GaitLibrary.load(GAITS), lead_time_s=0.15)
    sequencer.set_footholds(FRONTS, FRONTS - SPAN_M)
    start = sequencer.begin(0, START_S)
    periodic = sequencer.step(math.inf)
    assert [s.kind for s in start + periodic] == ["start", "periodic"]
    return start[0], periodic[0]


@pytest.fixture
def runner(model, settings):
    return MpcRunner(JumpingMpc(model, settings, rate_hz=RATE_HZ, horizon_steps=10), model)


@pytest.fixture
def loaded(runner, references):
    for reference in references:
        runner.add_reference(reference)
    return runner


def tracker_on(reference: JumpReference, time_in_segment_s: float, serial: int = 0,
               stamp_s: float | None = None, **changes) -> TrackerState:
    """The tracker state of the loop following ``reference``, measured on it."""
    i = reference.sample_index(time_in_segment_s)
    values = dict(
        stamp_s=START_S + time_in_segment_s if stamp_s is None else stamp_s,
        loop_mode="active", state_valid=True, phase="jumping", segments_received=serial + 1,
        pending_segments=0, serial=serial, jump_index=reference.jump_index, kind=reference.kind,
        nominal_start_s=reference.start_time_s, time_in_segment_s=time_in_segment_s,
        takeoff_time_s=0.4, support_z_m=0.0, mpc_active=True, contact_front=True,
        contact_rear=True, q=reference.q[i].copy(), v=reference.dq[i].copy(),
    )
    values.update(changes)
    return TrackerState(**values)


# ---- references

def test_add_reference_returns_its_key_and_counts_it(runner, references):
    start, periodic = references
    assert runner.add_reference(start) == (0, "start")
    assert runner.add_reference(periodic) == (1, "periodic")
    assert runner.counters.references == 2 and runner.counters.rejected_references == 0


def test_a_reference_the_mpc_cannot_use_is_refused_counted_and_not_kept(runner, references):
    start = references[0]
    q = start.q.copy()
    q[:, 0] = 1.7e308  # finite, but the feet minus the CoM are not
    with pytest.raises(HorizonError, match="lever arms"):
        runner.add_reference(dataclasses.replace(start, q=q))
    assert runner.counters.rejected_references == 1
    assert runner.counters.references == 0
    assert runner.step(tracker_on(start, 0.1)) is None
    assert runner.counters.skipped == 1  # nothing was kept under its key


def test_only_the_newest_references_are_kept(runner, references):
    start = references[0]
    for jump_index in range(REFERENCES_KEPT + 1):
        runner.add_reference(dataclasses.replace(start, jump_index=jump_index))
    assert runner.step(tracker_on(start, 0.1, jump_index=0)) is None
    assert runner.counters.skipped == 1  # the oldest was dropped
    assert runner.step(tracker_on(start, 0.1, jump_index=1, serial=1)) is not None


def test_a_reference_sent_again_replaces_the_old_one_and_stays(runner, references):
    start = references[0]
    for jump_index in (0, 1, 2, 3, 0, 4):  # 0 again: it becomes the newest
        runner.add_reference(dataclasses.replace(start, jump_index=jump_index))
    assert runner.step(tracker_on(start, 0.1, jump_index=0)) is not None
    assert runner.step(tracker_on(start, 0.1, jump_index=1, serial=1)) is None


# ---- schedule

def test_not_due_without_an_active_mpc_a_valid_state_or_a_reference(loaded, references):
    start = references[0]
    for changes in ({"mpc_active": False}, {"state_valid": False}, {"serial": -1}):
        state = tracker_on(start, 0.1, **changes)
        assert not loaded.due(state)
        assert loaded.step(state) is None
    assert loaded.counters.solves == 0 and loaded.counters.skipped == 0


def test_due_at_a_new_serials_first_state_then_on_the_rate_grid(loaded, references):
    start = references[0]
    solved = []
    for k in range(101):  # 1 kHz for 0.1 s
        state = tracker_on(start, k * 1e-3)
        due = loaded.due(state)
        torque = loaded.step(state)
        assert (torque is not None) == due
        if due:
            solved.append(k)
    # due at start + n / 30 Hz: 0, 33.3, 66.7, 100 ms -> the first 1 ms tick at or after each
    assert solved == [0, 34, 67, 100]
    assert loaded.counters.solves == 4


def test_due_has_no_side_effect(loaded, references):
    state = tracker_on(references[0], 0.0)
    assert loaded.due(state) and loaded.due(state)
    loaded.step(state)
    assert not loaded.due(tracker_on(references[0], 0.001))


def test_a_gap_solves_once_and_the_grid_stays_on_the_references_clock(loaded, references):
    start = references[0]
    loaded.step(tracker_on(start, 0.0))
    assert loaded.step(tracker_on(start, 0.210)) is not None  # 6 periods missed
    assert loaded.counters.solves == 2
    for t in (0.211, 0.220, 0.233):
        assert loaded.step(tracker_on(start, t)) is None
    # the next grid point is 7 / 30 = 233.3 ms after the start, not 210 + 33.3 ms
    assert loaded.step(tracker_on(start, 0.234)) is not None
    assert loaded.counters.solves == 3


def test_a_new_serial_is_due_at_once_off_the_grid(loaded, references):
    start, periodic = references
    loaded.step(tracker_on(start, 0.0))
    assert not loaded.due(tracker_on(start, 0.010))
    state = tracker_on(periodic, 0.0, serial=1, stamp_s=START_S + 0.710)
    assert loaded.due(state)
    torque = loaded.step(state)
    assert torque is not None and torque.serial == 1
    assert not loaded.due(tracker_on(periodic, 0.010, serial=1, stamp_s=START_S + 0.720))
    assert loaded.due(tracker_on(periodic, 0.034, serial=1, stamp_s=START_S + 0.744))


def test_a_copy_of_the_followed_reference_is_solved_on_at_once_and_the_grid_stays(
    loaded, references
):
    start, periodic = references
    loaded.step(tracker_on(start, 0.0))
    copy = dataclasses.replace(start, distance_m=start.distance_m + 0.02)  # the planner's
    loaded.add_reference(periodic)  # another key: nothing due
    assert not loaded.due(tracker_on(start, 0.002))
    loaded.add_reference(dataclasses.replace(start, start_time_s=START_S + 60.0))
    assert not loaded.due(tracker_on(start, 0.002))  # the same key in another run: no copy
    loaded.add_reference(copy)
    assert loaded.due(tracker_on(start, 0.002))
    assert loaded.step(tracker_on(start, 0.002)) is not None
    assert loaded.counters.solves == 2
    assert not loaded.due(tracker_on(start, 0.003))
    assert loaded.due(tracker_on(start, 0.034))  # start + 1 / 30 Hz, as before the copy


# ---- results

def test_at_the_references_own_state_the_correction_is_small(loaded, references):
    for reference, serial in zip(references, (0, 1), strict=True):
        for t in (0.0, 0.1, 0.2):
            state = tracker_on(reference, t, serial=serial, stamp_s=START_S + serial + t)
            torque = loaded.step(state)
            assert torque is not None
            assert torque.stamp_s == state.stamp_s and torque.serial == serial
            assert torque.delta_tau_nm.shape == (4,)
            assert np.all(np.abs(torque.delta_tau_nm) < 1.0), torque.delta_tau_nm
    assert loaded.counters.solves == 6 and loaded.counters.failures == 0
    assert len(loaded.counters.solve_times_s) == 6 and len(loaded.counters.iterations) == 6
    assert 0.0 < loaded.counters.max_friction_ratio < loaded.mpc.settings.friction_coefficient


def test_the_state_is_shifted_into_the_references_frame(model, settings, references):
    start = references[0]
    on_ground, on_box = (MpcRunner(JumpingMpc(model, settings, RATE_HZ, 10), model)
                         for _ in range(2))
    for runner in (on_ground, on_box):
        runner.add_reference(start)
    state = tracker_on(start, 0.1)
    state.q[2] += 0.05  # off the reference, so the correction is not zero
    raised_q = state.q.copy()
    raised_q[1] += 0.07
    raised = dataclasses.replace(state, q=raised_q, support_z_m=0.07)
    a, b = on_ground.step(state), on_box.step(raised)
    np.testing.assert_allclose(b.delta_tau_nm, a.delta_tau_nm, atol=1e-6)
    assert np.max(np.abs(a.delta_tau_nm)) > 1e-3


def test_a_missing_reference_is_skipped_and_counted(loaded, references):
    state = tracker_on(references[0], 0.1, jump_index=2)  # no start from stone 2
    assert loaded.step(state) is None
    assert loaded.counters.skipped == 1 and loaded.counters.solves == 0
    assert "no reference" in loaded.counters.last_problem
    state = tracker_on(references[0], 0.1, kind="stop", serial=1)  # (0, "stop"): none either
    assert loaded.step(state) is None
    assert loaded.counters.skipped == 2


def test_a_time_outside_the_reference_is_skipped_and_counted(loaded, references):
    state = tracker_on(references[0], 5.0)  # the start reference lasts 0.7 s
    assert loaded.step(state) is None
    assert loaded.counters.skipped == 1 and loaded.counters.solves == 0
    assert "MPC skipped" in loaded.counters.last_problem


def test_a_failed_solve_publishes_nothing_and_is_counted(model, settings, references):
    capped = dataclasses.replace(settings, osqp=dataclasses.replace(settings.osqp, max_iter=1))
    runner = MpcRunner(JumpingMpc(model, capped, RATE_HZ, 10), model)
    start = references[0]
    runner.add_reference(start)
    state = tracker_on(start, 0.1)
    state.q[1] += 0.03
    state.q[2] += 0.1  # far enough off the reference that one iteration cannot solve it
    assert runner.step(state) is None
    assert runner.counters.solves == 1 and runner.counters.failures == 1
    assert runner.counters.last_problem.startswith("solve failed")
    assert runner.last_result is not None and not runner.last_result.ok


def test_a_new_run_forgets_the_last_runs_disturbance_estimate(model, settings, references):
    """The estimate (switched on here) learns within a reference; a start reference (a new run)
    resets it, a periodic one keeps it."""
    estimating = dataclasses.replace(settings, disturbance=dataclasses.replace(
        settings.disturbance, max_acceleration=(3.0, 6.0, 30.0)))
    runner = MpcRunner(JumpingMpc(model, estimating, rate_hz=RATE_HZ, horizon_steps=10), model)
    start, periodic = references
    for reference in references:
        runner.add_reference(reference)
    for k in range(4):
        state = tracker_on(start, k / RATE_HZ)
        state.q[1] -= 0.002 * k  # sagging more than predicted: something pulls it down
        runner.step(state)
    estimator = runner.mpc.disturbance
    assert estimator.updates == 3 and estimator.acceleration[1] < 0.0
    runner.step(tracker_on(periodic, 0.0, serial=1, stamp_s=START_S + 1.0))
    assert estimator.updates == 3
    runner.step(tracker_on(start, 0.0, serial=2, stamp_s=START_S + 5.0))  # the next run
    assert estimator.updates == 0 and not estimator.acceleration.any()


# ---- the weights of a run with a payload

def weighing(payload_kg: float, stamp_s: float = START_S - 0.2) -> PayloadEstimate:
    return PayloadEstimate(stamp_s=stamp_s, payload_kg=payload_kg, window_s=0.3)


def first_correction(runner: MpcRunner, start: JumpReference) -> np.ndarray:
    torque = runner.step(tracker_on(start, 0.0, v=start.dq[0] + 0.1))  # off the reference
    assert torque is not None
    return torque.delta_tau_nm


@pytest.mark.parametrize(("payload_kg", "weights"), [(1.5, "payload"), (0.99, "nominal"),
                                                     (None, "nominal")])
def test_a_run_starts_on_the_weights_of_its_weighing(model, settings, references, payload_kg,
                                                     weights):
    """At or above the threshold the run's solves are those of an MPC built with the payload
    weights, bit for bit; below it (or with no weighing) those of the nominal MPC."""
    threshold = settings.payload_weights.threshold_kg
    assert threshold == 1.0 and settings.payload_weights.com_velocity_multiplier != 1.0
    start, _ = references
    runner = MpcRunner(JumpingMpc(model, settings, rate_hz=RATE_HZ, horizon_steps=10), model)
    runner.add_reference(start)
    if payload_kg is not None:
        runner.add_payload_estimate(weighing(payload_kg))
    chosen = settings.with_payload_weights() if weights == "payload" else settings
    only = dataclasses.replace(chosen, payload_weights=dataclasses.replace(
        chosen.payload_weights, com_velocity_multiplier=1.0))  # those weights, whatever comes
    alone = MpcRunner(JumpingMpc(model, only, rate_hz=RATE_HZ, horizon_steps=10), model)
    alone.add_reference(start)
    correction = first_correction(runner, start)
    assert np.array_equal(correction, first_correction(alone, start))
    unweighed = MpcRunner(JumpingMpc(model, settings, rate_hz=RATE_HZ, horizon_steps=10), model)
    unweighed.add_reference(start)
    assert np.array_equal(correction, first_correction(unweighed, start)) is (weights == "nominal")
    assert runner.mpc.payload_weights is (weights == "payload")
    counters = runner.counters
    assert (counters.runs, counters.payload_weight_runs) == (1, int(weights == "payload"))
    assert counters.run_payload_kg == payload_kg
    assert counters.unweighed_runs == int(payload_kg is None)


def test_the_payload_weights_multiply_only_the_com_velocity_weights(settings):
    heavy = settings.with_payload_weights()
    factor = settings.payload_weights.com_velocity_multiplier
    names = ("com_x", "com_z", "pitch", "com_vx", "com_vz", "pitch_rate")
    for name, nominal, loaded in zip(names, settings.state_weights, heavy.state_weights,
                                     strict=True):
        assert loaded == (nominal * factor if name in ("com_vx", "com_vz") else nominal)


def test_a_stale_implausible_or_later_weighing_is_not_used_and_the_last_received_is(
        model, settings, references):
    start, _ = references
    runner = MpcRunner(JumpingMpc(model, settings, rate_hz=RATE_HZ, horizon_steps=10), model)
    runner.add_reference(start)
    limits = settings.payload_weights
    runner.add_payload_estimate(weighing(1.8, stamp_s=START_S - limits.max_age_s - 0.01))
    first_correction(runner, start)
    assert not runner.mpc.payload_weights and runner.counters.unweighed_runs == 1
    assert "no weighing" in runner.counters.last_problem

    def run_start(serial: int, stamp_s: float) -> None:
        runner.step(tracker_on(start, 0.0, serial=serial, stamp_s=stamp_s))

    # exactly max_age_s old, at exactly the threshold: used
    runner.add_payload_estimate(weighing(limits.threshold_kg, stamp_s=START_S))
    run_start(1, START_S + limits.max_age_s)
    assert runner.mpc.payload_weights and runner.counters.run_payload_kg == limits.threshold_kg
    # one stamped ahead of the clock (a restarted simulator) is not used, nor does it block the
    # next one received
    runner.add_payload_estimate(weighing(1.8, stamp_s=START_S + 100.0))
    run_start(2, START_S + 10.0)
    assert not runner.mpc.payload_weights and runner.counters.run_payload_kg is None
    runner.add_payload_estimate(weighing(1.8, stamp_s=START_S + 14.9))
    run_start(3, START_S + 15.0)
    assert runner.mpc.payload_weights and runner.counters.run_payload_kg == 1.8
    # beyond +-max_abs_kg: a broken weighing, not a load
    runner.add_payload_estimate(weighing(limits.max_abs_kg + 0.5, stamp_s=START_S + 19.9))
    run_start(4, START_S + 20.0)
    assert not runner.mpc.payload_weights and "beyond" in runner.counters.last_problem
    assert runner.counters.unweighed_runs == 3
    runner.add_payload_estimate(weighing(-(limits.max_abs_kg + 0.5), stamp_s=START_S + 24.9))
    run_start(5, START_S + 25.0)
    assert runner.counters.run_payload_kg is None and runner.counters.unweighed_runs == 4


def test_a_multiplier_of_one_keeps_every_run_on_the_nominal_weights(model, settings, references):
    off = dataclasses.replace(settings, payload_weights=dataclasses.replace(
        settings.payload_weights, com_velocity_multiplier=1.0))
    start, _ = references
    runner = MpcRunner(JumpingMpc(model, off, rate_hz=RATE_HZ, horizon_steps=10), model)
    runner.add_reference(start)
    runner.add_payload_estimate(weighing(2.0))
    first_correction(runner, start)
    assert not runner.mpc.payload_weights and runner.counters.payload_weight_runs == 0
    assert runner.counters.run_payload_kg == 2.0
