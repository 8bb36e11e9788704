"""Leg odometry's measurements: joint pairs, foot contacts and the trunk-to-foot kinematics.

Pure (no rclpy), plain floats. What the state estimator's Kalman update measures
(:mod:`joint_pd_bridge.sagittal_filter`) comes from here:

- **Pairs**: a planar joint's angle (rate) is the mean of its left and right motors
  (:func:`pair_means`, :data:`~joint_pd_bridge.planar_state.PAIR_MOTORS_SDK`).
- **Contacts**, with hysteresis (:func:`foot_contacts`): a foot is in contact from its
  ``footForce`` rising above ``touchdown_counts`` until it falls below ``liftoff_counts`` (the
  simulator's scale is 1 count = 1 N, ``a1_sim_bridge.sim_core.FOOT_FORCE_COUNTS_PER_NEWTON``;
  the real robot's is uncalibrated and drifts). A pair is in contact when either of its feet
  is (:func:`pair_contacts`).
- **Kinematics** (:class:`FootKinematics`): each pair's trunk-to-foot vector ``r = p_foot -
  p_trunk`` (world frame, from the planar model at the measured pitch and joints) and its rate
  ``r_dot``. A stance foot stays on its stone, so the trunk position follows from the foothold
  and the trunk velocity is ``-r_dot``.
- **Rolling** (optional, :func:`rolling_compensated`): a foot sphere rolling without slipping
  moves its centre with the calf's angle; the point that stays put is the centre shifted by
  ``-R theta``.
"""

from __future__ import annotations

import numpy as np

from a1_robot.planar_model import PlanarModel
from joint_pd_bridge.planar_state import FRONT_LEGS_SDK, REAR_LEGS_SDK


def pair_means(values: list[float], pairs: tuple[tuple[int, int], ...]) -> tuple[float, ...]:
    """Return the mean of each ``(a, b)`` pair of positions in ``values`` (plain floats).

    ``(values[a] + values[b]) * 0.5``: the value a numpy mean over the pair gives, without the
    numpy calls.
    """
    return tuple([(values[a] + values[b]) * 0.5 for a, b in pairs])


def foot_contacts(
    foot_force: list[float], in_contact: list[bool], touchdown_counts: float,
    liftoff_counts: float,
) -> list[bool]:
    """Return each foot's contact now, with hysteresis (module docstring).

    Args:
        foot_force: (4,) foot force counts, SDK leg order.
        in_contact: (4,) each foot's contact at the previous state.
        touchdown_counts: a foot out of contact touches down above this.
        liftoff_counts: a foot in contact lifts off below this.
    """
    return [force >= liftoff_counts if was else force > touchdown_counts
            for force, was in zip(foot_force, in_contact, strict=True)]


def pair_contacts(foot_contact: list[bool]) -> tuple[bool, bool]:
    """Return ``(front, rear)``: whether either foot of each pair is in contact."""
    return (any([foot_contact[i] for i in FRONT_LEGS_SDK]),
            any([foot_contact[i] for i in REAR_LEGS_SDK]))


def feet_at_rest(r_dot: list[float], max_foot_speed_m_s: float) -> bool:
    """Whether both pairs' feet move at most ``max_foot_speed_m_s`` relative to the trunk."""
    limit2 = max_foot_speed_m_s**2
    fx, fz, rx, rz = r_dot
    return fx * fx + fz * fz <= limit2 and rx * rx + rz * rz <= limit2


def rolling_compensated(
    r: list[float],
    r_dot: list[float],
    pitch: float,
    pitch_rate: float,
    joints: tuple[float, ...],
    joint_rates: tuple[float, ...],
    foot_radius_m: float,
) -> tuple[list[float], list[float]]:
    """Return ``r``, ``r_dot`` (4,) of the point that stays put while a foot rolls.

    A foot sphere of radius ``R`` rolling on the ground without slipping moves its centre by
    ``R dtheta`` along x, ``theta`` the calf's absolute angle (pitch + thigh + calf); the centre
    minus ``(R theta, 0)`` is fixed.

    Args:
        r: (4,) trunk origin to foot sphere centre ``[front x, front z, rear x, rear z]`` [m].
        r_dot: (4,) its rate [m/s].
        pitch: trunk pitch [rad].
        pitch_rate: its rate [rad/s].
        joints: (4,) planar joint angles [rad].
        joint_rates: their rates [rad/s].
        foot_radius_m: the foot sphere's radius.
    """
    radius = foot_radius_m
    ft, fc, rt, rc = joints
    dft, dfc, drt, drc = joint_rates
    return (
        [r[0] - radius * (pitch + ft + fc), r[1], r[2] - radius * (pitch + rt + rc), r[3]],
        [r_dot[0] - radius * (pitch_rate + dft + dfc), r_dot[1],
         r_dot[2] - radius * (pitch_rate + drt + drc), r_dot[3]],
    )


class FootKinematics:
    """Both pairs' ``r`` and ``r_dot`` (trunk origin to foot, world) in one CasADi evaluation.

    The planar model's ``foot_motion`` (its ``foot_positions`` and ``foot_velocities`` in one
    graph), evaluated in place on this caller's own
    :class:`~a1_robot.planar_model.PlanarData` (the model's numeric methods validate and copy
    per call, which the 1 kHz loop need not pay): one numpy assignment in, one list out.
    """

    _SET = np.r_[2:7, 9:14]
    """Where ``(pitch, joints (4), pitch rate, joint rates (4))`` go in ``[q (7), v (7)]``; the
    trunk stays at the origin, at rest."""

    def __init__(self, model: PlanarModel) -> None:
        self._motion = model.create_data().bind("foot_motion")
        self._inputs = self._motion.input_values  # [q (7), v (7)]
        self._outputs = self._motion.output_values  # [r (4), r_dot (4)]

    def __call__(
        self,
        pitch: float,
        joints: tuple[float, ...],
        pitch_rate: float,
        joint_rates: tuple[float, ...],
    ) -> list[float] | None:
        """Return ``[r (4), r_dot (4)]``, each ``[front x, front z, rear x, rear z]``.

        ``None`` if CasADi failed.
        """
        self._inputs[self._SET] = (pitch, *joints, pitch_rate, *joint_rates)
        if not self._motion.evaluate():
            return None
        return self._outputs.tolist()
