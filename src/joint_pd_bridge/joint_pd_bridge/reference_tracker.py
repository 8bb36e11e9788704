"""Which jump reference the controller follows, on which clock, in which frame.

A run is a chain of jump references (``start``, ``periodic`` ..., ``stop``; :mod:`jump_planner.
jump_sequencer`), each as it arrives on ``/jump/reference`` (:class:`~a1_robot.jump_reference.
JumpReference`). The tracker:

- **Clock**: a reference's time runs from its *measured* start, not its nominal
  ``start_time_s``. The first reference starts at the first tick at or after its nominal start;
  every later one starts at the **measured front touchdown** that ends the previous jump, so an
  early or late landing never accumulates into the next jump's timing. Past a reference's last
  sample its last sample is held (a late landing waits in the pre-landing configuration).
- **Touchdown**: armed once the reference is past its take-off (its last contact) and the front
  feet have been measured off the ground for ``min_airborne_s``; then the first measured front
  contact is the touchdown.
- **Frame**: the references' ``z`` is planned as if every stone had the start stone's height
  (heights are unknown to the controllers). The tracker keeps ``support_z_m``, the measured
  height of the surface the current reference starts on (estimated by the caller from the feet:
  the rear feet at the first reference, the front feet at each touchdown), and the
  controller and MPC use ``z - support_z_m``: the reference's frame. ``x`` stays the course's
  (the stones' x are known).
- **Landed legs**: a leg the reference has in contact counts as a contact leg only once it has
  been measured on the ground since the reference started (a late rear touchdown keeps its swing
  law until it lands: the paper's "actual contact states").
- **Re-anchored references**: the planner re-plans a jump from where its front feet really
  landed (:mod:`jump_planner.release_policy`) and sends it again under the same key
  ``(jump_index, kind)`` and planned start. One for the reference being followed replaces it
  (same serial, measured start and support height) if it arrives within ``reanchor_window_s``
  of that start; later it is refused and the first one goes on. One for a queued reference
  replaces it in the queue. A copy of a jump is never a second jump: a reference whose key was
  already followed in this run (and is no longer) is refused.
- **End**: a reference without a flight (``stop``) that has run out, or a touchdown with no next
  reference, ends the run: the robot is to stand (stance PD).
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from a1_robot.jump_reference import SAMPLE_TOLERANCE_S, JumpReference


class ReferenceTrackerError(ValueError):
    """An input the tracker refuses (a clock going backwards, a malformed contact); names it."""


class TrackerPhase(enum.Enum):
    """What the controller does."""

    WAITING = "waiting"
    """No jump reference has started: stand."""
    JUMPING = "jumping"
    """Following a jump reference."""
    STANDING = "standing"
    """The run ended: stand."""


@dataclass(frozen=True)
class ActiveReference:
    """The jump reference being followed and how.

    Attributes:
        reference: the jump reference.
        serial: 0 for the run's first reference, +1 for each next (an MPC correction carries
            the serial it was solved for).
        start_s: measured start, controller clock.
        support_z_m: measured height of the surface it starts on (the reference's z = 0).
    """

    reference: JumpReference
    serial: int
    start_s: float
    support_z_m: float


@dataclass(frozen=True)
class TrackerEvent:
    """A change: a reference started (``started`` set) or the run ended (``ended`` set)."""

    time_s: float
    message: str
    started: ActiveReference | None = None
    ended: bool = False


class ReferenceTracker:
    """Follows the run's jump references (module docstring). Not thread-safe.

    Args:
        min_airborne_s: the front feet's measured flight needed to arm the touchdown.
        reanchor_window_s: how long after its measured start the followed reference can still
            be replaced by its re-anchored copy (module docstring).
    """

    def __init__(self, min_airborne_s: float, reanchor_window_s: float) -> None:
        for name, value in (("min_airborne_s", min_airborne_s),
                            ("reanchor_window_s", reanchor_window_s)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        self.min_airborne_s = float(min_airborne_s)
        self.reanchor_window_s = float(reanchor_window_s)
        self.phase = TrackerPhase.WAITING
        self.active: ActiveReference | None = None
        self._pending: deque[JumpReference] = deque()
        self._followed: set[tuple[int, str]] = set()
        """The keys of the references started in this run."""
        self._serial = -1
        self._front_airborne_since_s: float | None = None
        self._landed = np.zeros(2, dtype=bool)
        self._last_now_s = -np.inf
        self.end_reason: str | None = None

    @property
    def pending(self) -> int:
        """Jump references received and not started."""
        return len(self._pending)

    @property
    def landed(self) -> tuple[bool, bool]:
        """``(front, rear)``: measured on the ground since the active reference started."""
        front, rear = self._landed.tolist()
        return front, rear

    def add(self, reference: JumpReference) -> str | None:
        """Queue the next jump reference (they start in the order they arrive).

        Returns:
            ``None`` if queued; what it replaced if it is a re-anchored copy (module docstring).

        Raises:
            ReferenceTrackerError: not a jump reference, a copy of the followed reference that
                came too late (the followed one goes on; measured from the last tick's time), or
                one whose key was already followed in this run; nothing changed.
        """
        if not isinstance(reference, JumpReference):
            raise ReferenceTrackerError(f"expected a JumpReference, got "
                                        f"{type(reference).__name__}")
        for index, queued in enumerate(self._pending):
            if _same_jump(queued, reference):
                self._pending[index] = reference
                return (f"queued {_named(reference)} replaced: D {queued.distance_m:.3f} -> "
                        f"{reference.distance_m:.3f} m")
        active = self.active
        if (self.phase is TrackerPhase.JUMPING and active is not None
                and _same_jump(active.reference, reference)):
            age_s = self._last_now_s - active.start_s
            if age_s > self.reanchor_window_s + SAMPLE_TOLERANCE_S:
                raise ReferenceTrackerError(
                    f"re-anchored {_named(reference)} came {1e3 * age_s:.0f} ms after its start "
                    f"(window {1e3 * self.reanchor_window_s:.0f} ms): the first one goes on")
            previous = active.reference
            self.active = ActiveReference(reference, active.serial, active.start_s,
                                          active.support_z_m)
            return (f"followed {_named(reference)} re-anchored {1e3 * age_s:.0f} ms after its "
                    f"start: D {previous.distance_m:.3f} -> {reference.distance_m:.3f} m")
        if reference.key in self._followed:
            raise ReferenceTrackerError(f"{_named(reference)} was already followed in this run")
        self._pending.append(reference)
        return None

    def update(
        self, now_s: float, pair_contact: np.ndarray, support_z_m: float
    ) -> list[TrackerEvent]:
        """Advance to ``now_s`` with the measured contacts; returns what changed.

        Args:
            now_s: controller clock.
            pair_contact: (2,) bool [front, rear], at least one foot of the pair down.
            support_z_m: the caller's estimate of the height of the surface under the feet
                now (used if a reference starts at this tick).

        Raises:
            ReferenceTrackerError: a clock that is not finite or goes backwards (a reference
                would jump to another sample), contacts not of shape (2,), or a non-finite
                support height; the tracker is left as it was.
        """
        if not math.isfinite(now_s) or now_s < self._last_now_s:
            raise ReferenceTrackerError(
                f"the clock must be finite and never go backwards: {now_s} after "
                f"{self._last_now_s}"
            )
        contact = np.asarray(pair_contact)
        if contact.shape != (2,):
            raise ReferenceTrackerError(f"pair_contact must have shape (2,), got {contact.shape}")
        contact = contact.astype(bool)
        if not math.isfinite(support_z_m):
            raise ReferenceTrackerError(f"support_z_m must be finite, got {support_z_m}")
        self._last_now_s = float(now_s)
        events: list[TrackerEvent] = []
        if self.phase is TrackerPhase.WAITING:
            if self._pending and now_s >= self._pending[0].start_time_s - SAMPLE_TOLERANCE_S:
                events.append(self._start(now_s, contact, support_z_m, "run starts"))
            return events
        if self.phase is TrackerPhase.STANDING or self.active is None:
            return events
        self._landed |= contact
        reference = self.active.reference
        t = now_s - self.active.start_s
        if reference.takeoff_time_s is None:
            if t >= reference.duration_s:
                events.append(self._end(now_s, f"{reference.kind} reference done"))
            return events
        if t < reference.takeoff_time_s:
            return events
        if not contact[0]:
            if self._front_airborne_since_s is None:
                self._front_airborne_since_s = now_s
            return events
        armed = (self._front_airborne_since_s is not None
                 and now_s - self._front_airborne_since_s >= self.min_airborne_s - 1e-12)
        self._front_airborne_since_s = None
        if not armed:
            return events
        if not self._pending:
            events.append(self._end(now_s, "touchdown with no next reference"))
            return events
        late = t - reference.duration_s
        events.append(self._start(now_s, contact, support_z_m,
                                  f"touchdown {1e3 * late:+.0f} ms from the reference's"))
        return events

    def _start(
        self, now_s: float, contact: np.ndarray, support_z_m: float, why: str
    ) -> TrackerEvent:
        reference = self._pending.popleft()
        self._followed.add(reference.key)
        self._serial += 1
        self.active = ActiveReference(reference, self._serial, now_s, float(support_z_m))
        self.phase = TrackerPhase.JUMPING
        self._landed = contact.copy()
        self._front_airborne_since_s = None
        return TrackerEvent(
            now_s, f"{why}: {reference.kind} D={reference.distance_m:.3f} m from stone "
            f"{reference.jump_index} (support z {support_z_m:+.3f} m)", started=self.active,
        )

    def _end(self, now_s: float, why: str) -> TrackerEvent:
        self.phase = TrackerPhase.STANDING
        self.end_reason = why
        return TrackerEvent(now_s, f"run ends: {why}", ended=True)


def _same_jump(a: JumpReference, b: JumpReference) -> bool:
    """Whether ``b`` is a copy of ``a``'s jump: the same key and planned start."""
    return a.key == b.key and abs(a.start_time_s - b.start_time_s) <= SAMPLE_TOLERANCE_S


def _named(reference: JumpReference) -> str:
    return f"{reference.kind} reference from stone {reference.jump_index}"
