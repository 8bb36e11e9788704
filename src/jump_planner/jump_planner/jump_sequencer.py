"""Which reference to send for each jump of a course, and when (the gait library node's core).

Pure: gait library and stone x positions in, jump references
(:class:`a1_robot.jump_reference.JumpReference`) out; no rclpy.

A run over stones ``s, s+1, ..., n`` (``s`` the stone the robot stands on) is a chain of jump
references, each the library's eq. (3) interpolation for the measured distance to the next stone,
placed on the course (:meth:`jump_planner.gait_file.Gait.placed`):

- reference 0: ``start`` for ``D_s`` (standing on stone ``s`` -> touchdown on ``s+1``);
- reference ``j``: ``periodic`` for ``D_{s+j}`` (touchdown on stone ``s+j`` -> touchdown on the
  next);
- last: ``stop`` for the distance of the jump that landed (touchdown -> standing).

Each reference's ``start_time_s`` is the previous one's plus its duration (the nominal
touchdown); a reference is released ``lead_time_s`` before that, i.e. during the previous jump's
flight, for the stones' distance ``D_{s+j}``. Only the stones' x positions are used: their
heights are unknown to the controllers, so the references do not depend on them.

**Anchored at the measured stance** (when the caller measures it): the start reference is
planned from the standing front feet (``begin``), and each later one again once its
touchdown has been measured (:meth:`JumpSequencer.reanchor`): a periodic one's ``D`` from the
front feet's measured x to the next stone's front foothold, the gait placed at the measured x,
same jump index, kind and planned start (a copy the loop swaps in; a stop keeps its ``D``).
The feed-forward then plans the jump the robot has to make, instead of the MPC making up the
difference. A landing measured further than ``max_anchor_shift_m`` from its foothold (a foot
off its stone, or a bad estimate), or a distance the library cannot serve, keeps the stones'
plan; a robot standing that far from its start foothold does not jump (an event says so).

Policy for a stone it cannot serve (a distance outside the library's range, or any other
:class:`~jump_planner.gait_library.GaitLibraryError` such as a kind the library lacks): no
reference for that jump; instead the stop for the jump that is landing, so the robot ends
standing on the stone it reaches (or, for the first jump, nothing: it keeps standing). If even
the stop cannot be made, nothing more is sent: the run ends with an event saying so, and ending
it standing when the last reference runs out (at a touchdown) is left to the PD node. Every case
is an event, never an exception, so the node's timer callback cannot die on a bad library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from a1_robot.jump_reference import JumpReference
from jump_planner.gait_file import Gait
from jump_planner.gait_library import DistanceOutOfRangeError, GaitLibrary, GaitLibraryError

LIBRARY_ERRORS = (DistanceOutOfRangeError, GaitLibraryError)
"""What :meth:`GaitLibrary.interpolate` raises for a jump it cannot serve."""


@dataclass(frozen=True)
class PlannerEvent:
    """Something to report (log and publish): a stone that cannot be served, the run's end."""

    message: str
    cannot_serve: bool = False


