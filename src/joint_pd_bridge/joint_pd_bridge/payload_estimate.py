"""The payload the robot carries, weighed from its motors' torques while it stands still.

Standing still on both pairs (``v`` = 0, no acceleration), the planar equations of motion reduce
to ``g(q) = S^T tau + sum_pairs J_pair(q)^T f_pair``: each pair's two joint rows give its foot
force from its measured pair torques (the thigh and calf torques summed over the pair's two
motors, the A1's ``tauEst``),

    f_pair = J_pair,joints(q)^-T (g_joints(q) - tau_pair),

and the feet carry the whole robot: ``m = (f_front,z + f_rear,z) / g``. The joint rows of ``g``
hold only the legs' own weight, so a load on the trunk is in ``m`` and nowhere else:
``payload = m - the model's mass``. A controller knows nothing else of it (Case III's load is
unknown): the MPC chooses its weights by this estimate (``jump_mpc.mpc_runner``).

:class:`PayloadWeigher` averages the samples of the last ``window_s`` in which the robot stood
still (every foot down, every planar rate within ``max_rate``) and gives the estimate every
``publish_period_s`` once the window is full (one weighing of the window's mean pose and
torques); a sample that moves empties the window (a push or a step is no weighing). In the
simulator the weighing is exact to a few grams (its model is the simulator's: README, *The robust
loop*); on the robot the motors' torque estimate is not, and its bias shows as a payload on
the unloaded robot: weigh the robot bare once and set ``bare_offset_kg`` to what it reads.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.interfaces import PayloadEstimate
from a1_robot.planar_model import PlanarModel
from a1_robot.settings import setting
from joint_pd_bridge.control_laws import JOINT_COLUMNS, PAIR_JOINTS, pair_sums_sdk

SAMPLE_SIZE = PlanarModel.NQ + PAIR_JOINTS * len(JOINT_COLUMNS)
"""A sample: ``q`` (7) and the pair torques (4)."""
WINDOW_TOLERANCE_S = 1e-9
"""Robot times this close count as equal (ticks of 1 ms summed in floating point)."""


@dataclass(frozen=True)
class PayloadWeighingSettings:
    """The weighing (``config/jump_controller.yaml``, ``payload_weighing``; SI units).

    Attributes:
        window_s: the samples averaged (standing still throughout).
        max_rate: the largest ``|v|`` of any planar coordinate (m/s, rad/s) that counts as still.
        publish_period_s: how often an estimate is given once the window is full.
        bare_offset_kg: what the bare robot weighs beyond the model (kg; the motors' torque
            estimate's bias, measured once on the unloaded robot), subtracted from every
            weighing: 0 in the simulator, whose motors report the torque they apply.
    """

    window_s: float = setting(gt=0.0)
    max_rate: float = setting(gt=0.0)
    publish_period_s: float = setting(gt=0.0)
    bare_offset_kg: float = setting()


def pair_torques_nm(tau_sdk_nm: np.ndarray) -> np.ndarray:
    """Return ``[front thigh, front calf, rear thigh, rear calf]`` (4,): each summed over its pair.

    ``tau_sdk_nm``: at least the 12 motors' torques in SDK order (the LowState's ``tau_est``).
    """
    return pair_sums_sdk(tau_sdk_nm)


def standing_mass_kg(model: PlanarModel, q: np.ndarray, pair_torques: np.ndarray) -> float:
    """Return the mass the feet carry (kg) in a static stance at ``q`` (7,) (module doc).

    ``pair_torques``: (4,) as :func:`pair_torques_nm`.
    """
    gravity = model.gravity(q)
    jacobians = model.foot_jacobians(q)
    normal_force_n = 0.0
    for pair, joints in enumerate(JOINT_COLUMNS):
        own = slice(PAIR_JOINTS * pair, PAIR_JOINTS * (pair + 1))
        force = np.linalg.solve(jacobians[pair][:, joints].T,
                                gravity[joints] - pair_torques[own])
        normal_force_n += float(force[1])
    return normal_force_n / model.params.gravity_m_s2


class PayloadWeigher:
    """Weighs the standing robot (module docstring). Not thread-safe.

    Args:
        model: the planar model (the nominal robot's mass and legs).
        settings: window, stillness and period.
    """

    def __init__(self, model: PlanarModel, settings: PayloadWeighingSettings) -> None:
        self.model = model
        self.settings = settings
        self._samples: deque[tuple[float, list[float]]] = deque()
        """(robot time s, ``q`` (7) and pair torques (4)) of the window's samples, oldest
        first."""
        self._sums = [0.0] * SAMPLE_SIZE
        """The window's samples summed: a tick adds its sample and subtracts those it drops,
        so the tick that weighs does not pass over the window's ~300 samples (a constant cost
        per tick instead of one spike per period)."""
        self._next_due_s = -math.inf

    def reset(self) -> None:
        """Empty the window (the robot moved, or stopped standing)."""
        self._samples.clear()
        self._sums = [0.0] * SAMPLE_SIZE
        self._next_due_s = -math.inf

    def add(
        self,
        now_s: float,
        q: np.ndarray,
        v: np.ndarray,
        tau_sdk_nm: np.ndarray,
        feet_down: bool,
    ) -> PayloadEstimate | None:
        """Take one tick's sample; return an estimate when one is due, else ``None``.

        ``feet_down``: every foot on the ground. A sample that is not, that moves faster than
        ``max_rate``, that is not finite or that is stamped before the last one empties the
        window; so does a weighing that cannot be solved (a singular leg) or is not finite.
        Never raises for such input.
        """
        max_rate = self.settings.max_rate
        values = [*np.asarray(q, dtype=np.float64).tolist(), *pair_torques_nm(tau_sdk_nm).tolist()]
        # a NaN rate is not <= max_rate: not still
        still = feet_down and all(abs(rate) <= max_rate for rate in np.asarray(v).tolist())
        samples = self._samples
        if not (still and all_finite(values) and math.isfinite(now_s)) or (
                samples and now_s < samples[-1][0]):
            self.reset()
            return None
        sums = self._sums
        samples.append((now_s, values))
        self._sums = sums = [total + value for total, value in zip(sums, values, strict=True)]
        window_s = self.settings.window_s - WINDOW_TOLERANCE_S
        if now_s - samples[0][0] < window_s:
            return None
        while len(samples) > 1 and now_s - samples[1][0] >= window_s:
            _, oldest = samples.popleft()  # not needed to span the window
            self._sums = sums = [total - value for total, value in zip(sums, oldest, strict=True)]
        if now_s < self._next_due_s:
            return None
        self._next_due_s = now_s + self.settings.publish_period_s - WINDOW_TOLERANCE_S
        # one weighing of the window's mean pose and torques: standing still, the mass is
        # linear in their sub-millimetre, sub-N-m wobble
        mean = np.array(sums) / len(samples)
        try:
            mass_kg = standing_mass_kg(self.model, mean[:PlanarModel.NQ], mean[PlanarModel.NQ:])
        except np.linalg.LinAlgError:
            mass_kg = math.nan
        if not math.isfinite(mass_kg):
            self.reset()
            return None
        return PayloadEstimate(
            stamp_s=now_s,
            payload_kg=mass_kg - self.model.total_mass_kg - self.settings.bare_offset_kg,
            window_s=now_s - samples[0][0],
        )
