"""When the MPC solves, on what, and what its result becomes: mpc_node's core (no rclpy).

:class:`MpcRunner` takes the references as they travel on ``/jump/reference`` (header and
samples, :func:`a1_robot.interfaces.decode_jump_reference`) and the loop's
:class:`a1_robot.interfaces.TrackerState` samples as they travel on ``/jump/tracker_state``,
and returns the :class:`a1_robot.interfaces.MpcTorque` to publish on ``/jump/mpc_torque``. The
lockstep harness composes the same object with the same messages.

- **Schedule, on the robot clock** (the tracker state's ``stamp_s``): a solve is due at the
  first tracker state of each new segment serial, then at the first one at or after each
  ``start + k / rate_hz`` (1 kHz / 30 Hz is not an integer: due times are a grid on the
  segment's clock, not a tick count). A gap in the input solves once, not a burst to catch up.
  Nothing is solved for a tracker state that is not ``mpc_active`` (no segment, in flight, no
  trusted state).
- **References, by segment**: each one is prepared (:class:`~jump_mpc.horizon_reference.
  JumpReference`, ~10 ms) when it arrives, keyed by ``(jump_index, kind)``, before the touchdown
  that starts it; the tracker state names the segment it follows by the same key.
- **Runs**: a new serial on a ``start`` segment begins a run (every run starts from standing):
  the MPC forgets the last run (:meth:`~jump_mpc.jumping_mpc.JumpingMpc.reset`: its warm
  start and its disturbance estimate, which knows the last run's payload, not this one's).
- **Result**: a solve that succeeds gives ``delta_tau`` tagged with the tracker state's stamp and
  serial; a failed solve, a missing reference or a time outside it gives nothing (the PD side
  then runs PD + feed-forward alone) and is counted in :class:`MpcCounters`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from a1_robot.interfaces import (
    JUMP_REFERENCE_CHANNELS,
    JUMP_REFERENCE_KINDS,
    ArrayLayoutError,
    MpcTorque,
    TrackerState,
    jump_reference_key,
)
from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import JumpReference, JumpReferenceError
from jump_mpc.jumping_mpc import JumpingMpc, MpcInputError, MpcResult

REFERENCES_KEPT = 4
"""Prepared references kept (the active one, the next, and a margin)."""
DUE_TOLERANCE_S = 1e-9
RUN_START_KIND = JUMP_REFERENCE_KINDS[0]
"""The segment kind every run begins with (from standing)."""
MIN_NORMAL_FORCE_N = 1.0
"""A pair pushing less than this is not counted in the friction ratio (0 / 0)."""


class ReferenceSamplesError(ValueError):
    """A reference whose header or samples the MPC cannot use; names the problem."""


@dataclass
class MpcCounters:
    """What the runner did since construction (``/diagnostics``; solve times in s)."""

    solves: int = 0
    failures: int = 0
    skipped: int = 0
    """Due, but no reference for the segment or a time outside it."""
    references: int = 0
    rejected_references: int = 0
    solve_times_s: list[float] = field(default_factory=list)
    osqp_times_s: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    max_friction_ratio: float = 0.0
    """The largest ``|f_x| / f_z`` the MPC commanded to a pair in contact."""
    last_problem: str | None = None


def _columns(samples: np.ndarray, first: str, count: int) -> np.ndarray:
    start = JUMP_REFERENCE_CHANNELS.index(first)
    return samples[:, start:start + count]


def reference_key(header: dict[str, float]) -> tuple[int, str]:
    """Return ``(jump_index, kind)`` of a ``/jump/reference`` header.

    Raises:
        ReferenceSamplesError: a header that names no segment
            (:func:`a1_robot.interfaces.jump_reference_key`).
    """
    try:
        return jump_reference_key(header)
    except ArrayLayoutError as error:
        raise ReferenceSamplesError(str(error)) from None


class MpcRunner:
    """Schedules and runs one :class:`JumpingMpc` (module docstring). Not thread-safe.

    Args:
        mpc: the MPC (its rate is the schedule's).
        model: the planar model the references are prepared with.
    """

    def __init__(self, mpc: JumpingMpc, model: PlanarModel) -> None:
        self.mpc = mpc
        self.model = model
        self.period_s = mpc.step_s
        self.counters = MpcCounters()
        self.last_result: MpcResult | None = None
        self._references: OrderedDict[tuple[int, str], JumpReference] = OrderedDict()
        self._serial = -1
        self._next_due_s = np.inf

    def add_reference(self, header: dict[str, float], samples: np.ndarray) -> tuple[int, str]:
        """Prepare a reference from its ``/jump/reference`` header and (N, 25) samples.

        Returns:
            Its key ``(jump_index, kind)``.

        Raises:
            ReferenceSamplesError: a bad header, or samples the MPC cannot use (shapes, NaN);
                counted, nothing kept.
        """
        try:
            key = reference_key(header)
            samples = np.asarray(samples, dtype=np.float64)
            columns = samples.shape[1] if samples.ndim == 2 else -1
            if columns != JUMP_REFERENCE_CHANNELS.size:
                raise ReferenceSamplesError(
                    f"samples must be (N, {JUMP_REFERENCE_CHANNELS.size}), got {samples.shape}")
            if not np.isfinite(samples).all():
                raise ReferenceSamplesError("samples are not all finite")
            reference = JumpReference(
                self.model, samples[:, 0], _columns(samples, "x_m", 7),
                _columns(samples, "vx_m_s", 7), _columns(samples, "f_front_x_n", 4),
                _columns(samples, "contact_front", 2) > 0.5,
                tau_nm=_columns(samples, "tau_front_thigh_nm", 4))
        except (ReferenceSamplesError, JumpReferenceError) as error:
            self.counters.rejected_references += 1
            raise ReferenceSamplesError(str(error)) from None
        self._references[key] = reference
        self._references.move_to_end(key)
        while len(self._references) > REFERENCES_KEPT:
            self._references.popitem(last=False)
        self.counters.references += 1
        return key

    def due(self, tracker: TrackerState) -> bool:
        """Whether a solve is due at this tracker state (module docstring); no side effect."""
        if not (tracker.mpc_active and tracker.state_valid and tracker.serial >= 0):
            return False
        if tracker.serial != self._serial:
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
                self.mpc.reset()
        while self._next_due_s <= tracker.stamp_s + DUE_TOLERANCE_S:
            self._next_due_s += self.period_s
        reference = self._references.get((tracker.jump_index, tracker.kind))
        if reference is None:
            return self._skip(f"no reference for segment {tracker.kind} from stone "
                              f"{tracker.jump_index}")
        q = tracker.q.copy()
        q[1] -= tracker.support_z_m  # the reference's frame: z over the support it started on
        try:
            result = self.mpc.solve(reference, tracker.time_in_segment_s, q, tracker.v)
        except (JumpReferenceError, MpcInputError) as error:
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

    def _skip(self, why: str) -> None:
        self.counters.skipped += 1
        self.counters.last_problem = why
        return None
