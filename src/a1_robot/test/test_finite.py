"""all_finite: the sum's shortcut never changes the answer of the per-value test."""

import math

import numpy as np
import pytest

from a1_robot.finite import all_finite


@pytest.mark.parametrize(("values", "finite"), [
    ([0.0, 1.5, -2.0], True),
    ([], True),
    ([1.0, math.nan], False),
    ([math.inf, -math.inf], False),  # the sum is NaN
    ([1e308, 1e308], True),  # finite values whose sum overflows
    ((1.0, -math.inf), False),
    (np.array([[1.0, 2.0], [3.0, np.nan]]), False),  # any shape
    (np.zeros((3, 4)), True),
])
def test_all_finite_is_numpys_isfinite_all(values, finite):
    assert all_finite(values) is finite
    assert bool(np.isfinite(np.asarray(values, dtype=float)).all()) is finite
