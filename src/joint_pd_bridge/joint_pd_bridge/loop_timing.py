"""The 1 kHz loop's timing: period and compute time, over the last second and over the run.

Pure. pd_node records every tick (:meth:`LoopTiming.record`, a few array writes); its
diagnostics read the last second's percentiles (:meth:`LoopTiming.window`) and the run's
(:meth:`LoopTiming.run`, from 1 us histograms, so hours of ticks cost a fixed 160 kB).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

HISTOGRAM_MAX_US = 10_000
"""Histogram range [us]; longer periods land in the last bin (and in ``max``)."""


@dataclass(frozen=True)
class TimingStats:
    """Percentiles of one quantity [us]."""

    p50_us: float
    p99_us: float
    max_us: float
    count: int


def _hist_percentile(hist: np.ndarray, fraction: float) -> float:
    cumulative = np.cumsum(hist)
    return float(np.searchsorted(cumulative, fraction * cumulative[-1]))


class LoopTiming:
    """Per-tick period and compute time (s in, us out).

    Args:
        window_ticks: how many recent ticks :meth:`window` covers (1 s at 1 kHz).
    """

    def __init__(self, window_ticks: int = 1000) -> None:
        self._period_us = np.zeros(window_ticks)
        self._compute_us = np.zeros(window_ticks)
        self._period_hist = np.zeros(HISTOGRAM_MAX_US + 1, dtype=np.int64)
        self._compute_hist = np.zeros(HISTOGRAM_MAX_US + 1, dtype=np.int64)
        self._period_max_us = 0.0
        self._compute_max_us = 0.0
        self.ticks = 0
        self.overruns = 0
        """Ticks whose compute (receive to send) exceeded the period."""

    def record(self, period_s: float, compute_s: float, loop_period_s: float) -> None:
        """Record one tick: the time since the previous tick's start, and its compute time."""
        period_us, compute_us = 1e6 * period_s, 1e6 * compute_s
        i = self.ticks % len(self._period_us)
        self._period_us[i] = period_us
        self._compute_us[i] = compute_us
        self._period_hist[min(int(period_us), HISTOGRAM_MAX_US)] += 1
        self._compute_hist[min(int(compute_us), HISTOGRAM_MAX_US)] += 1
        self._period_max_us = max(self._period_max_us, period_us)
        self._compute_max_us = max(self._compute_max_us, compute_us)
        self.overruns += compute_s > loop_period_s
        self.ticks += 1

    def window(self) -> tuple[TimingStats, TimingStats] | None:
        """Return (period, compute) over the last window of ticks, or ``None`` before any."""
        n = min(self.ticks, len(self._period_us))
        if n == 0:
            return None
        return tuple(  # type: ignore[return-value]
            TimingStats(float(np.percentile(v[:n], 50)), float(np.percentile(v[:n], 99)),
                        float(v[:n].max()), n)
            for v in (self._period_us, self._compute_us))

    def run(self) -> tuple[TimingStats, TimingStats] | None:
        """Return (period, compute) over every tick recorded (1 us resolution), or ``None``."""
        if self.ticks == 0:
            return None
        return (
            TimingStats(_hist_percentile(self._period_hist, 0.5),
                        _hist_percentile(self._period_hist, 0.99), self._period_max_us,
                        self.ticks),
            TimingStats(_hist_percentile(self._compute_hist, 0.5),
                        _hist_percentile(self._compute_hist, 0.99), self._compute_max_us,
                        self.ticks),
        )
