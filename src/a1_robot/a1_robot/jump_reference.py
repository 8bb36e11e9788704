"""One jump reference: what travels on ``/jump/reference``, validated once, and its encoding.

A run is a chain of jump references (``start``, ``periodic`` ..., ``stop``): each is a gait of
the library placed on the course by the planner (:meth:`jump_planner.gait_file.Gait.placed`).
:class:`JumpReference` is that content for every node and tool: the planner builds it,
:meth:`JumpReference.encode` puts it on the wire and :meth:`JumpReference.decode` reads it back
(pd_node, mpc_node, sim_node's judge, the harness, the headless recorder, a bag's readers and
the replay). Its construction checks everything a consumer relies on and raises
:class:`JumpReferenceError` naming the field, so no consumer checks it again; the timings every
consumer derives from the contacts (sample step, take-off) are computed there too.

The message's layout (header keys, channel names and their order) is
:mod:`a1_robot.interfaces`' (:data:`~a1_robot.interfaces.JUMP_REFERENCE_HEADER`,
:data:`~a1_robot.interfaces.JUMP_REFERENCE_CHANNELS`); recorded bags depend on it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from a1_robot.interfaces import (
    CHANNEL_LABEL_PREFIX,
    HEADER_LABEL_PREFIX,
    JUMP_REFERENCE_CHANNELS,
    JUMP_REFERENCE_HEADER,
    JUMP_REFERENCE_KINDS,
    JUMP_REFERENCE_SAMPLE_LABEL,
    ArrayLayoutError,
    MultiArrayDim,
)

SAMPLE_TOLERANCE_S = 1e-9
"""Slack on the first sample's time (0) and on the uniformity of the step."""
PLANAR_COORDINATES = 7
"""``q`` and ``dq`` columns: ``x, z, pitch``, front thigh, calf, rear thigh, calf."""
PAIR_MOTORS = 4
"""``tau`` columns: front thigh, front calf, rear thigh, rear calf (each motor of a pair)."""
PAIR_FORCES = 4
"""``f`` columns: ``[front fx, fz, rear fx, fz]`` (pair totals, world frame)."""
PAIRS = 2
"""``contact`` columns: front, rear."""

_BLOCKS = (("t", 1), ("q", PLANAR_COORDINATES), ("dq", PLANAR_COORDINATES), ("tau", PAIR_MOTORS),
           ("f", PAIR_FORCES), ("contact", PAIRS))
"""The sample fields in :data:`JUMP_REFERENCE_CHANNELS`' order, with their widths."""


def _sample_columns() -> dict[str, slice]:
    """Each sample field's columns; checks the fields tile the layout's channels in order."""
    columns, start = {}, 0
    for name, width in _BLOCKS:
        columns[name] = slice(start, start + width)
        start += width
    firsts = [JUMP_REFERENCE_CHANNELS.channels[c.start] for c in columns.values()]
    if start != JUMP_REFERENCE_CHANNELS.size or firsts != [
            "t_s", "x_m", "vx_m_s", "tau_front_thigh_nm", "f_front_x_n", "contact_front"]:
        raise ImportError(f"jump reference fields {_BLOCKS} do not tile the channels "
                          f"{JUMP_REFERENCE_CHANNELS.channels}")
    return columns


_COLUMNS = _sample_columns()
_SAMPLE_DIM_LABEL = (f"{JUMP_REFERENCE_SAMPLE_LABEL}|{HEADER_LABEL_PREFIX}"
                     f"{','.join(JUMP_REFERENCE_HEADER.channels)}")
"""``dims[0].label`` of a ``/jump/reference`` message: its samples, and the header's names."""


class JumpReferenceError(ArrayLayoutError):
    """A malformed jump reference or ``/jump/reference`` message; the message names the field."""


_Coordinates = TypeVar("_Coordinates", list[float], np.ndarray)


