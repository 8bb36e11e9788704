"""The gait library: a directory of gait files, checked for mutual compatibility, and eq. (3).

Interpolation (paper eq. 3): for ``D`` in ``[D_i, D_i+1]`` the reference is
``Q(D) = (1 - gamma) Q_i + gamma Q_i+1`` with ``gamma = (D - D_i) / (D_i+1 - D_i)``, applied
sample by sample to ``q``, ``dq``, ``tau`` and ``f`` (every gait of a kind shares its sample
times and contact schedule, so ``t`` and ``contact`` are common). Box limits (joint ranges,
speeds, torques, normal force) and the friction cone are convex, so an interpolated gait keeps
them.

Policy for a distance outside the library's range: :meth:`GaitLibrary.interpolate` raises
:class:`DistanceOutOfRangeError`; the planner then publishes no reference for that jump, so the
robot stops safely (standing) on the stone it is on. Extrapolation is never attempted.
"""

from __future__ import annotations

import copy
import itertools
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from a1_robot.interfaces import JUMP_REFERENCE_KINDS
from a1_robot.planar_model import PlanarModel
from jump_planner.gait_file import (
    Gait,
    GaitFileError,
    GroundForceLimits,
    load_gait,
    project_force_limits,
)

_KIND_ALTERNATIVES = "|".join(re.escape(kind) for kind in JUMP_REFERENCE_KINDS)
GAIT_FILE_PATTERN = re.compile(rf"^({_KIND_ALTERNATIVES})_D(\d+\.\d{{2}})\.npz$")
"""File names of a library: ``<kind>_D<distance with 2 decimals>.npz``."""
DISTANCE_TOLERANCE_M = 1e-9
BOUNDARY_STATE_TOLERANCE = 1e-5
"""Joint between kinds (m, rad, m/s, rad/s): a start ends, and a stop begins, at the periodic
cycle's touchdown state through equality constraints that IPOPT satisfies to the
``constr_viol_tol`` of ``config/trajopt.yaml``. A fixed bound, not read from the gaits' meta (a
file cannot loosen it); it must leave margin over that ``constr_viol_tol`` for rounding, which
``test_gait_library`` checks (at least ten times it)."""
BOUNDARY_TOLERANCE_MARGIN = 10.0
"""Minimum ratio of :data:`BOUNDARY_STATE_TOLERANCE` to the settings' ``constr_viol_tol``."""
SHARED_META_KEYS = ("model_digest", "settings", "knot_step_s", "sample_step_s", "foot_span_m",
                    "friction_coefficient", "normal_force_max_n")
"""Meta every gait of a library shares, whatever its kind (same model, same optimizer)."""


def gait_file_name(kind: str, distance_m: float) -> str:
    """Return the library file name of a gait, e.g. ``periodic_D0.60.npz``."""
    return f"{kind}_D{distance_m:.2f}.npz"


class GaitLibraryError(ValueError):
    """The library lacks a kind or its gaits are incompatible (names the files)."""


class DistanceOutOfRangeError(ValueError):
    """A jump distance outside the library's range: stop on the current stone."""

    def __init__(self, distance_m: float, range_m: tuple[float, float], kind: str) -> None:
        super().__init__(
            f"D = {distance_m:.3f} m is outside the {kind} library range "
            f"[{range_m[0]:.2f}, {range_m[1]:.2f}] m: no reference (stop on the current stone)"
        )
        self.distance_m = distance_m
        self.range_m = range_m


