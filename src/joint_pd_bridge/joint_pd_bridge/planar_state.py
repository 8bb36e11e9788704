"""The controller's view of the robot: planar state and foot contacts (the estimator's output).

:class:`PlanarState` is the one seam between "where the robot is" and the jumping controller
and MPC: the lockstep harness fills it from MuJoCo ground truth
(:mod:`a1_jump_bringup.ground_truth_state`); the PD node's state estimator fills it from the
LowState (:mod:`joint_pd_bridge.estimated_state`). Coordinates are
:mod:`a1_robot.planar_model`'s, in the **world** (course) frame:
``q = [x, z, pitch (+ nose down), front thigh, front calf, rear thigh, rear calf]``, ``v`` its
rates; a pair's joint angle is the mean of its left and right motors.

The planar model cannot see the robot leave its plane, but the 3D robot does (the A1's trunk CoM
is 4 mm left of its centre line, so the left feet carry more load and the robot yaws): an
optional :class:`LateralState` (course-frame ``y``, yaw and yaw rate) lets the controller's
lateral stabilizer steer it back (:mod:`joint_pd_bridge.control_laws`). A source that cannot
measure it leaves it ``None`` and the stabilizer does nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from a1_robot.finite import all_finite
from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS
from a1_robot.lowlevel import LowState

PLANAR_DOF = 7
_FLOAT64 = np.dtype(np.float64)
FRONT_LEGS_SDK: tuple[int, ...] = tuple(i for i, leg in enumerate(LEGS_SDK) if leg[0] == "F")
REAR_LEGS_SDK: tuple[int, ...] = tuple(i for i, leg in enumerate(LEGS_SDK) if leg[0] == "R")
PAIR_CONTACT_PATTERNS: tuple[tuple[bool, bool], ...] = (
    (False, False), (True, False), (False, True), (True, True))
"""Every ``(front, rear)`` pattern of pairs in contact (the estimator's and the controller's)."""


PAIR_MOTORS_SDK: tuple[tuple[int, ...], ...] = tuple(
    tuple(3 * leg + joint for leg in pair)
    for pair in (FRONT_LEGS_SDK, REAR_LEGS_SDK) for joint in (1, 2)
)
"""The two SDK motors (one per leg) of each planar joint: front thigh, front calf, rear thigh,
rear calf."""


class StateError(ValueError):
    """A state that cannot drive the robot (wrong shape, not finite); names the field."""


@dataclass(frozen=True)
class LateralState:
    """What the planar state leaves out, for the out-of-plane laws (world frame, SI units).

    Attributes:
        y_m: trunk origin's lateral offset from the course's centre line (y = 0).
        yaw_rad: heading (rotation about world +z, 0 = along the course, + to the left).
        yaw_rate_rad_s: its rate.
        vy_m_s: lateral velocity (0 from a source that cannot measure it: no damping then).
        roll_rad: roll (Z-Y-X, + right side down).
        roll_rate_rad_s: the world-x component of the trunk's angular velocity.
    """

    y_m: float
    yaw_rad: float
    yaw_rate_rad_s: float
    vy_m_s: float
    roll_rad: float
    roll_rate_rad_s: float

    def __post_init__(self) -> None:
        values = [self.y_m, self.yaw_rad, self.yaw_rate_rad_s, self.vy_m_s, self.roll_rad,
                  self.roll_rate_rad_s]
        if not all_finite(values):
            raise StateError(f"lateral state is not finite: {values}")


@dataclass(frozen=True)
class PlanarState:
    """The measured planar state (world frame, SI units).

    Attributes:
        q: (7,) planar coordinates.
        v: (7,) their rates.
        foot_contact: (4,) bool, each foot on the ground, SDK legs FR, FL, RR, RL.
        lateral: the out-of-plane state, or ``None`` if the source does not measure it.
    """

    q: np.ndarray
    v: np.ndarray
    foot_contact: np.ndarray
    lateral: LateralState | None = None

    def __post_init__(self) -> None:
        q, v = self.q, self.v
        if not (type(q) is np.ndarray and type(v) is np.ndarray and q.dtype == _FLOAT64
                and v.dtype == _FLOAT64):  # float64 arrays (a source's) stay as they are
            q, v = np.asarray(q, dtype=np.float64), np.asarray(v, dtype=np.float64)
            object.__setattr__(self, "q", q)
            object.__setattr__(self, "v", v)
        if q.shape != (PLANAR_DOF,) or v.shape != (PLANAR_DOF,) or not all_finite(
                q.tolist() + v.tolist()):
            for name, value in (("q", q), ("v", v)):
                if value.shape != (PLANAR_DOF,):
                    raise StateError(
                        f"state {name} must have shape ({PLANAR_DOF},), got {value.shape}")
                if not all_finite(value):
                    raise StateError(f"state {name} is not finite: {value.tolist()}")
        contact = np.asarray(self.foot_contact)
        if contact.shape != (len(LEGS_SDK),) or contact.dtype != bool:
            raise StateError(f"foot_contact must be (4,) bool, got {contact.shape} {contact.dtype}")

    @property
    def pair_contact_any(self) -> np.ndarray:
        """(2,) bool [front, rear]: at least one foot of the pair touches."""
        c = self.foot_contact.tolist()
        return np.array([any([c[i] for i in FRONT_LEGS_SDK]), any([c[i] for i in REAR_LEGS_SDK])])

    @property
    def pair_contact_all(self) -> np.ndarray:
        """(2,) bool [front, rear]: both feet of the pair touch."""
        c = self.foot_contact.tolist()
        return np.array([all([c[i] for i in FRONT_LEGS_SDK]), all([c[i] for i in REAR_LEGS_SDK])])


class PlanarStateSource(Protocol):
    """Anything that turns the latest LowState into a :class:`PlanarState`.

    The harness's ground truth, or the PD node's state estimator.
    """

    def read(self, low_state: LowState) -> PlanarState:
        """Return the state now; raises :class:`StateError` if there is none to trust."""
        ...


def planar_joints_from_sdk(values_sdk: np.ndarray) -> np.ndarray:
    """Return (4,) [front thigh, front calf, rear thigh, rear calf], left/right means.

    Args:
        values_sdk: (12,) or more (motor slots) joint values in SDK order; only 0..11 are read.
    """
    values = np.asarray(values_sdk, dtype=np.float64)
    if values.ndim != 1 or len(values) < NUM_MOTORS:  # the general case, and its errors
        values = values[:NUM_MOTORS].reshape(len(LEGS_SDK), 3).ravel()
    motors = values.tolist()
    # plain floats: the same sums and halvings as numpy's mean over the two legs
    return np.array([(motors[a] + motors[b]) / 2 for a, b in PAIR_MOTORS_SDK])
