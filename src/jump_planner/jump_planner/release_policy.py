"""When each reference is released, on the robot clock: the gait library node's timing core.

Pure (no rclpy). :class:`ReleasePolicy` drives a :class:`~jump_planner.jump_sequencer.
JumpSequencer` from the PD loop's :class:`a1_robot.interfaces.TrackerState` samples (the
``/jump/tracker_state`` topic), so the gait library node and the lockstep harness release the
same references at the same points of the run:

- **Begin**: at the first tracker state whose loop is ``active`` and waiting with a trusted
  state (the robot stands, armed): the run starts on the stone nearest the measured trunk x,
  its start reference planned ``start_delay_s`` later on the robot clock.
- **Next releases**: the sequencer's nominal clock is the followed reference's: its planned
  start plus the time the loop has spent in it (``nominal_start_s + time_in_segment_s``), so a
  late or early touchdown moves the releases with it; the next reference is released
  ``lead_time_s`` before its planned start.
- **Abort**: once the run has begun, a loop that is no longer ``active`` (deactivated,
  estopped, tripped) ends it: nothing more is released.
- **At the latest at take-off**: once the followed reference is past its take-off with nothing
  queued behind it, the next is released at once, unless the last one released has not
  arrived at the loop yet (``segments_received``): a release in transit is never doubled.
- **Anchored at the measured stance** (``stance_anchor``, :data:`STANCE_ANCHORS`): ``start``
  plans the start reference from the standing front feet; ``touchdowns`` also re-plans each
  later reference at its first tracker state (its measured touchdown, front feet down) from the
  front feet that landed (:meth:`~jump_planner.jump_sequencer.JumpSequencer.reanchor`), if
  that state is at most ``max_reanchor_delay_s`` into the reference (a later one would re-plan
  mid-stance, and its copy could reach the loop after the loop's own ``reanchor_window_s``:
  the loop would then refuse it while mpc_node, which cannot tell, solved on it); the copy goes
  out at once and the loop swaps it in if it arrives within that window. The feet's x is the
  planar model's forward kinematics of the tracker state's ``q``. ``none``: every reference
  from the stones' footholds.
"""

from __future__ import annotations

import math

from a1_robot.interfaces import TrackerState
from a1_robot.jump_reference import SAMPLE_TOLERANCE_S, JumpReference
from a1_robot.planar_model import PlanarModel
from jump_planner.jump_sequencer import JumpSequencer, PlannerEvent

STANCE_ANCHORS = ("none", "start", "touchdowns")
"""Where references are planned from: footholds only; the start from the standing feet; also
each touchdown from the landed feet (module docstring)."""
ACTIVE_MODE = "active"
WAITING_PHASE = "waiting"
JUMPING_PHASE = "jumping"


class ReleasePolicy:
    """The release timing of one run (module docstring). Not thread-safe.

    Args:
        sequencer: the sequencer, its stones set (``set_footholds``).
        start_delay_s: the start reference begins this long after the loop is ready.
        stance_model: the planar model measuring where the front feet stand (needed unless
            ``stance_anchor`` is ``none``).
        stance_anchor: one of :data:`STANCE_ANCHORS` (module docstring).
        max_reanchor_delay_s: how far into a reference its first tracker state may be to be
            re-planned from (``touchdowns``).
    """

    def __init__(self, sequencer: JumpSequencer, start_delay_s: float,
                 stance_model: PlanarModel | None = None, stance_anchor: str = "none",
                 max_reanchor_delay_s: float = 0.0) -> None:
        for name, value in (("start_delay_s", start_delay_s),
                            ("max_reanchor_delay_s", max_reanchor_delay_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if stance_anchor not in STANCE_ANCHORS or (stance_anchor != "none"
                                                   and stance_model is None):
            raise ValueError(f"stance_anchor must be one of {STANCE_ANCHORS} (with a stance "
                             f"model unless none), got {stance_anchor!r}")
        self.sequencer = sequencer
        self.start_delay_s = float(start_delay_s)
        self._feet = None if stance_anchor == "none" else stance_model.create_data().bind(
            "foot_positions")
        self._at_touchdowns = stance_anchor == "touchdowns"
        self.max_reanchor_delay_s = float(max_reanchor_delay_s)
        self._anchored_serial = -1
        self.released = 0
        """Jump references released so far."""

    @staticmethod
    def ready(tracker: TrackerState) -> bool:
        """Whether the loop can begin a run: active, waiting, with a trusted state."""
        return (tracker.loop_mode == ACTIVE_MODE and tracker.phase == WAITING_PHASE
                and tracker.state_valid)

    def nominal_time_s(self, tracker: TrackerState) -> float:
        """Return the sequencer's clock at ``tracker`` (module docstring; ``inf``: release now)."""
        if tracker.phase != JUMPING_PHASE or tracker.serial < 0:
            return tracker.stamp_s
        takeoff = tracker.takeoff_time_s
        if (takeoff is not None and tracker.time_in_segment_s >= takeoff
                and tracker.pending_segments == 0 and tracker.segments_received >= self.released):
            return math.inf
        return tracker.nominal_start_s + tracker.time_in_segment_s

    def step(self, tracker: TrackerState) -> list[JumpReference | PlannerEvent]:
        """Return what to publish at this tracker state (references and events, in order)."""
        sequencer = self.sequencer
        if sequencer.started and tracker.loop_mode != ACTIVE_MODE:
            return [] if sequencer.done else list(
                sequencer.abort(f"the PD loop left active ({tracker.loop_mode})"))
        if not sequencer.started:
            if not (sequencer.has_stones and self.ready(tracker)):
                return []
            stone = sequencer.nearest_stone(float(tracker.q[0]))
            items = sequencer.begin(stone, tracker.stamp_s + self.start_delay_s,
                                    self._front_feet_x_m(tracker))
        else:
            items = self._reanchor(tracker)
            if not sequencer.done:
                items += sequencer.step(self.nominal_time_s(tracker))
        self.released += sum(isinstance(item, JumpReference) for item in items)
        return items

    def _front_feet_x_m(self, tracker: TrackerState) -> float | None:
        """The front feet's measured x (world, m), or ``None``: not measured."""
        if self._feet is None or not tracker.state_valid:
            return None
        return self._feet.values(tracker.q)[0]

    def _reanchor(self, tracker: TrackerState) -> list[JumpReference | PlannerEvent]:
        """The re-planned copy of a reference at its first tracker state (module docstring)."""
        if (not self._at_touchdowns or tracker.phase != JUMPING_PHASE
                or tracker.serial <= self._anchored_serial or not tracker.contact_front):
            return []
        feet_x = self._front_feet_x_m(tracker)
        if feet_x is None:
            return []
        self._anchored_serial = tracker.serial
        if tracker.time_in_segment_s > self.max_reanchor_delay_s + SAMPLE_TOLERANCE_S:
            return [PlannerEvent(
                f"stone {tracker.jump_index}: first seen {1e3 * tracker.time_in_segment_s:.0f} "
                f"ms after its touchdown (more than {1e3 * self.max_reanchor_delay_s:.0f} ms): "
                "not re-planned")]
        return self.sequencer.reanchor(tracker.jump_index, feet_x)
