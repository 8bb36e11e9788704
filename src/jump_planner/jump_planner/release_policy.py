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
"""

from __future__ import annotations

import math

from a1_robot.interfaces import TrackerState
from a1_robot.jump_reference import JumpReference
from jump_planner.jump_sequencer import JumpSequencer, PlannerEvent

ACTIVE_MODE = "active"
WAITING_PHASE = "waiting"
JUMPING_PHASE = "jumping"


class ReleasePolicy:
    """The release timing of one run (module docstring). Not thread-safe.

    Args:
        sequencer: the sequencer, its stones set (``set_footholds``).
        start_delay_s: the start reference begins this long after the loop is ready.
    """

    def __init__(self, sequencer: JumpSequencer, start_delay_s: float) -> None:
        if not (math.isfinite(start_delay_s) and start_delay_s >= 0.0):
            raise ValueError(f"start_delay_s must be finite and >= 0, got {start_delay_s}")
        self.sequencer = sequencer
        self.start_delay_s = float(start_delay_s)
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
        if sequencer.done:
            return []
        if sequencer.started and tracker.loop_mode != ACTIVE_MODE:
            return list(sequencer.abort(f"the PD loop left active ({tracker.loop_mode})"))
        if not sequencer.started:
            if not (sequencer.has_stones and self.ready(tracker)):
                return []
            stone = sequencer.nearest_stone(float(tracker.q[0]))
            items = sequencer.begin(stone, tracker.stamp_s + self.start_delay_s)
        else:
            items = sequencer.step(self.nominal_time_s(tracker))
        self.released += sum(isinstance(item, JumpReference) for item in items)
        return items
