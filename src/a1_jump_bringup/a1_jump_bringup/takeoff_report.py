"""How each jump really left the ground, against its reference: the take-off bias.

A jump's flight is decided when its last pair leaves the ground: the CoM's velocity and the
angular momentum about the CoM are then fixed until the next touchdown. :class:`TakeoffRecorder`
(a :meth:`~a1_jump_bringup.harness.LockstepHarness.run` recorder) reads MuJoCo's true pose,
velocities and contacts every tick. A take-off is the tick its rear pair leaves the ground with
no foot left on it, once the followed reference's front pair has left (an airborne bounce after
a touchdown is not one); a rear foot down again within :data:`LINGER_S` undoes it (a lingering
contact), and the first touchdown after that, of either pair, ends its flight. It is recorded
against the reference's take-off sample: the CoM's velocity and the angular momentum, both of
the planar model (:class:`~a1_robot.planar_model.PlanarModel`) at the true trunk pose and the
left/right mean joint angles, so a payload, roll and left/right differences are not in them.
The state is the truth, not the controller's: this measures the loop, not the estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from a1_jump_bringup.ground_truth_state import GroundTruthStateSource
from a1_robot.jump_reference import JumpReference
from a1_robot.lowlevel import LowState
from a1_robot.planar_model import PlanarModel
from joint_pd_bridge.control_loop import LoopOutput
from joint_pd_bridge.jump_controller import TorqueCorrection
from joint_pd_bridge.planar_state import PlanarState
from joint_pd_bridge.reference_tracker import ActiveReference

LINGER_S = 0.03
"""A rear foot down again within this long of the lift-off undoes it (a lingering contact);
later, it is a (rear-first) landing that ends the flight."""

if TYPE_CHECKING:  # for the annotation only
    from a1_jump_bringup.harness import LockstepHarness


@dataclass(frozen=True, eq=False)
class Takeoff:
    """One measured take-off and its reference's (SI units; velocities are the CoM's, x, z).

    Compared by identity (``eq=False``): its fields hold numpy arrays.

    Attributes:
        serial: the reference's serial in the run (0: the start).
        kind: its kind.
        jump_index: the stone it starts on.
        liftoff_delay_s: measured lift-off minus the reference's take-off time.
        com_velocity_m_s: (2,) measured.
        planned_com_velocity_m_s: (2,) at the reference's take-off.
        angular_momentum_n_m_s: about the CoM, measured (positive: nose going down).
        planned_angular_momentum_n_m_s: the reference's.
        flight_s: from the lift-off to the first front-foot touchdown (NaN: none seen).
        planned_flight_s: the reference's.
    """

    serial: int
    kind: str
    jump_index: int
    liftoff_delay_s: float
    com_velocity_m_s: np.ndarray
    planned_com_velocity_m_s: np.ndarray
    angular_momentum_n_m_s: float
    planned_angular_momentum_n_m_s: float
    flight_s: float
    planned_flight_s: float

    @property
    def launch_angle_error_rad(self) -> float:
        """Measured minus planned elevation of the CoM velocity (positive: steeper)."""
        measured, planned = self.com_velocity_m_s, self.planned_com_velocity_m_s
        return (math.atan2(measured[1], measured[0])
                - math.atan2(planned[1], planned[0]))


class TakeoffRecorder:
    """Records every jump's take-off (module docstring). Not thread-safe; one run per recorder.

    Args:
        model: the planar model (the CoM and its angular momentum).
    """

    def __init__(self, model: PlanarModel) -> None:
        self.model = model
        self.takeoffs: list[Takeoff] = []
        self._airborne_since_s: float | None = None
        self._rear_was_down = False
        self._truth: GroundTruthStateSource | None = None

    def __call__(self, harness: LockstepHarness, now_s: float, low_state: LowState | None,
                 output: LoopOutput, reference: JumpReference | None,
                 correction: TorqueCorrection | None) -> None:
        """The harness's recorder signature: reads the truth and the followed reference.

        Raises:
            ValueError: the recorder already followed another harness's run (its serials
                restart at 0: every take-off would look recorded).
        """
        if low_state is None:
            return
        if self._truth is None:
            self._truth = GroundTruthStateSource(harness.core)
        elif self._truth.core is not harness.core:
            raise ValueError("a TakeoffRecorder records one run: make a new one per run")
        self.observe(now_s, self._truth.read(low_state), harness.controller.tracker.active)

    def observe(self, now_s: float, state: PlanarState, active: ActiveReference | None) -> None:
        """Advance with the true state at ``now_s`` and the reference followed then."""
        contact = state.pair_contact_any
        rear_was_down, self._rear_was_down = self._rear_was_down, bool(contact[1])
        if self._airborne_since_s is not None:
            if not contact.any():
                return
            airborne_s = now_s - self._airborne_since_s
            self._airborne_since_s = None
            if not contact[0] and airborne_s <= LINGER_S:  # the rear feet only left briefly
                self.takeoffs.pop()
            else:  # the first touchdown, of either pair
                self.takeoffs[-1] = replace(self.takeoffs[-1], flight_s=airborne_s)
            return
        if (active is None or contact.any() or not rear_was_down
                or active.reference.takeoff_index is None
                or (self.takeoffs and self.takeoffs[-1].serial == active.serial)):
            return  # serials only grow: the last take-off is the only one this could repeat
        reference = active.reference
        if now_s - active.start_s < _rear_push_start_s(reference):
            return  # a bounce after the touchdown, not a take-off
        planned = reference.takeoff_index  # its first flight sample
        takeoff_s = float(reference.takeoff_time_s)
        model = self.model
        self._airborne_since_s = now_s
        self.takeoffs.append(Takeoff(
            serial=active.serial, kind=reference.kind, jump_index=reference.jump_index,
            liftoff_delay_s=now_s - active.start_s - takeoff_s,
            com_velocity_m_s=model.com_velocity(state.q, state.v),
            planned_com_velocity_m_s=model.com_velocity(reference.q[planned],
                                                        reference.dq[planned]),
            angular_momentum_n_m_s=model.centroidal_angular_momentum(state.q, state.v),
            planned_angular_momentum_n_m_s=model.centroidal_angular_momentum(
                reference.q[planned], reference.dq[planned]),
            flight_s=math.nan,
            planned_flight_s=reference.duration_s - takeoff_s,
        ))


def _rear_push_start_s(reference: JumpReference) -> float:
    """Return when the reference's front pair last leaves the ground before its take-off."""
    front_down = np.flatnonzero(reference.contact[: reference.takeoff_index, 0])
    return 0.0 if len(front_down) == 0 else float(reference.t[front_down[-1] + 1])


def format_takeoffs(takeoffs: list[Takeoff]) -> str:
    """Return the take-offs as a table, one line per jump (measured / planned)."""
    lines = ["take-offs (planar model at MuJoCo's true state; measured / planned, "
             "dlaunch = measured - planned):",
             "serial kind      lift-off_ms  com_vx_m_s   com_vz_m_s  dlaunch_deg L_N_m_s"
             "        flight_ms"]
    for item in takeoffs:
        measured, planned = item.com_velocity_m_s, item.planned_com_velocity_m_s
        flight = "-" if math.isnan(item.flight_s) else f"{1e3 * item.flight_s:.0f}"
        lines.append(
            f"{item.serial:6d} {item.kind:9s} {1e3 * item.liftoff_delay_s:+11.0f}  "
            f"{measured[0]:.2f}/{planned[0]:.2f}  {measured[1]:+.2f}/{planned[1]:+.2f}  "
            f"{math.degrees(item.launch_angle_error_rad):+10.1f}  "
            f"{item.angular_momentum_n_m_s:.3f}/{item.planned_angular_momentum_n_m_s:.3f}  "
            f"{flight:>4s}/{1e3 * item.planned_flight_s:.0f}")
    return "\n".join(lines)