@dataclass
class JumpSequencer:
    """Releases the jump references of one run over a list of stones (see module doc)."""

    library: GaitLibrary
    lead_time_s: float
    max_anchor_shift_m: float = 0.05
    """A measured stance further than this from its foothold is not planned from (the node and
    the harness pass ``config/gait_library_node.yaml``'s)."""
    _front_footholds_x_m: np.ndarray = field(init=False, default_factory=lambda: np.zeros(0))
    _rear_footholds_x_m: np.ndarray = field(init=False, default_factory=lambda: np.zeros(0))
    _next_index: int = field(init=False, default=-1)
    _next_start_time_s: float = field(init=False, default=0.0)
    _previous_distance_m: float | None = field(init=False, default=None)
    _last_released: JumpReference | None = field(init=False, default=None)
    _done: bool = field(init=False, default=False)
    _started: bool = field(init=False, default=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_anchor_shift_m) and self.max_anchor_shift_m >= 0.0):
            raise ValueError(f"max_anchor_shift_m must be finite and >= 0, got "
                             f"{self.max_anchor_shift_m}")

    def set_footholds(self, front_x_m: np.ndarray, rear_x_m: np.ndarray) -> None:
        """Set the stones as the x of their front and rear footholds; heights never enter.

        Use :meth:`a1_robot.course.ControllerCourse.footholds_x_m` (the course's foothold
        rule) to get them from stone positions.

        Raises:
            ValueError: fewer than two stones, different lengths, non-finite or non-increasing
                positions, or a rear foothold not behind its front one.
        """
        front = np.asarray(front_x_m, dtype=np.float64).ravel()
        rear = np.asarray(rear_x_m, dtype=np.float64).ravel()
        if (len(front) < 2 or len(rear) != len(front) or not np.all(np.isfinite(front))
                or not np.all(np.isfinite(rear)) or np.any(np.diff(front) <= 0.0)
                or np.any(rear >= front)):
            raise ValueError(
                f"need >= 2 stones with increasing finite x, each rear foothold behind its "
                f"front one; got front {front.tolist()}, rear {rear.tolist()}"
            )
        self._front_footholds_x_m = front
        self._rear_footholds_x_m = rear

    @property
    def front_footholds_x_m(self) -> np.ndarray:
        """The stones' front-foothold x (a copy); measured again before each release."""
        return self._front_footholds_x_m.copy()

    @property
    def has_stones(self) -> bool:
        """Whether stones are known."""
        return len(self._front_footholds_x_m) >= 2

    @property
    def started(self) -> bool:
        """Whether :meth:`begin` was called."""
        return self._started

    @property
    def done(self) -> bool:
        """Whether the run's last reference (a stop, or nothing to do) has been released."""
        return self._done

    def nearest_stone(self, trunk_x_m: float) -> int:
        """Return the index of the stone whose footholds' midpoint is nearest to ``trunk_x_m``."""
        middles = 0.5 * (self._front_footholds_x_m + self._rear_footholds_x_m)
        return int(np.argmin(np.abs(middles - trunk_x_m)))

    def begin(
        self, stone_index: int, start_time_s: float, front_feet_x_m: float | None = None
    ) -> list[JumpReference | PlannerEvent]:
        """Start the run standing on ``stone_index`` at ``start_time_s``; returns what to send.

        ``front_feet_x_m``: the standing front feet's measured x, planned from (module
        docstring); ``None``: from the stone's front foothold. Feet further than
        ``max_anchor_shift_m`` from it (or not finite) start nothing: a jump planned from the
        foothold would land as far off its next one (the robot stands; an event says why).
        """
        if not self.has_stones:
            raise ValueError("set_footholds() first")
        self._started = True
        self._next_index = int(stone_index)
        self._next_start_time_s = float(start_time_s)
        anchor = None if front_feet_x_m is None else self._anchor(int(stone_index),
                                                                  front_feet_x_m)
        if isinstance(anchor, str):
            self._done = True
            return [PlannerEvent(f"{anchor}: no jump (put the robot on its foothold)",
                                 cannot_serve=True)]
        return self._release(anchor)

    def reanchor(self, jump_index: int, front_feet_x_m: float) -> list[JumpReference |
                                                                         PlannerEvent]:
        """Plan the reference from stone ``jump_index`` again from its measured touchdown.

        A periodic one gets the distance from the measured front feet to the next stone, a
        stop keeps its (the landed jump's) distance; both are placed at the measured feet.
        Returns the copy to send (module docstring), an event if the stones' plan is kept, or
        nothing if that reference is not the last one released (it is no longer the next to
        follow, or it is the start: planned from the stance in :meth:`begin`).
        """
        last = self._last_released
        if last is None or last.kind == "start" or last.jump_index != int(jump_index):
            return []
        anchor = self._anchor(last.jump_index, front_feet_x_m)
        if isinstance(anchor, str):
            return [PlannerEvent(f"{anchor}: planned from the foothold")]
        distance = (float(self._front_footholds_x_m[last.jump_index + 1] - anchor)
                    if last.kind == "periodic" else last.distance_m)
        try:
            gait = self.library.interpolate(distance, last.kind)
        except LIBRARY_ERRORS as error:
            return [PlannerEvent(f"stone {last.jump_index}: kept the stones' D = "
                                 f"{last.distance_m:.3f} m; from the measured stance: {error}")]
        reference = self._placed(gait, last.jump_index, last.start_time_s, anchor, distance)
        self._next_start_time_s += reference.duration_s - last.duration_s
        self._previous_distance_m = distance
        return [reference]

    def _anchor(self, i: int, front_feet_x_m: float) -> float | str:
        """The measured front feet's x on stone ``i``, or why it is not planned from."""
        shift = float(front_feet_x_m) - float(self._front_footholds_x_m[i])
        if not abs(shift) <= self.max_anchor_shift_m:  # also NaN
            return (f"stone {i}: front feet measured {1e3 * shift:+.0f} mm from the foothold "
                    f"(more than {1e3 * self.max_anchor_shift_m:.0f} mm)")
        return float(front_feet_x_m)

    def step(self, now_s: float) -> list[JumpReference | PlannerEvent]:
        """Release the next reference once ``now_s`` is within ``lead_time_s`` of its start."""
        if not self._started or self._done:
            return []
        if now_s < self._next_start_time_s - self.lead_time_s:
            return []
        return self._release()

    def _release(self, anchor_x_m: float | None = None) -> list[JumpReference | PlannerEvent]:
        x = self._front_footholds_x_m
        i = self._next_index
        first = self._previous_distance_m is None
        last_stone = i >= len(x) - 1
        if last_stone:
            return self._stop(i, "the course ends")
        start_x = x[i] if anchor_x_m is None else anchor_x_m
        distance = float(x[i + 1] - start_x)
        kind = "start" if first else "periodic"
        try:
            gait = self.library.interpolate(distance, kind)
        except LIBRARY_ERRORS as error:
            event = PlannerEvent(f"cannot serve stone {i + 1}: {error}", cannot_serve=True)
            if first:
                self._done = True
                return [event, PlannerEvent(f"no jump: standing on stone {i}")]
            return [event, *self._stop(i, f"stone {i + 1} cannot be served")]
        reference = self._placed(gait, i, self._next_start_time_s, float(start_x), distance)
        self._previous_distance_m = distance
        self._next_index = i + 1
        self._next_start_time_s += gait.duration_s
        return [reference]

    def _stop(self, i: int, why: str) -> list[JumpReference | PlannerEvent]:
        self._done = True
        if self._previous_distance_m is None:
            return [PlannerEvent(f"no jump: standing on stone {i} ({why})")]
        distance = self._previous_distance_m
        try:
            gait = self.library.interpolate(distance, "stop")
        except LIBRARY_ERRORS as error:
            return [PlannerEvent(f"cannot stop on stone {i} ({why}): {error}; no stop reference, "
                                 "the run ends at the touchdown", cannot_serve=True)]
        stop = self._placed(gait, i, self._next_start_time_s,
                            float(self._front_footholds_x_m[i]), distance)
        return [stop, PlannerEvent(f"stopping on stone {i} ({why})")]

    def _placed(self, gait: Gait, i: int, start_time_s: float, front_x_m: float,
                distance_m: float) -> JumpReference:
        """``gait`` as the reference from stone ``i`` (the last released from now on)."""
        self._last_released = gait.placed(i, start_time_s, front_x_m, distance_m=distance_m)
        return self._last_released

    def abort(self, why: str) -> list[PlannerEvent]:
        """End the run now: nothing more is released; returns the event to report."""
        self._done = True
        return [PlannerEvent(f"planner stopped: {why}; no further references", cannot_serve=True)]
