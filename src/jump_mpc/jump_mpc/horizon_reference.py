"""The MPC's view of a jump reference: prepared once, and the horizon cut from it per solve.

:class:`HorizonTable` takes one :class:`a1_robot.jump_reference.JumpReference` (as it arrives on
``/jump/reference``, 1 ms samples) and computes once, per sample, what every solve needs: the
SRB state (CoM through the planar model, trunk pitch and their rates), the feet relative to the
CoM, and the locked-joint pitch inertia. A solve then only slices numpy arrays; build one
``HorizonTable`` per received reference (about 10 ms for a 0.58 s gait).

:meth:`HorizonTable.horizon` cuts ``N`` steps of ``dt`` starting at the solve time ``t0``
(seconds in the reference's own clock, ``t[0]`` its first sample):

- Step ``k`` covers ``[tau_k, tau_k+1)`` with ``tau_k = min(t0 + k dt, t_takeoff)``. Once the
  horizon passes the take-off (the end of the last leg contact, the paper's end of rear-leg
  contact) the time stops there: later steps last 0 s (``A = I, B = 0``), their state
  reference is the take-off state and their force reference 0. This is the paper's rule ("the
  reference at those horizons takes the values at the take-off time") made consistent with the
  prediction: the predicted state at those steps *is* the predicted take-off state, so the
  terminal weight lands on the take-off error, which decides the flight. (Predicting a
  ballistic flight against the take-off state would penalize the flight's own motion.)
  When ``t0`` is already at or after the take-off (or the reference has no take-off) nothing
  is clamped; flight steps are ballistic, with the reference of those times (clamped to the
  last sample at the end).
- A step's force reference is the mean of the reference's 1 ms forces over its samples (the
  impulse the reference applies in that step, so a ZOH of it reproduces the reference's CoM
  motion), and its motor torque reference ``tau_d`` the mean of the reference's torques (the
  QP's torque rows, :mod:`jump_mpc.condensed_qp`); a leg is in contact in a step if the
  reference has it in contact at *any* of the step's samples (a step straddling a touchdown or
  a lift-off keeps the leg's force variables free, bounded by the friction cone: a mean force
  of a partial contact is inside the cone when the normal force bound starts at 0). A leg in
  contact takes its lever arm and the step its inertia at the middle of that leg's contact
  samples within the step (the middle of the step for the inertia).
- State references at the step boundaries are interpolated linearly between samples; samples
  of a step are ``[round(s_k), round(s_k+1))`` in sample units.

Cost of a horizon (one per solve, at 30 Hz): everything of a step but its duration and its
boundary states depends only on its sample range ``[first, stop)`` (and whether it is clamped),
not on ``t0`` itself, and the solves of one jump cut mostly the same ranges (consecutive solves
share all steps but one). So :class:`HorizonTable` keeps each range's values row (force and
torque means, lever arms, inertia, SRB pitch gains, contacts) once computed, and a solve looks
them up and stacks them in one array, which the :class:`Horizon`'s per-step arrays are views
of. A new range costs one reduction (both means at once, the one ``mean`` does) and a few
Python floats read off per-sample lists made at preparation (each leg's contact samples and
their running count, the lever arms and inertias); with the MPC's step known when the
reference arrives (``HorizonTable(..., step_s)``), the ranges before the take-off are all
computed then, in one vectorized pass (:meth:`HorizonTable.prepare_steps`), and a solve only
looks them up. The boundaries' times and sample indices
are a dozen scalars, computed on Python floats (the same IEEE operations numpy would do,
without its per-call cost); the boundary states are interpolated when first asked for (the
condensed QP needs only ``x_d,0``).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from a1_robot.jump_reference import JumpReference
from a1_robot.planar_model import PlanarModel
from jump_mpc.srb_model import (
    FORCE_SIZE,
    GRAVITY_INDEX,
    PITCH_AXIS_VELOCITY,
    STATE_SIZE,
    pitch_gains_of_lever_arms,
)

NUM_TORQUES = 4
"""Planar motors (pairs): front thigh, front calf, rear thigh, rear calf."""
TIME_TOLERANCE_S = 1e-9


class HorizonError(ValueError):
    """A reference the MPC cannot use or a horizon outside it (names the input, the problem)."""


@dataclass(eq=False)
class Horizon:
    """The MPC's horizon of ``N`` steps (SI units); its per-step arrays are views of one array.

    The views every solve reads are set at construction, the others made when first read.

    Attributes:
        step_durations_s: (N,) duration of each step (0 after the take-off clamp).
        step_s: the steps' nominal duration ``dt``.
        full_steps: how many steps come before the take-off clamp: those last ``dt`` (their
            boundaries' difference, ``dt`` to rounding), the next one (if any) reaches the
            take-off, the rest last 0 s. ``N`` when nothing is clamped.
        contact_code: the contact schedule as one integer (per step, front + 2 rear, in base
            4), a key for what depends only on it.
        x_start: (7,) SRB state reference at ``t0``, ``x_d[0]``.
        step_values: (N, 25) each step's values row (:data:`_STEP_VALUES`), which the arrays
            below are views of.
        boundary_states: the table and the step boundaries' times, s (``x_d`` is
            interpolated from them on demand: the QP needs only ``x_start``).
        clamped: per step, whether it is at or after the take-off clamp.
        contact: (N, 2) bool, read-only, ``[front, rear]`` legs whose force may act in each
            step (one array per contact schedule, shared by the horizons of that schedule).

    Per-step arrays (read-only views of ``step_values``):
        f_d: (N, 4) force reference of each step ``[front fx, fz, rear fx, fz]``.
        acting: (N, 4) 1.0 for each force component ``[front fx, fz, rear fx, fz]`` of a leg
            in contact, else 0.0 (``contact`` per force).
        acting_and_pitch_gains: (N, 8) ``acting``, then ``pitch_gains`` where acting, else 0.
        r_world_m: (N, 2, 2) foot pair minus CoM of each step, rows ``[front, rear]``.
        inertia_kg_m2: (N,) pitch inertia of each step.
        pitch_gains: (N, 4) :func:`~jump_mpc.srb_model.pitch_input_gains` of each step's lever
            arms and inertia (1 / (kg m)).
        tau_d: (N, 4) per-motor reference torque of each step (its samples' mean, 0 when
            clamped), ``[front thigh, front calf, rear thigh, rear calf]`` (N m).
        takeoff_clamped: (N,) bool, steps at or after the take-off clamp (0 s long).
        x_d: (N + 1, 7) SRB state reference at the step boundaries; row 0 is at ``t0``.
    """

    step_durations_s: np.ndarray
    step_s: float
    full_steps: int
    contact_code: int
    x_start: np.ndarray
    step_values: np.ndarray
    boundary_states: tuple[HorizonTable, list[float]]
    clamped: list[bool]
    contact: np.ndarray
    f_d: np.ndarray = field(init=False)
    acting: np.ndarray = field(init=False)
    acting_and_pitch_gains: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        # the views every solve reads, set once: a cached_property's first access takes a
        # lock on Python 3.11, several times the cost of the slice itself
        values = self.step_values
        self.f_d = values[:, _F_D]
        self.acting = values[:, _ACTING]
        self.acting_and_pitch_gains = values[:, _ACTING.start : _ACTING_PITCH_GAINS.stop]

    @functools.cached_property
    def x_d(self) -> np.ndarray:
        """(N + 1, 7) SRB state reference at the step boundaries; row 0 is at ``t0``."""
        table, boundaries_s = self.boundary_states
        return table.states_at(boundaries_s)

    @functools.cached_property
    def r_world_m(self) -> np.ndarray:
        """(N, 2, 2) foot pair minus CoM of each step."""
        return self.step_values[:, _R_WORLD].reshape(-1, 2, 2)

    @functools.cached_property
    def inertia_kg_m2(self) -> np.ndarray:
        """(N,) pitch inertia of each step."""
        return self.step_values[:, _INERTIA]

    @functools.cached_property
    def pitch_gains(self) -> np.ndarray:
        """(N, 4) the SRB's pitch gains of each step."""
        return self.step_values[:, _PITCH_GAINS]

    @functools.cached_property
    def tau_d(self) -> np.ndarray:
        """(N, 4) per-motor reference torque of each step."""
        return self.step_values[:, _TAU_D]

    @functools.cached_property
    def takeoff_clamped(self) -> np.ndarray:
        """(N,) bool, steps at or after the take-off clamp."""
        return np.array(self.clamped)


