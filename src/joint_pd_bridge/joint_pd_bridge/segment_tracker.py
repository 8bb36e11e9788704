"""Which reference segment the controller follows, on which clock, in which frame.

A run is a chain of segments (``start``, ``periodic`` ..., ``stop``; :mod:`jump_planner.
jump_sequencer`), each as it arrives on ``/jump/reference`` (:class:`JumpSegment`). The tracker:

- **Clock**: a segment's time runs from its *measured* start, not its nominal ``start_time_s``.
  The first segment starts at the first tick at or after its nominal start; every later one
  starts at the **measured front touchdown** that ends the previous jump, so an early or late
  landing never accumulates into the next jump's timing. Past a segment's last sample its last
  sample is held (a late landing waits in the pre-landing configuration).
- **Touchdown**: armed once the reference is past its take-off (its last contact) and the front
  feet have been measured off the ground for ``min_airborne_s``; then the first measured front
  contact is the touchdown.
- **Frame**: the references' ``z`` is planned as if every stone had the start stone's height
  (heights are unknown to the controllers). The tracker keeps ``support_z_m``, the measured
  height of the surface the current segment starts on (estimated by the caller from the feet:
  the mean stance foot at the first segment, the front feet at each touchdown), and the
  controller and MPC use ``z - support_z_m``: the reference's frame. ``x`` stays the course's
  (the stones' x are known).
- **Landed legs**: a leg the reference has in contact counts as a contact leg only once it has
  been measured on the ground since the segment started (a late rear touchdown keeps its swing
  law until it lands: the paper's "actual contact states").
- **End**: a segment without a flight (``stop``) that has run out, or a touchdown with no next
  segment, ends the run: the robot is to stand (stance PD).
"""

from __future__ import annotations

import enum
import functools
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from a1_robot.interfaces import JUMP_REFERENCE_CHANNELS, JUMP_REFERENCE_KINDS

SAMPLE_TOLERANCE_S = 1e-9


