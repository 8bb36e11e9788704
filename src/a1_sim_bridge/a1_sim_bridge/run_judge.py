"""Judging a run from MuJoCo's ground truth: landings, body contacts, torque, falls (no rclpy).

:class:`RunJudge` watches one :class:`~a1_sim_bridge.sim_core.SimCore` after every step and the
PD loop's :class:`a1_robot.interfaces.TrackerState` (which jump reference it follows, on its
clock). The
lockstep harness feeds it directly; in the node graph sim_node feeds it from
``/jump/tracker_state`` and ``/jump/reference`` and publishes what it finds. Either way the run
is judged by one rule (docs/architecture.md):

- a **jump** is a jump reference with a flight; its record starts when the loop starts that
  reference and targets the next stone;
- its **flight** starts when all four feet are off for :data:`FLIGHT_CONFIRM_S`, no earlier than
  :data:`EARLY_TAKEOFF_S` before the reference's take-off (all feet off before that is a bounce);
- each foot's **landing** is its first touchdown after the flight, on the target stone or not;
- a **body contact** is any robot geom but a foot touching terrain, except a calf's tip
  (:data:`CALF_TIP_RADIUS_M`);
- **fallen**: the trunk within :data:`FALLEN_TRUNK_HEIGHT_M` of the lowest stone top;
- **success**: every jump landed all four feet on its stone (and, where the course sets a
  ``landing_tolerance_m``, every foot within it of its foothold in x) with no body contact, and
  the robot ends standing still on the last stone. Torque is reported (the motor law's peak and the
  fraction of motor-ticks it asked beyond the limit), not judged: the motors clamp it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from a1_robot.course import Stone
from a1_robot.interfaces import TrackerState
from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS
from a1_robot.jump_reference import JumpReference
from a1_robot.orientation import pitch_from_quaternion
from a1_sim_bridge.contact_queries import feet_on_stone, foot_positions_m, terrain_touches
from a1_sim_bridge.mujoco_model import SimModel
from a1_sim_bridge.sim_core import SimCore

FALLEN_TRUNK_HEIGHT_M = 0.10
"""Trunk origin this far or less above the lowest stone top (or below it): fallen, stop."""
STANDING_TRUNK_HEIGHT_M = 0.15
"""Trunk origin at least this far above the last stone's top at the end: standing."""
STANDING_STILL_M_S = 0.05
"""Trunk speed below this at the end: standing still."""
EARLY_TAKEOFF_S = 0.05
"""A jump's flight starts at most this long before the reference's take-off (earlier, all feet
off is a bounce during the push-off)."""
FLIGHT_CONFIRM_S = 0.02
"""All four feet must stay off this long for a flight (a rear foot chattering at lift-off is
not one); the flight's take-off time is the start of that interval."""
CALF_TIP_RADIUS_M = 0.035
"""A calf-box contact within this of its foot sphere's centre is the calf's tip, not the body:
the URDF's calf collision box (16 mm thick) runs down to the foot centre, so a landing foot that
sinks into the contact (up to ~1 cm; ``robot.yaml``'s contact time constant) with its calf
inclined touches the stone with the box's end, in the foot's own footprint. Such contacts are
reported apart (``calf_tip_contacts``) and are not a body contact; anywhere else a calf, thigh,
hip or the trunk touching terrain is."""
FRONT_LEGS = [i for i, leg in enumerate(LEGS_SDK) if leg[0] == "F"]
REAR_LEGS = [i for i, leg in enumerate(LEGS_SDK) if leg[0] == "R"]