_MEANS = slice(0, FORCE_SIZE + NUM_TORQUES)
_F_D = slice(0, FORCE_SIZE)
_TAU_D = slice(FORCE_SIZE, _MEANS.stop)
_R_WORLD = slice(_MEANS.stop, _MEANS.stop + 2 * 2)
_INERTIA = _R_WORLD.stop
_PITCH_GAINS = slice(_INERTIA + 1, _INERTIA + 1 + FORCE_SIZE)
_ACTING = slice(_PITCH_GAINS.stop, _PITCH_GAINS.stop + FORCE_SIZE)
_CONTACT = slice(_ACTING.start, _ACTING.stop, 2)
_ACTING_PITCH_GAINS = slice(_ACTING.stop, _ACTING.stop + FORCE_SIZE)
_STEP_VALUES = _ACTING_PITCH_GAINS.stop
"""Layout of a step's values row (:meth:`HorizonTable._step`), one row per step so that a
horizon stacks its steps in one array operation: ``f_d`` (4, the mean force over the step's
samples) and ``tau_d`` (4, the mean motor torque), both 0 for a clamped step; the lever arms
(2 x 2, each leg's at the middle of its contact samples), the pitch inertia at the middle of the
samples, the SRB's pitch gains of those lever arms and inertia (4) and the force components'
contacts (4, ``[front, front, rear, rear]``: 1.0 for a leg in contact at any sample, else 0.0)
and the pitch gains of the forces that act (4, the gain or 0.0)."""