def in_reference_frame(q: _Coordinates, support_z_m: float) -> _Coordinates:
    """Return a copy of the (7,) planar ``q`` with ``z`` over the support its reference started on.

    A reference's ``z`` is planned over its start stone, whose height the controllers do not
    know: the controller and the MPC compare it with ``z - support_z_m`` (the measured support
    height, :class:`joint_pd_bridge.reference_tracker.ActiveReference`), the reference's frame.
    """
    shifted = q.copy()
    shifted[1] -= support_z_m
    return shifted


def _checked(name: str, value: object, width: int | None, samples: int | None,
             dtype: type) -> np.ndarray:
    """Return ``value`` as a read-only copy of shape ``(samples, width)`` (or ``(samples,)``)."""
    array = np.asarray(value)
    shape = (samples,) if width is None else (samples, width)
    if array.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(array.shape, shape, strict=True)):
        wanted = tuple("N" if s is None else s for s in shape)
        raise JumpReferenceError(f"reference {name} must have shape {wanted}, got {array.shape}")
    if dtype is bool:
        if array.dtype != np.bool_:
            raise JumpReferenceError(f"reference {name} must be boolean, got dtype {array.dtype}")
        array = array.copy()
    else:
        try:
            array = array.astype(np.float64)  # a copy, also of a float64 array
        except (TypeError, ValueError) as error:
            raise JumpReferenceError(f"reference {name} is not numeric: {error}") from error
        if not np.all(np.isfinite(array)):
            bad = np.argwhere(~np.isfinite(array))[0].tolist()
            raise JumpReferenceError(f"reference {name} has a non-finite value at index {bad}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class JumpReference:
    """One jump reference, as ``/jump/reference`` carries it (world x, planned z; SI units).

    Header:
        jump_index: the stone it starts on (0 = the course's first; a periodic reference ``i``
            runs from the touchdown on stone ``i`` to the touchdown on ``i + 1``; a stop ``i``
            ends standing on stone ``i``).
        kind: one of :data:`~a1_robot.interfaces.JUMP_REFERENCE_KINDS`.
        distance_m: the jump's D (for a stop, the D of the jump that landed).
        start_time_s: ROS time at which its ``t = 0`` is planned (only the run's first
            reference's is followed: later ones start at the measured touchdown).

    Samples (N >= 2; arrays read-only, copies of what was given):
        t: (N,) times from 0, uniform step.
        q: (N, 7) planar coordinates ``[x, z, pitch, front thigh, front calf, rear thigh,
            rear calf]``, ``x`` on the course; dq: (N, 7) their rates.
        tau: (N, 4) per-motor torques (each motor of a pair), N m.
        f: (N, 4) ground force per pair ``[front fx, fz, rear fx, fz]`` (world frame, N).
        contact: (N, 2) bool ``[front, rear]``.

    Derived at construction:
        sample_step_s: the step of ``t``.
        takeoff_index: the first flight sample after the last contact, ``None`` when the
            reference ends in contact or has none (a stop): its take-off.
        takeoff_time_s: that sample's time, or ``None``.

    Raises:
        JumpReferenceError: a kind not in the list, a jump index that is not an integer, a
            non-finite distance or start time, a sample array of the wrong shape or dtype or
            with a non-finite value, fewer than 2 samples, ``t`` not from 0 in uniform steps.
    """

    jump_index: int
    kind: str
    distance_m: float
    start_time_s: float
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    contact: np.ndarray
    sample_step_s: float = field(init=False)
    takeoff_index: int | None = field(init=False)
    takeoff_time_s: float | None = field(init=False)

    def __post_init__(self) -> None:
        if self.kind not in JUMP_REFERENCE_KINDS:
            raise JumpReferenceError(f"reference kind {self.kind!r} not in {JUMP_REFERENCE_KINDS}")
        if isinstance(self.jump_index, bool) or not isinstance(self.jump_index, int | np.integer):
            raise JumpReferenceError(f"reference jump_index must be an integer, got "
                                     f"{self.jump_index!r}")
        for name in ("distance_m", "start_time_s"):
            value = getattr(self, name)
            if not (isinstance(value, float | int | np.floating | np.integer)
                    and math.isfinite(value)):
                raise JumpReferenceError(f"reference {name} must be a finite number, got {value!r}")
        set_field = functools.partial(object.__setattr__, self)
        set_field("jump_index", int(self.jump_index))
        set_field("distance_m", float(self.distance_m))
        set_field("start_time_s", float(self.start_time_s))
        t = _checked("t", self.t, None, None, float)
        n = len(t)
        if n < 2:
            raise JumpReferenceError(f"reference t needs at least 2 samples, got {n}")
        set_field("t", t)
        for name, width in (("q", PLANAR_COORDINATES), ("dq", PLANAR_COORDINATES),
                            ("tau", PAIR_MOTORS), ("f", PAIR_FORCES)):
            set_field(name, _checked(name, getattr(self, name), width, n, float))
        set_field("contact", _checked("contact", self.contact, PAIRS, n, bool))
        steps = np.diff(t)
        step = float(steps[0])
        if abs(float(t[0])) > SAMPLE_TOLERANCE_S or step <= 0 or np.max(
                np.abs(steps - step)) > SAMPLE_TOLERANCE_S:
            raise JumpReferenceError("reference t must start at 0 and increase with a uniform "
                                     "step")
        set_field("sample_step_s", step)
        contact_samples = np.flatnonzero(self.contact.any(axis=1))
        takeoff = None
        if len(contact_samples) and contact_samples[-1] < n - 1:
            takeoff = int(contact_samples[-1]) + 1
        set_field("takeoff_index", takeoff)
        set_field("takeoff_time_s", None if takeoff is None else float(t[takeoff]))

    @property
    def key(self) -> tuple[int, str]:
        """``(jump_index, kind)``: which reference of the run it is (the tracker state's too)."""
        return self.jump_index, self.kind

    @property
    def duration_s(self) -> float:
        """Time of the last sample."""
        return float(self.t[-1])

    def sample_index(self, time_s: float) -> int:
        """Return the sample at ``time_s`` (nearest, clamped to the reference)."""
        index = round(time_s / self.sample_step_s)
        return min(max(index, 0), len(self.t) - 1)

    @functools.cached_property
    def time_to_touchdown_s(self) -> np.ndarray:
        """(N, 2) read-only: per sample and pair, how long until the reference puts it down.

        0 where it is down; past the pair's last contact, the time to the reference's end plus
        the pair's landing lag in this reference (the rear lands after the front), the next
        reference's landing being alike. Computed on first use: only a controller whose swing
        targets need it pays for it.
        """
        t, out = self.t, np.empty(self.contact.shape)
        for pair in range(PAIRS):
            down = self.contact[:, pair]
            first = np.flatnonzero(down)
            landing_lag = float(t[first[0]]) if len(first) else 0.0
            # the next contact sample's time at or after each sample (a reverse running minimum)
            next_down = np.minimum.accumulate(np.where(down, t, np.inf)[::-1])[::-1]
            next_down[np.isinf(next_down)] = self.duration_s + landing_lag
            out[:, pair] = next_down - t
        out.flags.writeable = False
        return out

    def samples(self) -> np.ndarray:
        """Return the (N, 25) sample matrix, columns :data:`JUMP_REFERENCE_CHANNELS`."""
        return np.column_stack((self.t, self.q, self.dq, self.tau, self.f,
                                self.contact.astype(np.float64)))

    def encode(self) -> tuple[list[MultiArrayDim], int, np.ndarray]:
        """Return ``(dims, data_offset, data)`` of its ``/jump/reference`` Float64MultiArray.

        ``data = [header values..., samples row-major]``, ``data_offset`` the header's size;
        ``dims[0]`` (label ``"sample|header:<names>"``) spans the samples, ``dims[1]`` (label
        ``"channel:<names>"``) the channels, so the message names every number it carries.
        """
        samples = self.samples()
        header = {"jump_index": float(self.jump_index), "distance_m": self.distance_m,
                  "start_time_s": self.start_time_s,
                  "kind": float(JUMP_REFERENCE_KINDS.index(self.kind))}
        head = np.array([header[name] for name in JUMP_REFERENCE_HEADER.channels])
        channels = JUMP_REFERENCE_CHANNELS.size
        dims = [
            MultiArrayDim(_SAMPLE_DIM_LABEL, samples.shape[0], samples.size),
            MultiArrayDim(JUMP_REFERENCE_CHANNELS.label, channels, channels),
        ]
        return dims, len(head), np.concatenate((head, samples.ravel()))

    @classmethod
    def decode(cls, dims: list[MultiArrayDim], data_offset: int,
               data: np.ndarray) -> JumpReference:
        """Inverse of :meth:`encode`: the reference a ``/jump/reference`` message carries.

        Raises:
            JumpReferenceError: labels, sizes, offset or data length not the layout's (a channel
                count other than the layout's is refused, not reshaped: the same numbers as
                other rows would be other samples); a kind or jump index in the header that is
                not a whole number (and a kind's index); a non-finite contact; whatever the
                construction refuses.
        """
        data = np.asarray(data, dtype=np.float64)
        if len(dims) != 2:
            raise JumpReferenceError(f"expected 2 dimensions, got {len(dims)}")
        sample_label, _, header_label = dims[0].label.partition("|")
        header_names = header_label.removeprefix(HEADER_LABEL_PREFIX)
        channel_names = dims[1].label.removeprefix(CHANNEL_LABEL_PREFIX)
        if sample_label != JUMP_REFERENCE_SAMPLE_LABEL:
            raise JumpReferenceError(f"dims[0] label {dims[0].label!r} does not begin with "
                                     f"{JUMP_REFERENCE_SAMPLE_LABEL + '|'!r}")
        if tuple(header_names.split(",")) != JUMP_REFERENCE_HEADER.channels:
            raise JumpReferenceError(f"header labels {header_names.split(',')} are not this "
                                     "layout's")
        if tuple(channel_names.split(",")) != JUMP_REFERENCE_CHANNELS.channels:
            raise JumpReferenceError(f"channel labels {channel_names.split(',')} are not this "
                                     "layout's")
        num, channels = dims[0].size, dims[1].size
        if channels != JUMP_REFERENCE_CHANNELS.size:
            raise JumpReferenceError(f"dims[1] size {channels} is not the layout's "
                                     f"{JUMP_REFERENCE_CHANNELS.size} channels")
        if num < 0:
            raise JumpReferenceError(f"dims[0] size {num} is not a number of samples")
        if data_offset != JUMP_REFERENCE_HEADER.size or len(data) != data_offset + num * channels:
            raise JumpReferenceError(
                f"data length {len(data)} / offset {data_offset} do not match {num} x {channels}")
        header = dict(zip(JUMP_REFERENCE_HEADER.channels, data[:data_offset].tolist(),
                          strict=True))
        jump_index, kind = header["jump_index"], header["kind"]
        if not (math.isfinite(kind) and math.isfinite(jump_index)) or kind != int(kind) or not (
                0 <= int(kind) < len(JUMP_REFERENCE_KINDS)) or jump_index != int(jump_index):
            raise JumpReferenceError(
                f"header jump_index {jump_index} / kind {kind} names no jump reference")
        samples = data[data_offset:].reshape(num, channels)
        contact = samples[:, _COLUMNS["contact"]]
        if not np.all(np.isfinite(contact)):
            raise JumpReferenceError("reference contact has a non-finite value")
        return cls(
            int(jump_index), JUMP_REFERENCE_KINDS[int(kind)], header["distance_m"],
            header["start_time_s"],
            samples[:, 0], samples[:, _COLUMNS["q"]], samples[:, _COLUMNS["dq"]],
            samples[:, _COLUMNS["tau"]], samples[:, _COLUMNS["f"]], contact > 0.5,
        )

