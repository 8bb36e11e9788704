"""A simulated motion-capture system: the trunk's pose at a rate, late, noisy, sometimes lost.

Labs that jump the A1 on stones fuse motion capture (proprioception alone drifts about 1 cm per
jump in x, with nothing to pull it back). :class:`MocapSimulator` plays that system honestly for
the simulator: every ``1 / rate_hz`` of simulated time it captures the trunk's true pose, adds
Gaussian noise (position, and a small rotation about a random axis), drops the sample with
probability ``dropout``, and delivers it ``latency_s`` later, stamped with its capture time (as a
mocap system's driver does). Pure: no rclpy; randomness from its own seeded generator, so a run
is reproducible. sim_node publishes the samples on ``/mocap/pose``; the headless harness hands
them to the estimator directly.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from a1_robot.orientation import multiply_quaternions
from a1_sim_bridge.sim_core import GroundTruth


@dataclass(frozen=True)
class MocapSettings:
    """The simulated system (sim_node's ``mocap_*`` parameters; SI units).

    Attributes:
        rate_hz: capture rate (0: no motion capture); must divide the 1 kHz physics rate.
        latency_s: capture to delivery.
        position_noise_m: std of each position coordinate's noise.
        orientation_noise_rad: std of the rotation angle's noise.
        dropout: probability that a sample is lost.
        seed: the noise and dropout generator's seed.
    """

    rate_hz: float = 100.0
    latency_s: float = 0.015
    position_noise_m: float = 0.001
    orientation_noise_rad: float = 0.003
    dropout: float = 0.02
    seed: int = 0

    def __post_init__(self) -> None:
        values = (self.rate_hz, self.latency_s, self.position_noise_m,
                  self.orientation_noise_rad, self.dropout)
        if not all(math.isfinite(v) and v >= 0.0 for v in values) or self.dropout > 1.0:
            raise ValueError(f"mocap settings must be finite, >= 0, dropout <= 1: {self}")


def mocap_settings(params: Mapping[str, object]) -> MocapSettings:
    """Return the settings of sim_node's ``mocap_*`` parameters (the node's and the harness's)."""
    return MocapSettings(
        rate_hz=float(params["mocap_rate_hz"]), latency_s=float(params["mocap_latency_s"]),
        position_noise_m=float(params["mocap_position_noise_m"]),
        orientation_noise_rad=float(params["mocap_orientation_noise_rad"]),
        dropout=float(params["mocap_dropout"]), seed=int(params["mocap_seed"]))


@dataclass(frozen=True)
class MocapSample:
    """One delivered pose: captured at ``stamp_s`` (simulated time), world frame."""

    stamp_s: float
    position_m: np.ndarray
    quaternion_wxyz: np.ndarray


class MocapSimulator:
    """Captures, spoils and delays the trunk's pose (module docstring). Not thread-safe.

    Args:
        settings: the system.
        timestep_s: the simulator's step (captures fall on its grid).
    """

    def __init__(self, settings: MocapSettings, timestep_s: float) -> None:
        self.settings = settings
        self.enabled = settings.rate_hz > 0.0
        self._rng = np.random.default_rng(settings.seed)
        self._period_steps = 0
        if self.enabled:
            steps = 1.0 / (settings.rate_hz * timestep_s)
            if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
                raise ValueError(f"mocap rate {settings.rate_hz} Hz does not divide the "
                                 f"{1.0 / timestep_s:.0f} Hz physics rate")
            self._period_steps = round(steps)
        self._in_flight: deque[tuple[float, MocapSample]] = deque()
        self.captured = 0
        self.dropped = 0

    def after_step(
        self, step: int, sim_time_s: float, truth: Callable[[], GroundTruth]
    ) -> list[MocapSample]:
        """Capture at this step if due; return the samples whose delivery time has come.

        ``truth()`` is called only at a capture.
        """
        if not self.enabled:
            return []
        settings = self.settings
        if step % self._period_steps == 0:
            pose = truth()
            self.captured += 1
            if self._rng.random() < settings.dropout:
                self.dropped += 1
            else:
                position = pose.position_m + self._rng.normal(0.0, settings.position_noise_m, 3)
                axis = self._rng.normal(size=3)
                axis /= np.linalg.norm(axis)
                angle = self._rng.normal(0.0, settings.orientation_noise_rad)
                noise = np.concatenate(([math.cos(angle / 2)], math.sin(angle / 2) * axis))
                quaternion = np.array(multiply_quaternions(pose.quaternion_wxyz, noise))
                sample = MocapSample(sim_time_s, position, quaternion / np.linalg.norm(quaternion))
                self._in_flight.append((sim_time_s + settings.latency_s, sample))
        delivered = []
        while self._in_flight and self._in_flight[0][0] <= sim_time_s + 1e-9:
            delivered.append(self._in_flight.popleft()[1])
        return delivered