def _time_to_touchdown_s(t: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """Return (N, 2): each pair's time until its next reference contact (see JumpSegment)."""
    out = np.empty(contact.shape)
    duration = float(t[-1])
    for pair in range(contact.shape[1]):
        down = contact[:, pair]
        first = np.flatnonzero(down)
        landing_lag = float(t[first[0]]) if len(first) else 0.0
        # the next contact sample's time at or after each sample (a reverse running minimum);
        # none left: the next segment's landing, alike to this one's
        next_down = np.minimum.accumulate(np.where(down, t, np.inf)[::-1])[::-1]
        next_down[np.isinf(next_down)] = duration + landing_lag
        out[:, pair] = next_down - t
    out.setflags(write=False)
    return out


class SegmentError(ValueError):
    """A malformed reference segment; names the field."""


def _channels(samples: np.ndarray, first: str, count: int) -> np.ndarray:
    start = JUMP_REFERENCE_CHANNELS.channels.index(first)
    return samples[:, start : start + count].copy()


@dataclass(frozen=True, eq=False)
class JumpSegment:
    """One reference segment as the PD side receives it (world x, planned z; SI units).

    Attributes:
        jump_index: the stone it starts on.
        kind: ``start``, ``periodic`` or ``stop``.
        distance_m: the jump's D.
        nominal_start_s: the planner's start time (only the first segment's is used).
        t: (N,) sample times from 0, uniform step.
        q: (N, 7), dq: (N, 7) planar coordinates and rates.
        tau: (N, 4) per-motor torques; f: (N, 4) pair forces; contact: (N, 2) bool.
        time_to_touchdown_s: (N, 2) derived on first use: per sample and pair, how long until
            the reference puts the pair down (0 where it is down); past the segment's last
            contact, the time to its end plus the pair's landing lag in this segment (the rear
            lands after the front), the next segment's landing being alike.
    """

    jump_index: int
    kind: str
    distance_m: float
    nominal_start_s: float
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    contact: np.ndarray
    sample_step_s: float = field(init=False)
    takeoff_time_s: float | None = field(init=False)

    def __post_init__(self) -> None:
        n = len(self.t)
        if n < 2:
            raise SegmentError(f"a segment needs >= 2 samples, got {n}")
        for name, width in (("q", 7), ("dq", 7), ("tau", 4), ("f", 4)):
            value = getattr(self, name)
            if value.shape != (n, width) or not np.all(np.isfinite(value)):
                raise SegmentError(f"segment {name} must be finite ({n}, {width}), got "
                                   f"{value.shape}")
        if self.contact.shape != (n, 2) or self.contact.dtype != bool:
            raise SegmentError(f"segment contact must be ({n}, 2) bool")
        if self.kind not in JUMP_REFERENCE_KINDS:
            raise SegmentError(f"segment kind {self.kind!r} not in {JUMP_REFERENCE_KINDS}")
        steps = np.diff(self.t)
        step = float(steps[0])
        if abs(float(self.t[0])) > SAMPLE_TOLERANCE_S or step <= 0 or np.max(
            np.abs(steps - step)
        ) > SAMPLE_TOLERANCE_S:
            raise SegmentError("segment t must start at 0 and increase uniformly")
        object.__setattr__(self, "sample_step_s", step)
        any_contact = self.contact.any(axis=1)
        contact_samples = np.flatnonzero(any_contact)
        takeoff = None
        if len(contact_samples) and contact_samples[-1] < n - 1:
            takeoff = float(self.t[contact_samples[-1] + 1])
        object.__setattr__(self, "takeoff_time_s", takeoff)

    @classmethod
    def from_samples(cls, header: dict[str, float], samples: np.ndarray) -> JumpSegment:
        """Build from a ``/jump/reference`` header and (N, 25) samples (``a1_robot.interfaces``).

        Raises:
            SegmentError: a bad kind index or malformed samples.
        """
        samples = np.asarray(samples, dtype=np.float64)
        if samples.ndim != 2 or samples.shape[1] != JUMP_REFERENCE_CHANNELS.size:
            raise SegmentError(f"samples must be (N, {JUMP_REFERENCE_CHANNELS.size}), got "
                               f"{samples.shape}")
        kind_index = int(header["kind"])
        if not 0 <= kind_index < len(JUMP_REFERENCE_KINDS) or kind_index != header["kind"]:
            raise SegmentError(f"header kind {header['kind']} is not a kind index")
        return cls(
            jump_index=int(header["jump_index"]),
            kind=JUMP_REFERENCE_KINDS[kind_index],
            distance_m=float(header["distance_m"]),
            nominal_start_s=float(header["start_time_s"]),
            t=samples[:, 0].copy(),
            q=_channels(samples, "x_m", 7),
            dq=_channels(samples, "vx_m_s", 7),
            tau=_channels(samples, "tau_front_thigh_nm", 4),
            f=_channels(samples, "f_front_x_n", 4),
            contact=_channels(samples, "contact_front", 2) > 0.5,
        )

    @functools.cached_property
    def time_to_touchdown_s(self) -> np.ndarray:
        """(N, 2) read-only, per sample and pair (see the class docstring).

        Computed on first use: only a controller whose swing targets need it pays for it.
        """
        return _time_to_touchdown_s(self.t, self.contact)

    @property
    def duration_s(self) -> float:
        """Time of the last sample."""
        return float(self.t[-1])

    def sample_index(self, time_s: float) -> int:
        """Return the sample at ``time_s`` (nearest, clamped to the segment)."""
        index = round(time_s / self.sample_step_s)
        return min(max(index, 0), len(self.t) - 1)


class TrackerPhase(enum.Enum):
    """What the controller does."""

    WAITING = "waiting"
    """No segment has started: stand."""
    JUMPING = "jumping"
    """Following a segment."""
    STANDING = "standing"
    """The run ended: stand."""


@dataclass(frozen=True)
class ActiveSegment:
    """The segment being followed and how.

    Attributes:
        segment: the reference.
        serial: 0 for the run's first segment, +1 for each next (an MPC correction carries
            the serial it was solved for).
        start_s: measured start, controller clock.
        support_z_m: measured height of the surface it starts on (the reference's z = 0).
    """

    segment: JumpSegment
    serial: int
    start_s: float
    support_z_m: float


@dataclass(frozen=True)
class TrackerEvent:
    """A change: a segment started (``started`` set) or the run ended (``ended`` set)."""

    time_s: float
    message: str
    started: ActiveSegment | None = None
    ended: bool = False


class SegmentTracker:
    """Follows the run's segments (module docstring). Not thread-safe.

    Args:
        min_airborne_s: the front feet's measured flight needed to arm the touchdown.
    """

    def __init__(self, min_airborne_s: float) -> None:
        if not (np.isfinite(min_airborne_s) and min_airborne_s >= 0.0):
            raise ValueError(f"min_airborne_s must be finite and >= 0, got {min_airborne_s}")
        self.min_airborne_s = float(min_airborne_s)
        self.phase = TrackerPhase.WAITING
        self.active: ActiveSegment | None = None
        self._pending: deque[JumpSegment] = deque()
        self._serial = -1
        self._front_airborne_since_s: float | None = None
        self._landed = np.zeros(2, dtype=bool)
        self._last_now_s = -np.inf
        self.end_reason: str | None = None

    @property
    def pending(self) -> int:
        """Segments received and not started."""
        return len(self._pending)

    @property
    def landed(self) -> np.ndarray:
        """(2,) bool [front, rear]: measured on the ground since the active segment started."""
        return self._landed.copy()

    def add(self, segment: JumpSegment) -> None:
        """Queue the next segment (they start in the order they arrive)."""
        if not isinstance(segment, JumpSegment):
            raise SegmentError(f"expected a JumpSegment, got {type(segment).__name__}")
        self._pending.append(segment)

    def time_in_segment(self, now_s: float) -> float:
        """Return ``now_s`` on the active segment's clock (0 at its measured start)."""
        if self.active is None:
            raise SegmentError("no active segment")
        return now_s - self.active.start_s

    def update(
        self, now_s: float, pair_contact: np.ndarray, support_z_m: float
    ) -> list[TrackerEvent]:
        """Advance to ``now_s`` with the measured contacts; returns what changed.

        Args:
            now_s: controller clock.
            pair_contact: (2,) bool [front, rear], at least one foot of the pair down.
            support_z_m: the caller's estimate of the height of the surface under the feet
                now (used if a segment starts at this tick).

        Raises:
            SegmentError: a clock that is not finite or goes backwards (a segment would jump
                to another sample), contacts not of shape (2,), or a non-finite support
                height; the tracker is left as it was.
        """
        if not math.isfinite(now_s) or now_s < self._last_now_s:
            raise SegmentError(
                f"the clock must be finite and never go backwards: {now_s} after "
                f"{self._last_now_s}"
            )
        contact = np.asarray(pair_contact)
        if contact.shape != (2,):
            raise SegmentError(f"pair_contact must have shape (2,), got {contact.shape}")
        contact = contact.astype(bool)
        if not math.isfinite(support_z_m):
            raise SegmentError(f"support_z_m must be finite, got {support_z_m}")
        self._last_now_s = float(now_s)
        events: list[TrackerEvent] = []
        if self.phase is TrackerPhase.WAITING:
            if self._pending and now_s >= self._pending[0].nominal_start_s - SAMPLE_TOLERANCE_S:
                events.append(self._start(now_s, contact, support_z_m, "run starts"))
            return events
        if self.phase is TrackerPhase.STANDING or self.active is None:
            return events
        self._landed |= contact
        segment = self.active.segment
        t = now_s - self.active.start_s
        if segment.takeoff_time_s is None:
            if t >= segment.duration_s:
                events.append(self._end(now_s, f"{segment.kind} segment done"))
            return events
        if t < segment.takeoff_time_s:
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
        late = t - segment.duration_s
        events.append(self._start(now_s, contact, support_z_m,
                                  f"touchdown {1e3 * late:+.0f} ms from the reference's"))
        return events

    def _start(
        self, now_s: float, contact: np.ndarray, support_z_m: float, why: str
    ) -> TrackerEvent:
        segment = self._pending.popleft()
        self._serial += 1
        self.active = ActiveSegment(segment, self._serial, now_s, float(support_z_m))
        self.phase = TrackerPhase.JUMPING
        self._landed = contact.copy()
        self._front_airborne_since_s = None
        return TrackerEvent(
            now_s, f"{why}: {segment.kind} D={segment.distance_m:.3f} m from stone "
            f"{segment.jump_index} (support z {support_z_m:+.3f} m)", started=self.active,
        )

    def _end(self, now_s: float, why: str) -> TrackerEvent:
        self.phase = TrackerPhase.STANDING
        self.end_reason = why
        return TrackerEvent(now_s, f"run ends: {why}", ended=True)