@dataclass
class GaitLibrary:
    """Gaits by kind, each list sorted by distance and mutually compatible."""

    gaits: dict[str, list[Gait]]
    directory: Path | None = None

    @classmethod
    def load(
        cls,
        directory: str | Path,
        model: PlanarModel | None = None,
        limits: GroundForceLimits | None = None,
        required_kinds: Iterable[str] = JUMP_REFERENCE_KINDS,
    ) -> GaitLibrary:
        """Load every ``<kind>_D<d>.npz`` of ``directory`` and check them.

        Args:
            directory: the library.
            model: the planar model the gaits must have been made with (``None``: nominal).
            limits: ground force limits each gait is checked against (``None``: the project's,
                ``config/trajopt.yaml``).
            required_kinds: kinds that must be present (default all three: a run needs a
                start, cycles and a stop).

        Raises:
            GaitLibraryError: no such directory, a required kind missing, a file name that
                does not match its content, duplicate distances, gaits of one kind that differ
                in sample times, contact schedule or phases, gaits that differ in model or
                settings, start/stop gaits for other distances than the periodic ones, or a
                start (stop) that does not end (begin) at its periodic gait's touchdown state.
            GaitFileError: a file violating the contract (see :func:`load_gait`).
        """
        directory = Path(directory)
        if not directory.is_dir():
            raise GaitLibraryError(f"{directory}: no such gait directory")
        model = PlanarModel() if model is None else model
        limits = project_force_limits() if limits is None else limits
        paths = sorted(directory.glob("*.npz"))
        gaits: list[Gait] = []
        for path in paths:
            match = GAIT_FILE_PATTERN.match(path.name)
            if match is None:
                raise GaitLibraryError(f"{path}: not a gait file name (<kind>_D<distance>.npz, "
                                       f"kind in {JUMP_REFERENCE_KINDS})")
            gait = load_gait(path, model, limits)
            if gait.kind != match.group(1) or abs(gait.distance_m - float(match.group(2))) > 5e-3:
                raise GaitLibraryError(
                    f"{path}: holds a {gait.kind} gait of D = {gait.distance_m} m, "
                    "not what its name says"
                )
            gaits.append(gait)
        return cls.from_gaits(gaits, directory, required_kinds)

    @classmethod
    def from_gaits(
        cls,
        gaits: Iterable[Gait],
        directory: Path | None = None,
        required_kinds: Iterable[str] = JUMP_REFERENCE_KINDS,
    ) -> GaitLibrary:
        """Group, sort and check gaits (see :meth:`load` for what raises)."""
        by_kind: dict[str, list[Gait]] = {}
        for gait in gaits:
            by_kind.setdefault(gait.kind, []).append(gait)
        where = str(directory) if directory is not None else "<in memory>"
        required = tuple(required_kinds)
        unknown = sorted(set(required) - set(JUMP_REFERENCE_KINDS))
        if unknown:
            raise GaitLibraryError(
                f"{where}: unknown required kinds {unknown}; known: {JUMP_REFERENCE_KINDS}")
        needed = list(dict.fromkeys(("periodic", *required)))
        missing = [k for k in needed if k not in by_kind]
        if missing:
            raise GaitLibraryError(
                f"{where}: no {missing[0]} gait (missing kinds {missing}; has "
                f"{sorted(by_kind)}, needs {needed})"
            )
        for kind, items in by_kind.items():
            items.sort(key=lambda g: g.distance_m)
            _check_compatible(kind, items)
        periodic = by_kind["periodic"]
        distances = [g.distance_m for g in periodic]
        for kind in ("start", "stop"):
            if kind in by_kind:
                theirs = [g.distance_m for g in by_kind[kind]]
                if len(theirs) != len(distances) or not np.allclose(
                    theirs, distances, atol=DISTANCE_TOLERANCE_M
                ):
                    raise GaitLibraryError(
                        f"{where}: {kind} gaits are for D = {theirs}, periodic for {distances}"
                    )
                _check_same_source(periodic[0], by_kind[kind][0])
                for cycle, gait in zip(periodic, by_kind[kind], strict=True):
                    _check_joins_the_cycle(cycle, gait)
        return cls(gaits=by_kind, directory=directory)

    def kinds(self) -> tuple[str, ...]:
        """The kinds present (``periodic`` always), in ``JUMP_REFERENCE_KINDS`` order."""
        return tuple(k for k in JUMP_REFERENCE_KINDS if k in self.gaits)

    def distances_m(self, kind: str = "periodic") -> tuple[float, ...]:
        """The library's distances of ``kind``, increasing."""
        return tuple(g.distance_m for g in self._of_kind(kind))

    def range_m(self, kind: str = "periodic") -> tuple[float, float]:
        """``(D_min, D_max)`` of ``kind``."""
        distances = self.distances_m(kind)
        return distances[0], distances[-1]

    def covers(self, distance_m: float, kind: str = "periodic") -> bool:
        """Whether ``distance_m`` is within the range of ``kind``."""
        low, high = self.range_m(kind)
        return low - DISTANCE_TOLERANCE_M <= distance_m <= high + DISTANCE_TOLERANCE_M

    def interpolate(self, distance_m: float, kind: str = "periodic") -> Gait:
        """Return the gait of eq. (3) for ``distance_m``.

        Raises:
            DistanceOutOfRangeError: ``distance_m`` outside the library's range of ``kind``.
            GaitLibraryError: no gait of ``kind``.
        """
        gaits = self._of_kind(kind)
        if not np.isfinite(distance_m) or not self.covers(distance_m, kind):
            raise DistanceOutOfRangeError(float(distance_m), self.range_m(kind), kind)
        distances = np.array([g.distance_m for g in gaits])
        if len(gaits) == 1:
            return copy.deepcopy(gaits[0])
        i = int(np.clip(np.searchsorted(distances, distance_m, side="right") - 1, 0,
                        len(gaits) - 2))
        low, high = gaits[i], gaits[i + 1]
        gamma = float(np.clip((distance_m - low.distance_m) / (high.distance_m - low.distance_m),
                              0.0, 1.0))

        def mix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return (1.0 - gamma) * a + gamma * b

        meta = copy.deepcopy(low.meta)
        meta["distance_m"] = float(distance_m)
        meta["interpolated_between_m"] = [low.distance_m, high.distance_m]
        meta["gamma"] = gamma
        return Gait(
            t=low.t.copy(),
            q=mix(low.q, high.q),
            dq=mix(low.dq, high.dq),
            tau=mix(low.tau, high.tau),
            f=mix(low.f, high.f),
            contact=low.contact.copy(),
            distance_m=float(distance_m),
            meta=meta,
        )

    def _of_kind(self, kind: str) -> list[Gait]:
        if kind not in self.gaits:
            raise GaitLibraryError(f"the library has no {kind} gaits (has {self.kinds()})")
        return self.gaits[kind]


