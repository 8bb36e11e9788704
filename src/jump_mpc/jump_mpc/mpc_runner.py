"""When the MPC solves, on what, and what its result becomes: mpc_node's core (no rclpy).

:class:`MpcRunner` takes the jump references as they travel on ``/jump/reference``
(:class:`a1_robot.jump_reference.JumpReference`, decoded) and the loop's
:class:`a1_robot.interfaces.TrackerState` samples as they travel on ``/jump/tracker_state``,
and returns the :class:`a1_robot.interfaces.MpcTorque` to publish on ``/jump/mpc_torque``. The
lockstep harness composes the same object with the same messages.

- **Schedule, on the robot clock** (the tracker state's ``stamp_s``): a solve is due at the
  first tracker state of each new reference serial, then at the first one at or after each
  ``start + k / rate_hz`` (1 kHz / 30 Hz is not an integer: due times are a grid on the
  reference's clock, not a tick count). A gap in the input solves once, not a burst to catch up.
  Nothing is solved for a tracker state that is not ``mpc_active`` (no reference, in flight, no
  trusted state).
- **References, by key**: each one is prepared (:class:`~jump_mpc.horizon_reference.
  HorizonTable`, ~10 ms) when it arrives, keyed by ``(jump_index, kind)``, before the touchdown
  that starts it; the tracker state names the reference it follows by the same key. A later
  one with the key and planned start of the reference being followed (the planner's copy
  re-planned from the measured touchdown) replaces it, and a solve is due at once on it: the
  correction solved on the first one is not left to act against the copy for a whole period.
- **Runs**: a new serial on a ``start`` reference begins a run (every run starts from standing):
  the MPC forgets the last run (:meth:`~jump_mpc.jumping_mpc.JumpingMpc.reset`: its warm
  start and its disturbance estimate, which knows the last run's payload, not this one's) and
  takes the last weighing of the standing robot (``/jump/payload_estimate``,
  :meth:`MpcRunner.add_payload_estimate`) if it is at most ``payload_weights.max_age_s`` old
  and within ``max_abs_kg``: the run's weights (none: the nominal ones, counted).
- **Result**: a solve that succeeds gives ``delta_tau`` tagged with the tracker state's stamp and
  serial; a failed solve, a missing reference or a time outside it gives nothing (the PD side
  then runs PD + feed-forward alone) and is counted in :class:`MpcCounters`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from a1_robot.interfaces import JUMP_REFERENCE_KINDS, MpcTorque, PayloadEstimate, TrackerState
from a1_robot.jump_reference import JumpReference, in_reference_frame
from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import HorizonError, HorizonTable
from jump_mpc.jumping_mpc import JumpingMpc, MpcInputError, MpcResult

REFERENCES_KEPT = 4
"""Prepared references kept (the active one, the next, and a margin)."""
DUE_TOLERANCE_S = 1e-9
RUN_START_KIND = JUMP_REFERENCE_KINDS[0]
"""The reference kind every run begins with (from standing)."""
MIN_NORMAL_FORCE_N = 1.0
"""A pair pushing less than this is not counted in the friction ratio (0 / 0)."""


@dataclass
class MpcCounters:
    """What the runner did since construction (``/diagnostics``; solve times in s)."""

    solves: int = 0
    failures: int = 0
    skipped: int = 0
    """Due, but no prepared reference for the one followed, or a time outside it."""
    references: int = 0
    rejected_references: int = 0
    """Jump references refused: undecodable (counted by the node) or unusable here."""
    solve_times_s: list[float] = field(default_factory=list)
    osqp_times_s: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    max_friction_ratio: float = 0.0
    """The largest ``|f_x| / f_z`` the MPC commanded to a pair in contact."""
    runs: int = 0
    payload_weight_runs: int = 0
    """Runs solved with the payload weights."""
    unweighed_runs: int = 0
    """Runs started with no weighing of at most ``max_age_s``, or one beyond ``max_abs_kg``
    (nominal weights)."""
    run_payload_kg: float | None = None
    """The weighing the last run started with (``None``: none)."""
    last_problem: str | None = None


class MpcRunner:
    """Schedules and runs one :class:`JumpingMpc` (module docstring). Not thread-safe.

    Args:
        mpc: the MPC (its rate is the schedule's).
        model: the planar model the jump references are prepared with.
    """

    def __init__(self, mpc: JumpingMpc, model: PlanarModel) -> None:
        self.mpc = mpc
        self.model = model
        self.period_s = mpc.step_s
        self.counters = MpcCounters()
        self.last_result: MpcResult | None = None
        self._tables: OrderedDict[tuple[int, str], HorizonTable] = OrderedDict()
        self._serial = -1
        self._followed: tuple[tuple[int, str], float] | None = None
        """The key and planned start of the reference the last solve was due for."""
        self._replanned = False
        """That reference was replaced since: a solve is due off the grid."""
        self._next_due_s = np.inf
        self._payload: PayloadEstimate | None = None

    def add_payload_estimate(self, estimate: PayloadEstimate) -> None:
        """Keep a weighing of the standing robot for the next run's start: the last received.

        One publisher sends them in order; one stamped ahead of the robot clock (a restarted
        simulator) then blocks no later one, and fails the start's age check itself.
        """
        self._payload = estimate

    def add_reference(self, reference: JumpReference) -> tuple[int, str]:
        """Prepare a jump reference (its :class:`HorizonTable`), kept by its key.

        Returns:
            Its key ``(jump_index, kind)``.

        Raises:
            HorizonError: a reference the MPC cannot use (its lever arms or inertia); counted,
                nothing kept.
        """
        try:
            table = HorizonTable(self.model, reference, self.mpc.step_s)
        except HorizonError:
            self.counters.rejected_references += 1
            raise
        key = reference.key
        if (key, reference.start_time_s) == self._followed:
            self._replanned = True  # re-planned while followed: solve on it at once
        self._tables[key] = table
        self._tables.move_to_end(key)
        while len(self._tables) > REFERENCES_KEPT:
            self._tables.popitem(last=False)
        self.counters.references += 1
        return key

    def due(self, tracker: TrackerState) -> bool:
        """Whether a solve is due at this tracker state (module docstring); no side effect."""
        if not (tracker.mpc_active and tracker.state_valid and tracker.serial >= 0):
            return False
        if tracker.serial != self._serial or self._replanned:
            return True
        return tracker.stamp_s >= self._next_due_s - DUE_TOLERANCE_S

    def step(self, tracker: TrackerState) -> MpcTorque | None:
        """Solve if due; return the correction to publish, or ``None`` (not due or no result)."""
        if not self.due(tracker):
            return None
        if tracker.serial != self._serial:
            self._serial = tracker.serial
            self._next_due_s = tracker.stamp_s
            if tracker.kind == RUN_START_KIND:
                self._start_run(tracker.stamp_s)
        self._followed = ((tracker.jump_index, tracker.kind), tracker.nominal_start_s)
        self._replanned = False
        while self._next_due_s <= tracker.stamp_s + DUE_TOLERANCE_S:
            self._next_due_s += self.period_s
        table = self._tables.get((tracker.jump_index, tracker.kind))
        if table is None:
            return self._skip(f"no reference {tracker.kind} from stone {tracker.jump_index}")
        q = in_reference_frame(tracker.q, tracker.support_z_m)
        try:
            result = self.mpc.solve(table, tracker.time_in_segment_s, q, tracker.v)
        except (HorizonError, MpcInputError) as error:
            return self._skip(f"MPC skipped: {error}")
        counters = self.counters
        counters.solves += 1
        counters.solve_times_s.append(result.solve_time_s)
        counters.osqp_times_s.append(result.osqp_time_s)
        counters.iterations.append(result.iterations)
        self.last_result = result
        if not result.ok:
            counters.failures += 1
            counters.last_problem = f"solve failed: {result.solver_status}"
            return None
        forces = result.forces_n.reshape(2, 2)
        loaded = result.contact & (forces[:, 1] > MIN_NORMAL_FORCE_N)
        if loaded.any():
            ratio = float(np.max(np.abs(forces[loaded, 0]) / forces[loaded, 1]))
            counters.max_friction_ratio = max(counters.max_friction_ratio, ratio)
        return MpcTorque(tracker.stamp_s, tracker.serial, result.delta_tau_nm.copy())

    def _start_run(self, now_s: float) -> None:
        """Reset the MPC for a run from standing, with the weights of its weighing."""
        estimate = self._payload
        limits = self.mpc.settings.payload_weights
        problem = None
        if estimate is None or not 0.0 <= now_s - estimate.stamp_s <= limits.max_age_s:
            problem = f"no weighing of the standing robot within {limits.max_age_s} s of its start"
        elif not abs(estimate.payload_kg) <= limits.max_abs_kg:  # also NaN
            problem = (f"the standing robot's weighing {estimate.payload_kg:+.2f} kg is beyond "
                       f"+-{limits.max_abs_kg} kg")
        payload_kg = None if problem else estimate.payload_kg
        self.mpc.reset(payload_kg)
        counters = self.counters
        counters.runs += 1
        counters.run_payload_kg = payload_kg
        counters.payload_weight_runs += self.mpc.payload_weights
        if problem:
            counters.unweighed_runs += 1
            counters.last_problem = f"{problem}: nominal weights"

    def _skip(self, why: str) -> None:
        self.counters.skipped += 1
        self.counters.last_problem = why
        return None