@dataclass(eq=False)
class JumpRecord:
    """One jump from stone ``from_stone`` to ``from_stone + 1`` (world x, m).

    Attributes:
        target_front_x_m, target_rear_x_m: the landing stone's footholds.
        landed_x_m: (4,) each foot's x at its first touchdown after the flight (NaN: none).
        landed_xy_m: (4, 2) each foot's x, y there.
        landed_on_stone: (4,) bool, that touchdown was over the target stone.
        takeoff_s, touchdown_s: all feet off; first foot down again (NaN: none).
        max_abs_law_nm: the largest motor law magnitude asked during the jump (before the
            motors' 33.5 N m clamp).
        saturated_ticks: ticks where some motor's law exceeded its limit.
        body_contacts: robot geoms other than feet that touched terrain during the jump
            (calf tips excepted).
        calf_tip_contacts: calves that touched terrain at their tip only
            (:data:`CALF_TIP_RADIUS_M`).
        takeoff_pitch_error_rad: true minus reference pitch at the reference's take-off.
    """

    from_stone: int
    kind: str
    distance_m: float
    target_front_x_m: float
    target_rear_x_m: float
    landed_x_m: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    landed_xy_m: np.ndarray = field(default_factory=lambda: np.full((4, 2), np.nan))
    landed_on_stone: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype=bool))
    takeoff_s: float = math.nan
    touchdown_s: float = math.nan
    max_abs_law_nm: float = 0.0
    saturated_ticks: int = 0
    body_contacts: set[str] = field(default_factory=set)
    calf_tip_contacts: set[str] = field(default_factory=set)
    takeoff_pitch_error_rad: float = math.nan
    airborne: bool = False
    """The flight has begun (all four feet off); touchdowns count from then."""
    feet_off_since_s: float = math.nan
    """Start of the current all-feet-off interval (NaN: a foot is down)."""

    @property
    def landing_complete(self) -> bool:
        """Every foot has touched down after the flight."""
        return bool(np.all(np.isfinite(self.landed_x_m)))

    @property
    def landed(self) -> bool:
        """Every foot touched down over the target stone."""
        return bool(self.landed_on_stone.all())

    def landing_error_m(self) -> tuple[float, float]:
        """Return (front, rear) mean touchdown x minus the foothold x (NaN if not landed)."""
        front = float(np.mean(self.landed_x_m[FRONT_LEGS])) - self.target_front_x_m
        rear = float(np.mean(self.landed_x_m[REAR_LEGS])) - self.target_rear_x_m
        return front, rear

    def max_landing_error_m(self) -> float:
        """Return the largest |x| distance of a foot's landing from its foothold (NaN: none)."""
        targets = np.where(np.isin(np.arange(4), FRONT_LEGS), self.target_front_x_m,
                           self.target_rear_x_m)
        return float(np.max(np.abs(self.landed_x_m - targets)))

    def to_dict(self) -> dict[str, object]:
        """The record as JSON-ready data (NaN as ``None``)."""
        def num(value: float) -> float | None:
            return None if not math.isfinite(value) else float(value)

        front, rear = self.landing_error_m()
        return {
            "from_stone": self.from_stone, "kind": self.kind, "distance_m": self.distance_m,
            "target_front_x_m": self.target_front_x_m, "target_rear_x_m": self.target_rear_x_m,
            "landed_x_m": [num(x) for x in self.landed_x_m],
            "landed_y_m": [num(y) for y in self.landed_xy_m[:, 1]],
            "landed_on_stone": [bool(b) for b in self.landed_on_stone],
            "landing_error_front_m": num(front), "landing_error_rear_m": num(rear),
            "landing_error_m": num(self.max_landing_error_m()),
            "takeoff_s": num(self.takeoff_s), "touchdown_s": num(self.touchdown_s),
            "max_abs_law_nm": self.max_abs_law_nm, "saturated_ticks": self.saturated_ticks,
            "body_contacts": sorted(self.body_contacts),
            "calf_tip_contacts": sorted(self.calf_tip_contacts),
            "takeoff_pitch_error_rad": num(self.takeoff_pitch_error_rad),
            "landed": self.landed,
        }


@dataclass(frozen=True)
class _Followed:
    """The jump reference the loop follows, as the judge knows it from the tracker state."""

    serial: int
    jump_index: int
    kind: str
    start_s: float
    takeoff_time_s: float | None