class HorizonTable:
    """The MPC's table of one jump reference: per sample, what every solve needs (module doc).

    Args:
        model: the planar model (CoM, feet, pitch inertia).
        reference: the jump reference, checked at its construction (its ``t, q, dq, f,
            contact`` and per-motor ``tau``).
        step_s: the MPC's step, if known: the sample ranges its solves cut are computed here
            (:meth:`prepare_steps`), not in the solves.

    Attributes:
        reference: that reference.
        sample_step_s: its sample step.
        x: (S, 7) SRB state per sample (S the reference's samples, not the horizon's N steps);
            r_world_m: (S, 2, 2) foot pairs minus CoM; inertia_kg_m2: (S,) locked-joint pitch
            inertia (the angular momentum at :data:`~jump_mpc.srb_model.PITCH_AXIS_VELOCITY`).

    Raises:
        HorizonError: ``q`` that gives non-finite lever arms or a non-positive pitch inertia.
    """

    def __init__(
        self, model: PlanarModel, reference: JumpReference, step_s: float | None = None
    ) -> None:
        self.reference = reference
        q, dq = reference.q, reference.dq
        n = len(reference.t)
        self.sample_step_s = reference.sample_step_s
        self._t_first, self._t_last = float(reference.t[0]), float(reference.t[-1])
        self._last = n - 1
        gravity = model.params.gravity_m_s2
        # per sample, one in-place evaluation of the CoM, its velocity, the feet and the
        # locked-joint pitch inertia (the angular momentum at PITCH_AXIS_VELOCITY): the model's
        # four numeric methods, at a fraction of their per-call cost
        sample = model.create_data().bind("centroidal_sample")
        pitch_axis = PITCH_AXIS_VELOCITY.tolist()
        per_sample = np.array([sample.values([*q_i, *dq_i, *pitch_axis])
                               for q_i, dq_i in zip(q.tolist(), dq.tolist(),
                                                    strict=True)]).reshape(n, -1)
        com = per_sample[:, 0:2]
        self.x = np.empty((n, STATE_SIZE))
        self.x[:, 0:2] = com
        self.x[:, 3:5] = per_sample[:, 2:4]
        self.r_world_m = per_sample[:, 4:8].reshape(n, 2, 2) - com[:, np.newaxis, :]
        self.inertia_kg_m2 = per_sample[:, 8].copy()
        self.x[:, 2] = q[:, 2]
        self.x[:, 5] = dq[:, 2]
        self.x[:, GRAVITY_INDEX] = gravity
        if not (np.all(np.isfinite(self.r_world_m)) and np.all(np.isfinite(self.inertia_kg_m2))
                and np.all(self.inertia_kg_m2 > 0.0)):
            raise HorizonError("reference q gives non-finite lever arms or a non-positive "
                               "pitch inertia")
        self._neighbours = np.stack((self.x[:-1], self.x[1:]), axis=1)
        """``(x[i], x[i + 1])`` (N - 1, 2, 7): an interpolation gathers both in one look-up."""
        self._state_values = self.x.reshape(-1).tolist()
        """The SRB states as Python floats, sample after sample (a horizon's ``x_start``)."""
        self._force_torque = np.concatenate((reference.f, reference.tau), axis=1)
        """``[f | tau]`` (N, 8) per sample: a step's two means in one reduction."""
        self._lever_arms = self.r_world_m.reshape(n, -1).tolist()
        """Per sample ``[front x, front z, rear x, rear z]`` as Python floats."""
        self._inertias = self.inertia_kg_m2.tolist()
        contact = reference.contact
        self._contact_samples = [np.flatnonzero(contact[:, leg]).tolist() for leg in range(2)]
        """Per leg, its contact samples in order."""
        self._contacts_before = [
            np.concatenate(([0], np.cumsum(contact[:, leg]))).tolist() for leg in range(2)
        ]
        """Per leg, ``[i]``: how many of its contact samples come before sample ``i``."""
        self._takeoff_s = reference.takeoff_time_s
        self._steps: dict[tuple[int, int, bool], tuple[np.ndarray, int]] = {}
        """Each step's values row (:data:`_STEP_VALUES`) and contact code (front + 2 rear) by
        ``(first, stop, clamped)`` sample range (module doc); it holds only the ranges this
        jump's solves cut, a few per sample at one MPC rate."""
        self._contacts: dict[tuple[int, int], np.ndarray] = {}
        """A horizon's ``contact`` (N, 2) by ``(N, contact_code)``: a jump's horizons share a
        few dozen schedules."""
        self._range_base = n + 1
        """``first * base + stop``: a sample range as one int (keys the GC does not track)."""
        self._prepared_rows: dict[int, int] = {}
        """:meth:`prepare_steps`' rows of ``_prepared_values`` and ``_prepared_codes`` by range."""
        self._prepared_values = np.empty((0, _STEP_VALUES))
        self._prepared_codes: list[int] = []
        if step_s is not None:
            self.prepare_steps(step_s)

    def state_at(self, time_s: float) -> np.ndarray:
        """Return the SRB state reference (7,) at ``time_s``, linear between samples."""
        return self.states_at([time_s])[0]

    def states_at(self, times_s: list[float]) -> np.ndarray:
        """Return the SRB state references (K, 7) at ``times_s`` (K), linear between samples."""
        _, below, weights = self._sample_positions(times_s)
        return self._interpolated(below, weights)

    def _sample_positions(
        self, times_s: list[float]
    ) -> tuple[list[int], list[int], list[tuple[float, float]]]:
        """Return, per time (held at the ends), the nearest sample, the sample below, weights.

        The weights ``(1 - w, w)`` are those of the sample below and the next one.
        """
        last = self._last
        last_s = float(last)
        t_first, sample_step = self._t_first, self.sample_step_s
        nearest, below, weights = [], [], []
        for time_s in times_s:
            position = (time_s - t_first) / sample_step
            sample = round(position)
            nearest.append(0 if sample < 0 else last if sample > last else sample)
            if position < 0.0:
                position = 0.0
            elif position > last_s:
                position = last_s
            i = int(position)
            if i >= last:
                i = last - 1
            fraction = position - i
            below.append(i)
            weights.append((1.0 - fraction, fraction))
        return nearest, below, weights

    def _interpolated(
        self, below: list[int], weights: list[tuple[float, float]]
    ) -> np.ndarray:
        """Return the states (K, 7) ``(1 - w) x[below] + w x[below + 1]``."""
        return (np.array(weights)[:, :, np.newaxis] * self._neighbours[below]).sum(axis=1)

    def check_time(self, time_s: float) -> float:
        """Return ``time_s`` as a float if it lies within the reference, else raise.

        Raises:
            HorizonError: a non-finite time or one outside ``[t[0], t[-1]]``.
        """
        value = float(time_s)
        if not math.isfinite(value) or not (
            self._t_first - TIME_TOLERANCE_S <= value <= self._t_last + TIME_TOLERANCE_S
        ):
            raise HorizonError(
                f"time_in_reference_s {time_s} is outside the reference [{self._t_first}, "
                f"{self._t_last}] s"
            )
        return value

    def horizon(self, t0_s: float, dt_s: float, num_steps: int) -> Horizon:
        """Return the horizon of ``num_steps`` steps of ``dt_s`` from ``t0_s`` (module doc).

        Raises:
            HorizonError: ``t0_s`` outside the reference, ``dt_s`` <= 0 or ``num_steps`` < 1.
        """
        t0 = self.check_time(t0_s)
        dt = float(dt_s)
        if not (math.isfinite(dt) and dt > 0.0) or num_steps < 1:
            raise HorizonError(f"need dt_s > 0 and num_steps >= 1, got {dt_s}, {num_steps}")
        boundaries = [t0 + dt * k for k in range(num_steps + 1)]
        takeoff = self._takeoff_s
        clamp = takeoff is not None and t0 < takeoff - TIME_TOLERANCE_S
        full_steps = num_steps
        if clamp:
            full_steps = sum(b <= takeoff for b in boundaries[1:])
            boundaries = [takeoff if b > takeoff else b for b in boundaries]
        t_first, sample_step, last = self._t_first, self.sample_step_s, self._last
        # each boundary's nearest sample (as _sample_positions', for all of them); the loops
        # below are comprehensions: a solve's Python bookkeeping, without per-item calls
        sample = [0 if nearest < 0 else last if nearest > last else nearest
                  for nearest in [round((b - t_first) / sample_step) for b in boundaries]]
        durations = [after - before for before, after in itertools.pairwise(boundaries)]
        clamped = [clamp and duration <= TIME_TOLERANCE_S for duration in durations]
        if clamp:
            durations = [0.0 if c else d for d, c in zip(durations, clamped, strict=True)]
        end = last + 1
        stops = [first + 1 if c else after if after > first else first + 1
                 for first, after, c in zip(sample[:-1], sample[1:], clamped, strict=True)]
        cached = self._steps
        steps = [cached.get(key) or self._step(*key) for key in zip(
            sample[:-1], [stop if stop < end else end for stop in stops], clamped, strict=True)]
        rows = [row for row, _ in steps]
        contact_code = 0
        for _, code in steps:
            contact_code = 4 * contact_code + code
        _, (below,), ((w_below, w_above),) = self._sample_positions(boundaries[:1])
        states = self._state_values
        values = np.array(rows)
        values.setflags(write=False)  # (the flags attribute: twice the cost)
        contact = self._contacts.get((num_steps, contact_code))
        if contact is None:
            contact = values[:, _CONTACT] != 0.0
            contact.flags.writeable = False
            self._contacts[num_steps, contact_code] = contact
        return Horizon(
            step_durations_s=np.array(durations),
            step_s=dt,
            full_steps=full_steps,
            contact_code=contact_code,
            x_start=np.array([  # _interpolated's first row, its operations in plain floats
                low * w_below + high * w_above
                for low, high in zip(states[below * STATE_SIZE : (below + 1) * STATE_SIZE],
                                     states[(below + 1) * STATE_SIZE : (below + 2) * STATE_SIZE],
                                     strict=True)]),
            step_values=values,
            boundary_states=(self, boundaries),
            clamped=clamped,
            contact=contact,
        )

    def _step(self, first: int, stop: int, clamped: bool) -> tuple[np.ndarray, int]:
        """Return (and keep) the values row and contact code of samples ``[first, stop)``."""
        prepared = None if clamped else self._prepared_rows.get(first * self._range_base + stop)
        if prepared is not None:
            step = self._steps[first, stop, clamped] = (
                self._prepared_values[prepared], self._prepared_codes[prepared])
            return step
        middle = (first + stop - 1) // 2
        lever_arms = self._lever_arms[middle][:]
        contact = [0.0, 0.0]
        values = np.empty(_STEP_VALUES)
        if clamped:
            values[_MEANS] = 0.0
        else:
            # the reduction numpy's mean does, over both arrays' rows at once
            np.divide(np.add.reduce(self._force_torque[first:stop], axis=0), stop - first,
                      out=values[_MEANS])
            for leg in range(2):
                before = self._contacts_before[leg][first]
                inside = self._contacts_before[leg][stop] - before
                if inside:
                    contact[leg] = 1.0
                    sample = self._contact_samples[leg][before + inside // 2]
                    own = slice(2 * leg, 2 * leg + 2)
                    lever_arms[own] = self._lever_arms[sample][own]
        inertia = self._inertias[middle]
        front, rear = contact
        gains = pitch_gains_of_lever_arms(*lever_arms, inertia)
        acting = (front, front, rear, rear)
        values[_MEANS.stop :] = (
            *lever_arms, inertia, *gains, *acting,
            *(gain if act else 0.0 for gain, act in zip(gains, acting, strict=True)),
        )
        values.flags.writeable = False
        step = self._steps[first, stop, clamped] = (values, int(front) + 2 * int(rear))
        return step

    def prepare_steps(self, step_s: float) -> None:
        """Compute at once the values rows of the sample ranges solves at ``step_s`` cut.

        Before the take-off, a full step covers ``floor(step_s / h)`` or ``ceil(step_s / h)``
        samples (``h`` the sample step) from any sample, and the step reaching the take-off
        any range that ends at its sample: the rows a solve would otherwise compute one by one
        (about one new range a solve, ~10 us each; ten at a jump's first solve). Computed here
        in one vectorized pass with :meth:`_step`'s operations in its order (bit-identical
        rows: the means' sums from +0.0, row by row, as numpy's reduction does), they leave
        a solve a look-up. They are kept as one array with int keys, not an object per range:
        a thousand long-lived tuples a table make the garbage collector's full passes (~15 ms)
        come more often. Other ranges (after the take-off, a clamped step) stay on demand.

        Raises:
            HorizonError: ``step_s`` not finite and > 0.
        """
        step = float(step_s)
        if not (math.isfinite(step) and step > 0.0):
            raise HorizonError(f"step_s must be finite and > 0, got {step_s}")
        end = self._last + 1
        takeoff_s = self._takeoff_s
        before_takeoff = (end if takeoff_s is None  # the take-off's nearest sample
                          else self._sample_positions([takeoff_s])[0][0])
        samples_per_step = step / self.sample_step_s
        if not math.isfinite(samples_per_step):
            raise HorizonError(f"step_s {step_s} is too long for the sample step")
        lengths = sorted({max(math.floor(samples_per_step), 1), math.ceil(samples_per_step)})
        first, stop = [], []
        for length in lengths:  # full steps from every sample before the take-off
            starts = range(0, max(before_takeoff, 0))
            first += starts
            stop += (min(start + length, end) for start in starts)
        reaching = range(max(before_takeoff - lengths[-1], 0), before_takeoff)
        first += reaching  # the steps that end at the take-off's sample
        stop += [before_takeoff] * len(reaching)
        ranges = dict.fromkeys(zip(first, stop, strict=True))  # unique, in order
        first_a = np.array([f for f, _ in ranges], dtype=np.intp)
        stop_a = np.array([e for _, e in ranges], dtype=np.intp)
        count = stop_a - first_a
        keep = count > 0
        first_a, stop_a, count = first_a[keep], stop_a[keep], count[keep]
        sums = np.zeros((len(first_a), self._force_torque.shape[1]))  # +0.0, as a reduction
        for offset in range(int(count.max(initial=1))):
            inside = (offset < count)[:, np.newaxis]
            np.add(sums, self._force_torque[np.minimum(first_a + offset, self._last)],
                   out=sums, where=inside)
        means = sums / count[:, np.newaxis]
        middle = (first_a + stop_a - 1) // 2
        all_lever_arms = self.r_world_m.reshape(len(self.r_world_m), -1)  # _lever_arms'
        lever_arms = all_lever_arms[middle]
        contact = np.zeros((len(first_a), 2))
        for leg in range(2):
            contacts_before = np.array(self._contacts_before[leg])
            before = contacts_before[first_a]
            inside = contacts_before[stop_a] - before
            touching = inside > 0
            contact[touching, leg] = 1.0
            samples = np.array(self._contact_samples[leg], dtype=np.intp)
            at = samples[(before + inside // 2)[touching]]
            own = slice(2 * leg, 2 * leg + 2)
            lever_arms[touching, own] = all_lever_arms[at, own]
        inertia = self.inertia_kg_m2[middle]
        gains = np.stack((lever_arms[:, 1] / inertia, -lever_arms[:, 0] / inertia,
                          lever_arms[:, 3] / inertia, -lever_arms[:, 2] / inertia), axis=1)
        acting = contact[:, [0, 0, 1, 1]]
        values = np.concatenate((means, lever_arms, inertia[:, np.newaxis], gains, acting,
                                 np.where(acting != 0.0, gains, 0.0)), axis=1)
        values.flags.writeable = False
        self._prepared_values = values
        self._prepared_codes = (contact[:, 0] + 2.0 * contact[:, 1]).astype(int).tolist()
        self._prepared_rows = dict(zip((first_a * self._range_base + stop_a).tolist(),
                                       range(len(first_a)), strict=True))