def _name(gait: Gait) -> str:
    if gait.path is not None:
        return str(gait.path)
    return f"<in memory {gait.kind} D = {gait.distance_m} m>"


def _check_same_source(cycle: Gait, gait: Gait) -> None:
    """Same model digest and optimizer settings (and what follows from them) across kinds."""
    for key in SHARED_META_KEYS:
        if gait.meta.get(key) != cycle.meta.get(key):
            raise GaitLibraryError(
                f"{_name(gait)}: incompatible with {_name(cycle)}: different meta '{key}' "
                "(every kind must come from the same model and settings)"
            )


def _check_joins_the_cycle(cycle: Gait, gait: Gait) -> None:
    """A start ends at the cycle's touchdown state ``D`` ahead; a stop begins at it."""
    touchdown_q = cycle.q[0].copy()
    touchdown_v = cycle.dq[0]
    if gait.kind == "start":
        touchdown_q[0] += cycle.distance_m
        q, v, which = gait.q[-1], gait.dq[-1], "ends"
    else:
        q, v, which = gait.q[0], gait.dq[0], "begins"
    for name, got, want in (("q", q, touchdown_q), ("dq", v, touchdown_v)):
        error = np.abs(got - want)
        if np.max(error) > BOUNDARY_STATE_TOLERANCE:
            j = int(np.argmax(error))
            raise GaitLibraryError(
                f"{_name(gait)}: {which} {error[j]:.2e} away from the touchdown state of "
                f"{_name(cycle)} in {name}[{j}] (tolerance {BOUNDARY_STATE_TOLERANCE:.0e}): "
                "regenerate the library"
            )


def _check_compatible(kind: str, gaits: list[Gait]) -> None:
    reference = gaits[0]

    def fail(gait: Gait, problem: str) -> GaitLibraryError:
        return GaitLibraryError(
            f"{gait.path or '<in memory>'}: incompatible with {reference.path or '<in memory>'} "
            f"({kind}): {problem}"
        )

    for prev, gait in itertools.pairwise(gaits):
        if gait.distance_m - prev.distance_m < DISTANCE_TOLERANCE_M:
            raise fail(gait, f"duplicate distance {gait.distance_m} m")
    for gait in gaits[1:]:
        if gait.num_samples != reference.num_samples:
            raise fail(gait, f"{gait.num_samples} samples, not {reference.num_samples}")
        if np.max(np.abs(gait.t - reference.t)) > 1e-9:
            raise fail(gait, "different sample times")
        if not np.array_equal(gait.contact, reference.contact):
            raise fail(gait, "different contact schedule")
        for key in ("phases", *SHARED_META_KEYS):
            if gait.meta.get(key) != reference.meta.get(key):
                raise fail(gait, f"different meta '{key}'")


__all__ = [
    "BOUNDARY_STATE_TOLERANCE",
    "DistanceOutOfRangeError",
    "GaitFileError",
    "GaitLibrary",
    "GaitLibraryError",
    "gait_file_name",
]