class RunJudge:
    """Judges one run of ``core`` over ``sim``'s stones (module docstring).

    Args:
        sim: the model (stones, geoms).
        core: the simulator stepping it.
    """

    def __init__(self, sim: SimModel, core: SimCore) -> None:
        self.sim = sim
        self.core = core
        self.stones: tuple[Stone, ...] = sim.stones
        self.torque_limit_nm = float(np.min(sim.torque_limit_nm_sdk))
        self.jumps: list[JumpRecord] = []
        self.max_abs_law_nm = 0.0
        self.saturated_motor_ticks = 0
        self.motor_ticks = 0
        self.max_lateral_m = 0.0
        self.fallen: str | None = None
        self.run_ended_s: float | None = None
        self._pitch_errors_sq = 0.0
        self._pitch_samples = 0
        self._references: dict[tuple[int, str], JumpReference] = {}
        self._pitch_references: dict[tuple[int, str], tuple[float, list[float]]] = {}
        self._followed: _Followed | None = None
        self._current: JumpRecord | None = None
        self._landing: list[JumpRecord] = []
        self._lowest_top_m = min(s.top_z_m for s in self.stones)
        self._is_body = np.zeros(sim.model.ngeom, dtype=bool)
        self._is_body[list(sim.body_geom_ids)] = True
        self._foot_of_body = {int(sim.model.geom_bodyid[g]): int(g)
                              for g in sim.foot_geom_ids_sdk_legs}

    # ---- what the controller does
    def add_reference(self, reference: JumpReference) -> None:
        """Keep a jump reference (pitch is judged against it), by its key."""
        self._references[reference.key] = reference
        self._pitch_references.pop(reference.key, None)

    def observe(self, tracker: TrackerState) -> None:
        """Take the loop's tracker state (reference starts open jump records; the run's end)."""
        if tracker.phase == "standing" and self.run_ended_s is None:
            self.run_ended_s = tracker.stamp_s
        if tracker.serial < 0:
            return
        followed = self._followed
        if followed is not None and followed.serial == tracker.serial:
            return
        self._followed = _Followed(tracker.serial, tracker.jump_index, tracker.kind,
                                   tracker.stamp_s - tracker.time_in_segment_s,
                                   tracker.takeoff_time_s)
        if tracker.takeoff_time_s is None or tracker.jump_index + 1 >= len(self.stones):
            return  # a stop: the last jump's record stays current (its landing, its contacts)
        start, stone = self.stones[tracker.jump_index], self.stones[tracker.jump_index + 1]
        record = JumpRecord(tracker.jump_index, tracker.kind,
                            round(stone.center_x_m - start.center_x_m, 6),
                            stone.front_foothold_x_m, stone.rear_foothold_x_m)
        self.jumps.append(record)
        self._landing.append(record)
        self._current = record

    # ---- after each simulator step
    def after_step(self) -> str | None:
        """Judge the step just taken; returns why the run must stop (fallen), else ``None``."""
        core = self.core
        law = core.last_law_nm
        if law is not None:
            # plain floats: numpy's abs, max and comparisons on 12 values, without its calls
            # (a NaN makes the maximum NaN, as np.max does)
            limit = self.torque_limit_nm
            magnitudes = [abs(value) for value in law[:NUM_MOTORS].tolist()]
            over = sum([magnitude > limit for magnitude in magnitudes])
            total = sum(magnitudes)
            law_max = max(magnitudes) if total == total else math.nan
            self.max_abs_law_nm = max(self.max_abs_law_nm, law_max)
            self.saturated_motor_ticks += over
            self.motor_ticks += NUM_MOTORS
            if self._current is not None:
                self._current.max_abs_law_nm = max(self._current.max_abs_law_nm, law_max)
                self._current.saturated_ticks += int(over > 0)
        _, trunk_y, trunk_z, *quaternion = core.trunk_pose()
        self.max_lateral_m = max(self.max_lateral_m, abs(trunk_y))
        now = core.sim_time_s
        self._judge_pitch(quaternion, now)
        if self._current is not None:
            self._record_contacts(self._current, now)
        if self.fallen is None and trunk_z < self._lowest_top_m + FALLEN_TRUNK_HEIGHT_M:
            self.fallen = f"fallen: trunk at z = {trunk_z:.3f} m"
        return self.fallen

    def jump_dicts(self) -> list[dict[str, object]]:
        """Every jump record as data, with ``final``: no foot of it can still land."""
        landing = {id(jump) for jump in self._landing}
        return [{**jump.to_dict(), "final": id(jump) not in landing} for jump in self.jumps]

    def standing_on_last_stone(self) -> bool:
        """Whether all four feet are on the last stone, the trunk up and still."""
        last = self.stones[-1]
        truth = self.core.ground_truth()
        return bool(
            feet_on_stone(self.sim, self.core.data, last.index).all()
            and truth.position_m[2] - last.top_z_m > STANDING_TRUNK_HEIGHT_M
            and np.linalg.norm(truth.linear_velocity_m_s) < STANDING_STILL_M_S
        )

    @property
    def pitch_rmse_rad(self) -> float:
        """RMS of true minus reference pitch over the ticks a reference was followed."""
        if self._pitch_samples == 0:
            return math.nan
        return math.sqrt(self._pitch_errors_sq / self._pitch_samples)

    @property
    def saturated_fraction(self) -> float:
        """Motor-ticks on which the motor law asked more than the limit, over all motor-ticks."""
        return self.saturated_motor_ticks / self.motor_ticks if self.motor_ticks else 0.0

    def _pitch_reference(self, key: tuple[int, str]) -> tuple[float, list[float]] | None:
        """Return a reference's ``(sample step, pitch per sample)``, read once per reference."""
        cached = self._pitch_references.get(key)
        if cached is None:
            reference = self._references.get(key)
            if reference is None:
                return None
            cached = (reference.sample_step_s, reference.q[:, 2].tolist())
            self._pitch_references[key] = cached
        return cached

    def _judge_pitch(self, quaternion_wxyz: list[float], now_s: float) -> None:
        followed = self._followed
        if followed is None or self.run_ended_s is not None:
            return
        reference = self._pitch_reference((followed.jump_index, followed.kind))
        if reference is None:
            return
        step, pitches = reference
        t = now_s - followed.start_s
        i = min(max(round(t / step), 0), len(pitches) - 1)
        error = pitch_from_quaternion(quaternion_wxyz) - pitches[i]
        self._pitch_errors_sq += error * error
        self._pitch_samples += 1
        current = self._current
        takeoff = followed.takeoff_time_s
        if (current is not None and takeoff is not None and t >= takeoff
                and math.isnan(current.takeoff_pitch_error_rad)):
            current.takeoff_pitch_error_rad = float(error)

    def _past_takeoff_window(self, now_s: float) -> bool:
        """Whether an all-feet-off now is the jump's flight, not a bounce at its landing."""
        followed = self._followed
        if followed is None or followed.takeoff_time_s is None:
            return False
        return now_s - followed.start_s >= followed.takeoff_time_s - EARLY_TAKEOFF_S

    def _body_contacts(self, current: JumpRecord, hits: list[int]) -> None:
        """Add this step's non-foot robot-terrain contacts to the jump (calf tips apart).

        ``hits``: their contact indices (:func:`terrain_touches`).
        """
        data = self.core.data
        pairs = data.contact.geom
        model = self.sim.model
        for index in hits:
            a, b = pairs[index].tolist()
            geom = b if self._is_body[b] else a
            name = model.geom(geom).name
            foot = self._foot_of_body.get(int(model.geom_bodyid[geom]))
            position = data.contact[int(index)].pos
            if foot is not None and np.linalg.norm(
                position - data.geom_xpos[foot]
            ) <= CALF_TIP_RADIUS_M:
                current.calf_tip_contacts.add(name)
            else:
                current.body_contacts.add(name)

    def _record_contacts(self, current: JumpRecord, now_s: float) -> None:
        """After a step: body contacts (the current jump), take-off, each foot's touchdown.

        A jump's touchdowns are recorded until all four feet are down or the next jump takes
        off (a foot still in the air then never landed).
        """
        sim, data = self.sim, self.core.data
        contact, body = terrain_touches(sim, data)
        if body:
            self._body_contacts(current, body)
        landing = self._landing
        if not current.airborne:
            if any(contact) or not self._past_takeoff_window(now_s):
                current.feet_off_since_s = math.nan
            elif math.isnan(current.feet_off_since_s):
                current.feet_off_since_s = now_s
            elif now_s - current.feet_off_since_s >= FLIGHT_CONFIRM_S - 1e-9:
                current.airborne = True
                current.takeoff_s = current.feet_off_since_s
                landing[:] = [j for j in landing if j is current]
        if not any(contact):
            return  # no touchdown: nothing lands (only a touchdown completes a landing)
        positions = None
        landed = False
        for record in landing:
            if not record.airborne:
                continue
            new = [leg for leg, (down, x) in enumerate(zip(contact, record.landed_x_m.tolist(),
                                                           strict=True))
                   if down and math.isnan(x)]
            if not new:
                continue
            landed = True
            if math.isnan(record.touchdown_s):
                record.touchdown_s = now_s
            if positions is None:
                positions = foot_positions_m(sim, data)
            target = self.stones[record.from_stone + 1]
            for leg in new:
                record.landed_x_m[leg] = positions[leg, 0]
                record.landed_xy_m[leg] = positions[leg, :2]
                record.landed_on_stone[leg] = target.covers_xy(float(positions[leg, 0]),
                                                               float(positions[leg, 1]))
        if landed:
            landing[:] = [j for j in landing if not j.landing_complete]

    def failures(self, jumps_planned: int, ended_standing: bool, end_reason: str) -> list[str]:
        """Why the run is not a success (empty if it is): docs/architecture.md's rule."""
        reasons = []
        tolerance = self.sim.course.landing_tolerance_m
        if self.fallen:
            reasons.append(self.fallen)
        if len(self.jumps) < jumps_planned:
            reasons.append(f"only {len(self.jumps)} of {jumps_planned} jumps started")
        for j in self.jumps:
            if not j.landed:
                missed = [leg for leg, ok in zip(LEGS_SDK, j.landed_on_stone, strict=True)
                          if not ok]
                reasons.append(f"jump {j.from_stone}: feet {missed} not on stone "
                               f"{j.from_stone + 1}")
            elif tolerance > 0.0 and (error := j.max_landing_error_m()) > tolerance:
                reasons.append(f"jump {j.from_stone}: a foot landed "
                               f"{1e3 * error:.1f} mm from its foothold "
                               f"(the course's tolerance: {1e3 * tolerance:.1f} mm)")
            if j.body_contacts:
                reasons.append(f"jump {j.from_stone}: body touched {sorted(j.body_contacts)}")
        if not ended_standing:
            reasons.append(f"not standing on the last stone at the end ({end_reason})")
        return reasons
