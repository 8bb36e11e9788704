"""The MPC's table of a jump reference and the horizon cut from it: times, take-off clamp,
contacts, force means."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import HorizonError, HorizonTable
from jump_mpc.srb_model import srb_state
from jump_planner.gait_file import load_gait

GAITS = Path(__file__).resolve().parents[3] / "gaits"
DT = 1.0 / 30.0


@pytest.fixture(scope="module")
def model():
    return PlanarModel()


@pytest.fixture(scope="module")
def reference(model):
    return load_gait(GAITS / "periodic_D0.70.npz", model).placed(0, 0.0, 0.0, distance_m=0.7)


@pytest.fixture(scope="module")
def table(model, reference):
    return HorizonTable(model, reference)


def test_per_sample_states_and_takeoff(model, reference, table):
    for i in (0, 137, 400):
        np.testing.assert_allclose(table.x[i],
                                   srb_state(model, reference.q[i], reference.dq[i]))
    # the periodic gait: rear contact ends at 0.28 s (sample 280 is the first in flight)
    assert reference.takeoff_index == 280
    assert not reference.contact[280].any() and reference.contact[279, 1]


def test_horizon_from_touchdown_clamps_at_takeoff(table):
    horizon = table.horizon(0.0, DT, 10)
    # 8 full steps (0.267 s), one of 13.3 ms up to the take-off at 0.28 s, then 0-length steps
    np.testing.assert_allclose(horizon.step_durations_s[:8], DT)
    assert horizon.step_durations_s[8] == pytest.approx(0.28 - 8 * DT)
    assert horizon.step_durations_s[9] == 0.0
    assert horizon.takeoff_clamped.tolist() == [False] * 9 + [True]
    np.testing.assert_allclose(horizon.x_d[9], table.x[280])
    np.testing.assert_allclose(horizon.x_d[10], table.x[280])
    np.testing.assert_array_equal(horizon.f_d[9], 0.0)
    assert not horizon.contact[9].any()
    # front only, then double contact, then rear only (front lifts off at 0.18 s)
    assert horizon.contact[0].tolist() == [True, False]
    assert horizon.contact[3].tolist() == [True, True]
    assert horizon.contact[7].tolist() == [False, True]


def test_straddling_steps_keep_a_leg_in_contact_and_average_the_force(reference, table):
    """A step is in contact for a leg if any of its samples is; f_d is the step's mean force."""
    horizon = table.horizon(0.05, DT, 10)
    # step 0 covers samples [50, 83): the rear leg touches down at sample 80
    assert horizon.contact[0].tolist() == [True, True]
    np.testing.assert_allclose(horizon.f_d[0], reference.f[50:83].mean(axis=0))
    assert 0.0 < horizon.f_d[0, 3] < reference.f[80:83, 3].mean()
    # step 3 covers [150, 183): the front leg lifts off after sample 179
    assert horizon.contact[3].tolist() == [True, True]
    np.testing.assert_allclose(horizon.f_d[3], reference.f[150:183].mean(axis=0))
    # lever arm of the rear leg in step 0: taken within its contact samples (80..82)
    np.testing.assert_allclose(horizon.r_world_m[0, 1], table.r_world_m[81, 1])


def test_state_reference_is_interpolated_between_samples(table):
    horizon = table.horizon(0.0105, DT, 3)
    np.testing.assert_allclose(horizon.x_d[0], 0.5 * (table.x[10] + table.x[11]))


def test_horizon_in_flight_is_ballistic_and_unclamped(table):
    horizon = table.horizon(0.30, DT, 10)
    np.testing.assert_allclose(horizon.step_durations_s, DT)
    assert not horizon.contact.any() and not horizon.takeoff_clamped.any()
    np.testing.assert_array_equal(horizon.f_d, 0.0)
    # the horizon runs past the gait's end (0.58 s): references hold the last sample
    np.testing.assert_allclose(horizon.x_d[-1], table.x[-1])


def test_times_outside_the_reference_raise_typed_errors(table):
    for bad in (-0.01, 0.6, np.nan):
        with pytest.raises(HorizonError, match="outside the reference"):
            table.horizon(bad, DT, 10)
    with pytest.raises(HorizonError, match="dt_s > 0"):
        table.horizon(0.0, 0.0, 10)


@pytest.mark.parametrize("negative_zeros", [False, True])
@pytest.mark.parametrize("step_s", [DT, 0.025, 0.0012])
def test_prepared_ranges_are_the_lazy_ones_bit_for_bit(model, reference, step_s, negative_zeros):
    """prepare_steps' vectorized rows equal _step's one by one (values, signs of zero, codes),
    also where a reference's forces and torques are -0.0 (a reduction's sum starts at +0.0)."""
    if negative_zeros:
        reference = dataclasses.replace(
            reference, f=np.where(reference.f == 0.0, -0.0, reference.f),
            tau=np.where(reference.tau == 0.0, -0.0, reference.tau))
        assert np.signbit(reference.f[reference.f == 0.0]).all()
    prepared = HorizonTable(model, reference, step_s)
    lazy = HorizonTable(model, reference)
    assert len(prepared._prepared_rows) > 280  # every sample before the take-off, and more
    for key in prepared._prepared_rows:
        first, stop = divmod(key, prepared._range_base)
        row, code = prepared._step(first, stop, False)
        lazy_row, lazy_code = lazy._step(first, stop, False)
        assert code == lazy_code
        np.testing.assert_array_equal(row, lazy_row)
        np.testing.assert_array_equal(np.signbit(row), np.signbit(lazy_row))
        assert not row.flags.writeable


def test_a_prepared_table_cuts_the_horizons_of_an_unprepared_one(model, reference):
    prepared = HorizonTable(model, reference, DT)
    lazy = HorizonTable(model, reference)
    for t0 in np.arange(0.0, 0.3, 0.0071).tolist():  # before, across and after the take-off
        a, b = prepared.horizon(t0, DT, 10), lazy.horizon(t0, DT, 10)
        np.testing.assert_array_equal(a.step_values, b.step_values)
        np.testing.assert_array_equal(a.x_start, b.x_start)
        np.testing.assert_array_equal(a.x_d, b.x_d)
        np.testing.assert_array_equal(a.contact, b.contact)
        assert (a.contact_code, a.full_steps, a.clamped) == (b.contact_code, b.full_steps,
                                                             b.clamped)
        np.testing.assert_array_equal(a.x_start, a.x_d[0])


@pytest.mark.parametrize("step_s", [0.0, -DT, float("nan"), float("inf"), 1e308])
def test_preparing_a_bad_step_raises(model, reference, step_s):
    with pytest.raises(HorizonError, match="step_s"):
        HorizonTable(model, reference, step_s)
