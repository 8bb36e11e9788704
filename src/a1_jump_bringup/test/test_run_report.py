"""The run's summary and per-jump table: the summary's keys and their order, what counts as a
completed jump, finite-or-None numbers, and rows and header that fit 120 columns."""

import json
import math

import numpy as np
import pytest

from a1_jump_bringup.run_report import (
    SUMMARY_KEYS,
    TABLE_HEADER,
    format_summary,
    jump_row,
    percentiles,
    run_summary,
)
from a1_sim_bridge.run_judge import JumpRecord

WIDTH = 120


def record(from_stone=1, kind="periodic", landed=True, body=(), tips=(), errors_m=(0.01, -0.012,
           0.004, -0.02), pitch_error_rad=0.03) -> dict:
    front, rear = 0.9 + 0.7 * from_stone, 0.539 + 0.7 * from_stone
    landed_x = np.array([front, front, rear, rear]) + np.asarray(errors_m)
    jump = JumpRecord(
        from_stone=from_stone, kind=kind, distance_m=0.7, target_front_x_m=front,
        target_rear_x_m=rear, landed_x_m=landed_x, landed_xy_m=np.column_stack(
            (landed_x, np.full(4, 0.01))),
        landed_on_stone=np.full(4, landed), takeoff_s=2.0, touchdown_s=2.3,
        max_abs_law_nm=33.4, saturated_ticks=12, body_contacts=set(body),
        calf_tip_contacts=set(tips), takeoff_pitch_error_rad=pitch_error_rad,
    )
    return jump.to_dict()


def summary(jumps, failures=(), **changes) -> dict:
    values = dict(
        course="case1", mode="graph", state="estimator", jumps=jumps, jumps_planned=3,
        failures=list(failures), max_asked_nm=41.23456, saturated_fraction=0.0012345678,
        max_friction_ratio=0.41, pitch_rmse_rad=0.052, lateral_drift_m=0.031,
        mpc_solve_ms={"p50": 1.2, "p99": 3.4, "max": 5.0}, pd_period_us=None,
        pd_compute_us={"p50": 80.0, "p99": 150.0, "max": 400.0}, real_time_factor=0.98,
    )
    values.update(changes)
    return run_summary(**values)


def test_the_summary_has_exactly_the_summary_keys_in_order():
    result = summary([record()])
    assert tuple(result) == SUMMARY_KEYS
    assert len(set(SUMMARY_KEYS)) == len(SUMMARY_KEYS)
    json.dumps(result, allow_nan=False)  # JSON-ready


def test_jumps_completed_counts_landed_jumps_without_body_contact():
    jumps = [
        record(0, "start"),
        record(1, body=["trunk"]),  # landed, but the trunk touched
        record(2, landed=False),
        record(3, "periodic", tips=["FR_calf"]),  # a calf tip is not a body contact
    ]
    result = summary(jumps)
    assert result["jumps_completed"] == 2
    assert result["jumps_planned"] == 3


def test_success_and_failure_come_from_the_failure_list():
    ok = summary([record()])
    assert ok["success"] is True and ok["failure"] is None
    failed = summary([record()], failures=["fell", "time limit"])
    assert failed["success"] is False and failed["failure"] == "fell; time limit"


def test_landing_errors_are_per_jump_and_none_when_a_foot_never_landed():
    never = record(2, landed=False, errors_m=(np.nan, 0.0, 0.0, 0.0))
    result = summary([record(errors_m=(0.01, -0.03, 0.0, 0.02)), never])
    assert result["landing_error_m"] == [pytest.approx(0.03), None]


def test_numbers_are_rounded_and_non_finite_ones_are_none():
    result = summary([], pitch_rmse_rad=math.nan, real_time_factor=math.inf,
                     max_friction_ratio=0.123456789)
    assert result["pitch_rmse_rad"] is None and result["real_time_factor"] is None
    assert result["max_friction_ratio"] == 0.123457
    assert result["torque"] == {"max_asked_nm": 41.235, "saturated_fraction": 0.001235}
    assert result["bag"] is None
    assert summary([], bag="runs/x.mcap")["bag"] == "runs/x.mcap"


def test_the_table_header_fits_120_columns():
    assert len(TABLE_HEADER) <= WIDTH


@pytest.mark.parametrize(
    "jump",
    [
        record(0, "start"),
        record(1, "periodic", body=["trunk"], tips=["FL_calf", "FR_calf", "RL_calf", "RR_calf"]),
        record(12, "stop", landed=False, errors_m=(np.nan, np.nan, -0.35, 0.41),
               pitch_error_rad=math.nan),
        record(3, "periodic", body=["RR_thigh"], tips=["RR_calf", "RL_calf"],
               errors_m=(-0.251, 0.305, -0.199, 0.0)),
    ],
    ids=["clean", "trunk-and-all-tips", "failed-landing", "thigh"],
)
def test_rows_of_typical_records_fit_120_columns(jump):
    row = jump_row(jump)
    assert len(row) <= WIDTH, row
    assert "\n" not in row


def test_a_row_of_a_landing_on_both_front_calves_fits_120_columns():
    row = jump_row(record(3, body=["FL_calf", "FR_calf"], tips=["RL_calf", "RR_calf"]))
    assert len(row) <= WIDTH, row


def test_a_row_shows_the_jump_and_its_foot_errors_in_cm():
    row = jump_row(record(2, "periodic", body=["trunk"], tips=["RL_calf", "FR_calf"],
                          errors_m=(0.01, -0.012, 0.004, -0.02)))
    fields = row.split()
    assert fields[:4] == ["2", "periodic", "0.700", "2.300"]
    assert fields[4:6] == ["+1.0", "-1.2"]
    assert fields[7:9] == ["+0.4", "-2.0"]
    assert row.endswith("yes trunk / FR,RL")


def test_a_row_without_contacts_or_landing_shows_dashes_and_nan():
    row = jump_row(record(0, "start", landed=False, errors_m=(np.nan,) * 4,
                          pitch_error_rad=math.nan))
    assert row.endswith("NO - / -")
    assert row.split()[4:8] == ["nan", "nan", "0.539", "nan"]


def test_the_header_names_one_column_per_row_field():
    header_fields = TABLE_HEADER.replace("body / calf tips", "contacts").split()
    row_fields = jump_row(record(body=["trunk"], tips=["FR_calf"])).replace(
        "trunk / FR", "contacts").split()
    assert len(header_fields) == len(row_fields)


def test_percentiles_scale_and_pick_names():
    stats = percentiles([0.001, 0.002, 0.003, 0.010], 1e3, ("p50", "max"))
    assert stats == {"p50": 2.5, "max": 10.0}
    assert percentiles([], 1e3, ("p50",)) is None


def test_format_summary_ends_with_the_verdict():
    text = format_summary(summary([record()]))
    assert text.splitlines()[-1] == "SUCCESS"
    assert "1 of 3 jumps landed" in text
    failed = format_summary(summary([record()], failures=["fell"]))
    assert failed.splitlines()[-1] == "FAILED: fell"
