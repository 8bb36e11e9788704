"""The 1 kHz loop's timing statistics: the last window's exact percentiles versus the run's
1 us histogram percentiles, the histogram's clamp of long periods, and the overrun count."""

import numpy as np
import pytest

from joint_pd_bridge.loop_timing import HISTOGRAM_MAX_US, LoopTiming

PERIOD_S = 0.001


def test_no_ticks_gives_no_statistics():
    timing = LoopTiming()
    assert timing.window() is None
    assert timing.run() is None
    assert timing.ticks == 0 and timing.overruns == 0


def test_window_percentiles_are_exact_over_the_recorded_ticks():
    timing = LoopTiming(window_ticks=100)
    periods_us = np.arange(1, 11) * 100.0  # 100 .. 1000 us
    for period_us in periods_us:
        timing.record(period_us * 1e-6, 0.5 * period_us * 1e-6, PERIOD_S)
    period, compute = timing.window()
    assert period.count == compute.count == 10
    assert period.p50_us == pytest.approx(np.percentile(periods_us, 50))  # 550, interpolated
    assert period.p99_us == pytest.approx(np.percentile(periods_us, 99))
    assert period.max_us == pytest.approx(1000.0)
    assert compute.p50_us == pytest.approx(275.0)
    assert compute.max_us == pytest.approx(500.0)


def test_the_window_covers_only_the_last_window_ticks_but_the_run_covers_all():
    timing = LoopTiming(window_ticks=10)
    for _ in range(90):
        timing.record(5e-3, 1e-4, PERIOD_S)  # 90 slow ticks: 5000 us
    for _ in range(10):
        timing.record(1e-3, 1e-4, PERIOD_S)  # then 10 at 1000 us
    period, _ = timing.window()
    assert period.count == 10
    assert period.p50_us == pytest.approx(1000.0) and period.max_us == pytest.approx(1000.0)
    run_period, run_compute = timing.run()
    assert run_period.count == run_compute.count == 100
    assert run_period.p50_us == 5000.0 and run_period.p99_us == 5000.0
    assert run_period.max_us == pytest.approx(5000.0)  # the exact max, not a bin


def test_the_run_percentiles_have_1_us_resolution():
    timing = LoopTiming()
    for period_us in (1000.2, 1000.7, 1001.9, 1003.5):
        timing.record(period_us * 1e-6, 1e-4, PERIOD_S)
    period, _ = timing.run()
    # bins are whole us (floor): 1000, 1000, 1001, 1003; half of 4 ticks is reached at 1000
    assert period.p50_us == 1000.0
    assert period.p99_us == 1003.0
    assert period.max_us == pytest.approx(1003.5)


def test_run_p99_picks_the_rare_slow_tick_only_above_one_percent():
    timing = LoopTiming()
    for _ in range(990):
        timing.record(1e-3, 2e-4, PERIOD_S)
    for _ in range(10):
        timing.record(3e-3, 2e-4, PERIOD_S)  # exactly 1 %: p99 still in the bulk
    assert timing.run()[0].p99_us == 1000.0
    timing.record(3e-3, 2e-4, PERIOD_S)  # now more than 1 %
    assert timing.run()[0].p99_us == 3000.0


def test_periods_beyond_the_histogram_land_in_the_last_bin_and_in_max():
    timing = LoopTiming()
    timing.record(0.5, 1e-4, PERIOD_S)  # 500 000 us: a half-second stall
    timing.record(0.25, 1e-4, PERIOD_S)
    period, _ = timing.run()
    assert period.p50_us == float(HISTOGRAM_MAX_US)
    assert period.p99_us == float(HISTOGRAM_MAX_US)
    assert period.max_us == pytest.approx(500_000.0)
    assert timing.window()[0].max_us == pytest.approx(500_000.0)


def test_overruns_count_compute_longer_than_the_loop_period():
    timing = LoopTiming()
    timing.record(1e-3, 0.9e-3, PERIOD_S)
    timing.record(1e-3, 1.0e-3, PERIOD_S)  # equal: not an overrun
    timing.record(2e-3, 1.2e-3, PERIOD_S)
    timing.record(1e-3, 3.0e-3, PERIOD_S)
    assert timing.overruns == 2
    assert timing.ticks == 4
    _, compute = timing.run()
    assert compute.max_us == pytest.approx(3000.0)
