"""Integral action: the constant acceleration in stance that the SRB model does not know.

The MPC's model has the nominal mass, inertia and motors; the robot may carry an unknown payload
(Case III: 2 kg on 12 kg), which under the stance's forces accelerates it less than predicted.
Each solve predicts the state at the end of its first step; the next solve (one step later, on
the same reference) measures it. With the prediction made under the current estimate ``d`` and
the truth under ``d_true`` (both held over a step of ``tau`` in contact), the velocity part of
the error is ``(d_true - d) tau``, so

    d <- clip(d + (1 - exp(-tau / T)) (e_v / tau), -d_max, d_max)

is a first-order low-pass of ``d_true`` (time constant ``T``): integral action, zero where the
model predicts right. ``e`` compares deviations from the reference (measured ``x - x_d(t)``
minus predicted ``x_1 - x_d,1``), so a solve a tick early or late (the schedule runs on 1 ms
tracker states) does not read the reference's own motion over that tick as a disturbance.

``d`` acts on ``(com_vx, com_vz, pitch_rate)`` and only in steps where a leg is in contact (a
payload changes nothing in a ballistic flight); it is kept from jump to jump (the payload stays)
and is not updated in flight or across jump references (the predictions are of another one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jump_mpc.horizon_reference import HorizonTable
from jump_mpc.mpc_settings import DisturbanceSettings

VELOCITY_STATES = slice(3, 6)
"""SRB state components ``d`` acts on: com_vx, com_vz, pitch_rate."""
DISTURBANCE_SIZE = 3
SCHEDULE_TOLERANCE_STEPS = 0.5
"""A measurement counts for a prediction within this fraction of its step of the predicted time:
the next scheduled solve (1 ms late at most), not one after a skipped solve."""


@dataclass(frozen=True)
class Prediction:
    """What one solve predicted for the next one (SI units).

    Attributes:
        table: the jump reference's table the solve used (compared by identity: the same
            reference, prepared once).
        time_s: end of the first step, in the reference's clock.
        step_s: duration of the first step (> 0).
        deviation: (7,) predicted state minus the reference state at ``time_s``.
    """

    table: HorizonTable
    time_s: float
    step_s: float
    deviation: np.ndarray


class DisturbanceEstimator:
    """Low-pass, bounded estimate of a constant stance acceleration (module docstring).

    Args:
        settings: time constant and bounds (``config/mpc_node.yaml`` ``disturbance``).
    """

    def __init__(self, settings: DisturbanceSettings) -> None:
        self.settings = settings
        self._bounds = np.asarray(settings.max_acceleration, dtype=np.float64)
        self.acceleration = np.zeros(DISTURBANCE_SIZE)
        """``d`` (3,): com_vx, com_vz (m/s^2), pitch_rate (rad/s^2)."""
        self.updates = 0

    def reset(self) -> None:
        """Forget the estimate (a new run: nothing is known of its payload)."""
        self.acceleration = np.zeros(DISTURBANCE_SIZE)
        self.updates = 0

    def matches(self, prediction: Prediction | None, table: HorizonTable, time_s: float) -> bool:
        """Whether a solve at ``time_s`` on ``table`` measures ``prediction``."""
        return (
            prediction is not None
            and prediction.table is table
            and abs(time_s - prediction.time_s) <= SCHEDULE_TOLERANCE_STEPS * prediction.step_s
        )

    def update(
        self, prediction: Prediction | None, table: HorizonTable, time_s: float,
        deviation: np.ndarray,
    ) -> bool:
        """Fold in the measured ``deviation`` (7,) from ``table``'s reference at ``time_s``.

        Returns:
            Whether the estimate was updated (``prediction`` matched, the estimate is enabled).
        """
        if not (self.settings.enabled and self.matches(prediction, table, time_s)):
            return False
        step_s = prediction.step_s
        error = (deviation[VELOCITY_STATES] - prediction.deviation[VELOCITY_STATES]) / step_s
        gain = 1.0 - math.exp(-step_s / self.settings.time_constant_s)
        self.acceleration = np.clip(self.acceleration + gain * error, -self._bounds, self._bounds)
        self.updates += 1
        return True
