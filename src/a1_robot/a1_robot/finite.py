"""The finiteness test of every package's per-tick paths: the robot is never commanded from NaN."""

from __future__ import annotations

import math

import numpy as np


def all_finite(values: np.ndarray | list[float] | tuple[float, ...]) -> bool:
    """Whether every value (an array of any shape, or a flat sequence of numbers) is finite.

    ``np.isfinite(values).all()`` in plain floats: on the handful of values of a tick, two numpy
    calls cost several times more. A sum is finite only if every term is, so one test of the
    sum settles the common case; a sum that is not (a non-finite value, or finite ones whose
    sum overflowed) is settled value by value.
    """
    flat = values.ravel().tolist() if isinstance(values, np.ndarray) else values
    return math.isfinite(sum(flat)) or all(map(math.isfinite, flat))
