"""One gait file (``.npz``, readable with numpy alone): the data, writing, loading, validation.

The contract is documented in ``gaits/README.md``; :data:`ARRAY_SHAPES` is its machine form.
Loading validates everything a controller relies on and raises :class:`GaitFileError` naming
the file and the problem; nothing here trusts the optimizer that wrote the file, nor the limits
the file claims for itself: joint ranges, speeds and torques come from the planar model (the
URDF), the ground force limits from the project's ``config/trajopt.yaml`` (``grf``).
"""

from __future__ import annotations

import json
import zipfile
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from a1_robot.interfaces import JUMP_REFERENCE_KINDS
from a1_robot.jump_reference import JumpReference
from a1_robot.planar_model import LEGS, PLANAR_JOINTS, PlanarModel
from a1_robot.yaml_checks import is_finite_number
from jump_planner.jump_problem import BASE_COORDINATES, FORCE_COMPONENTS, GROUND_FORCE_SIZE
from jump_planner.trajopt_settings import PHASE_CONTACTS, TrajoptSettings, load_trajopt_settings

FORMAT_VERSION = 1
ARRAY_SHAPES: dict[str, tuple[int | None, ...]] = {
    "t": (None,),
    "q": (None, PlanarModel.NQ),
    "dq": (None, PlanarModel.NQ),
    "tau": (None, PlanarModel.NU),
    "f": (None, GROUND_FORCE_SIZE),
    "contact": (None, len(LEGS)),
    "distance_m": (),
    "meta": (),
}
"""Every array of a gait file and its shape (``None`` = the number of samples N)."""

LIMIT_TOLERANCE = 1e-4
"""Slack on joint, speed and torque limits (relative units: rad, rad/s, N m) and friction."""
FORCE_TOLERANCE_N = 1e-3
TIME_TOLERANCE_S = 1e-9


class GaitFileError(ValueError):
    """A gait file is unreadable or violates the contract; the message names the file."""


@dataclass(frozen=True)
class GroundForceLimits:
    """The project's limits on the ground force of one leg pair (world frame).

    A gait is checked against these, never against the limits its own ``meta`` claims: a file
    claiming a looser friction cone or normal force bound than the project's is refused.

    Attributes:
        friction_coefficient: mu of the cone ``|fx| <= mu fz``.
        normal_force_min_n: lower bound of ``fz`` in contact.
        normal_force_max_n: upper bound of ``fz``.
    """

    friction_coefficient: float
    normal_force_min_n: float
    normal_force_max_n: float

    @classmethod
    def from_settings(cls, settings: TrajoptSettings) -> GroundForceLimits:
        """Return the limits of a trajopt settings (its ``grf`` section)."""
        return cls(
            friction_coefficient=settings.friction_coefficient,
            normal_force_min_n=settings.normal_force_min_n,
            normal_force_max_n=settings.normal_force_max_n,
        )


def project_force_limits() -> GroundForceLimits:
    """Return the project's limits: ``grf`` of ``config/trajopt.yaml`` (the settings loader).

    Raises:
        TrajoptSettingsError: the settings file is malformed.
    """
    return GroundForceLimits.from_settings(load_trajopt_settings())


@dataclass
class Gait:
    """One gait: samples at a fixed step (SI units, planar model coordinates).

    A library entry, in its own frame (``x`` from the start stone's front foothold); what is
    sent is the :class:`~a1_robot.jump_reference.JumpReference` it becomes once placed on the
    course (:meth:`placed`).

    Attributes:
        t: (N,) sample times from 0 (s).
        q: (N, 7) ``[x, z, pitch, front thigh, front calf, rear thigh, rear calf]``.
        dq: (N, 7) time derivatives of ``q``.
        tau: (N, 4) per-motor torques (each motor of a pair applies it), N m.
        f: (N, 4) total ground force on each pair, world frame, ``[front fx, fz, rear fx, fz]``.
        contact: (N, 2) bool ``[front, rear]``.
        distance_m: the jump distance ``D``.
        meta: solver status and time, settings, model digest, phases (see ``gaits/README.md``).
        path: the file it was loaded from, if any.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    contact: np.ndarray
    distance_m: float
    meta: dict[str, Any]
    path: Path | None = None

    @property
    def kind(self) -> str:
        """One of :data:`a1_robot.interfaces.JUMP_REFERENCE_KINDS`."""
        return str(self.meta["kind"])

    @property
    def num_samples(self) -> int:
        """N."""
        return len(self.t)

    @property
    def sample_step_s(self) -> float:
        """Time between samples."""
        return float(self.meta["sample_step_s"])

    @property
    def duration_s(self) -> float:
        """Time of the last sample."""
        return float(self.t[-1])

    def placed(self, jump_index: int, start_time_s: float, front_foothold_x_m: float, *,
               distance_m: float) -> JumpReference:
        """Return this gait as the jump reference from stone ``jump_index`` (what is sent).

        The gait's ``x`` is from its start stone's front foothold: shifted by that stone's
        ``front_foothold_x_m`` to the course's; ``z`` stays as planned (stone heights are unknown
        to the controllers). ``start_time_s``: when its ``t = 0`` is planned (ROS time).
        ``distance_m``: the header's D, the distance the planner measured on the course (a
        kind with one gait serves a D within the library's tolerance of the gait's own).

        Raises:
            JumpReferenceError: arrays a jump reference cannot carry.
        """
        q = self.q.copy()
        q[:, 0] += front_foothold_x_m
        return JumpReference(jump_index, self.kind, distance_m, start_time_s, self.t, q,
                             self.dq, self.tau, self.f, self.contact)


def save_gait(gait: Gait, path: str | Path) -> Path:
    """Write ``gait`` to ``path`` (a compressed ``.npz``); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        path,
        t=gait.t.astype(np.float64),
        q=gait.q.astype(np.float64),
        dq=gait.dq.astype(np.float64),
        tau=gait.tau.astype(np.float64),
        f=gait.f.astype(np.float64),
        contact=gait.contact.astype(bool),
        distance_m=np.float64(gait.distance_m),
        meta=np.array(json.dumps(gait.meta, sort_keys=True)),
    )
    return path


def load_gait(
    path: str | Path,
    model: PlanarModel | None = None,
    limits: GroundForceLimits | None = None,
) -> Gait:
    """Load and validate one gait file.

    Args:
        path: the ``.npz`` file.
        model: the planar model whose parameters the gait must have been made with (its
            digest is compared); ``None`` builds the nominal one.
        limits: the ground force limits to check against; ``None`` reads the project's
            (:func:`project_force_limits`).

    Raises:
        GaitFileError: an unreadable file (missing, truncated, corrupt, not an ``.npz``: "not a
            gait file" for any other file, text or empty),
            missing or extra arrays, wrong shapes or dtypes, non-finite values, non-uniform or
            non-monotonic time, a limit violated, a force without contact, a stale model
            digest or a malformed meta; the message names the file.
    """
    path = Path(path)
    arrays = _read_arrays(path)
    gait = _gait_from_arrays(path, arrays)
    validate_gait(gait, model if model is not None else PlanarModel(), limits)
    return gait


_READ_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error)
"""What numpy raises for a missing, truncated or corrupt file."""

_ZIP_MAGIC = b"PK"
"""How an ``.npz`` (a zip archive) begins."""


def _read_arrays(path: Path) -> dict[str, np.ndarray]:
    try:
        with open(path, "rb") as stream:
            head = stream.read(len(np.lib.format.MAGIC_PREFIX))
    except OSError as exc:
        raise GaitFileError(f"{path}: cannot read gait file: {exc}") from exc
    if head.startswith(np.lib.format.MAGIC_PREFIX):
        raise GaitFileError(f"{path}: not an .npz archive (a single .npy array)")
    if not head.startswith(_ZIP_MAGIC):
        # Else numpy would take it for a pickle and say that pickles are not allowed.
        raise GaitFileError(f"{path}: not a gait file (.npz archive expected)")
    try:
        data = np.load(path, allow_pickle=False)
    except _READ_ERRORS as exc:
        raise GaitFileError(f"{path}: cannot read gait file: {exc}") from exc
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise GaitFileError(f"{path}: not an .npz archive")
    try:
        with data:
            return {name: data[name] for name in data.files}
    except _READ_ERRORS as exc:
        raise GaitFileError(f"{path}: cannot read gait file: {exc}") from exc


def _gait_from_arrays(path: Path, arrays: dict[str, np.ndarray]) -> Gait:
    def fail(problem: str) -> GaitFileError:
        return GaitFileError(f"{path}: {problem}")

    missing = sorted(set(ARRAY_SHAPES) - set(arrays))
    extra = sorted(set(arrays) - set(ARRAY_SHAPES))
    if missing:
        raise fail(f"missing arrays {missing}")
    if extra:
        raise fail(f"unexpected arrays {extra}")
    num = arrays["t"].shape[0] if arrays["t"].ndim == 1 else -1
    if num < 2:
        raise fail(f"'t' must be a 1-D array of at least 2 samples, got shape {arrays['t'].shape}")
    for name, shape in ARRAY_SHAPES.items():
        expected = tuple(num if s is None else s for s in shape)
        if arrays[name].shape != expected:
            raise fail(f"'{name}' has shape {arrays[name].shape}, expected {expected}")
    if arrays["contact"].dtype != np.bool_:
        raise fail(f"'contact' must be bool, got {arrays['contact'].dtype}")
    for name in ("t", "q", "dq", "tau", "f", "distance_m"):
        if not np.issubdtype(arrays[name].dtype, np.floating):
            raise fail(f"'{name}' must be floating point, got {arrays[name].dtype}")
        if not np.all(np.isfinite(arrays[name])):
            bad = np.argwhere(~np.isfinite(np.atleast_1d(arrays[name])))[0]
            raise fail(f"'{name}' has a non-finite value at index {tuple(bad)}")
    if arrays["meta"].dtype.kind != "U":
        raise fail(f"'meta' must be a JSON string, got dtype {arrays['meta'].dtype}")
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError as exc:
        raise fail(f"'meta' is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise fail("'meta' must be a JSON object")
    return Gait(
        t=arrays["t"].astype(np.float64),
        q=arrays["q"].astype(np.float64),
        dq=arrays["dq"].astype(np.float64),
        tau=arrays["tau"].astype(np.float64),
        f=arrays["f"].astype(np.float64),
        contact=arrays["contact"],
        distance_m=float(arrays["distance_m"]),
        meta=meta,
        path=path,
    )


REQUIRED_META = (
    "format_version", "kind", "distance_m", "sample_step_s", "knot_step_s", "phases",
    "model_digest", "solver", "settings", "friction_coefficient", "normal_force_max_n",
)
PHASE_KEYS = ("name", "start_s", "duration_s", "first_sample", "front_contact", "rear_contact")
"""Keys of each entry of ``meta["phases"]``."""


def _is_integer(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int)


def _check_meta(gait: Gait, fail: Callable[[str], GaitFileError]) -> None:
    """Check types, ranges and consistency of ``gait.meta`` before anything uses it."""
    meta = gait.meta
    missing = [k for k in REQUIRED_META if k not in meta]
    if missing:
        raise fail(f"meta lacks {missing}")
    if not _is_integer(meta["format_version"]) or meta["format_version"] != FORMAT_VERSION:
        raise fail(f"format_version {meta['format_version']!r} is not {FORMAT_VERSION}")
    if meta["kind"] not in JUMP_REFERENCE_KINDS:
        raise fail(f"meta kind {meta['kind']!r} is not one of {JUMP_REFERENCE_KINDS}")
    for key in ("distance_m", "sample_step_s", "knot_step_s", "friction_coefficient",
                "normal_force_max_n"):
        if not is_finite_number(meta[key]) or meta[key] <= 0.0:
            raise fail(f"meta '{key}' must be a finite number > 0, got {meta[key]!r}")
    if abs(float(meta["distance_m"]) - gait.distance_m) > 1e-12:
        raise fail(f"meta distance {meta['distance_m']} != distance_m {gait.distance_m}")
    ratio = meta["knot_step_s"] / meta["sample_step_s"]
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9:
        raise fail(f"knot_step_s {meta['knot_step_s']} is not a multiple of sample_step_s "
                   f"{meta['sample_step_s']}")
    if not isinstance(meta["model_digest"], str):
        raise fail(f"meta 'model_digest' must be a string, got {meta['model_digest']!r}")
    for key in ("solver", "settings"):
        if not isinstance(meta[key], dict):
            raise fail(f"meta '{key}' must be a JSON object, got {type(meta[key]).__name__}")
    _check_phases(gait, fail)


def _check_phases(gait: Gait, fail: Callable[[str], GaitFileError]) -> None:
    """``meta["phases"]``: well formed, contiguous from 0 to the end, matching ``contact``."""
    phases = gait.meta["phases"]
    if not isinstance(phases, list) or not phases:
        raise fail(f"meta 'phases' must be a non-empty list, got {phases!r}")
    step = float(gait.meta["sample_step_s"])
    num = gait.num_samples
    expected_start_s = 0.0
    for n, phase in enumerate(phases):
        where = f"meta 'phases[{n}]'"
        if not isinstance(phase, dict) or sorted(phase) != sorted(PHASE_KEYS):
            raise fail(f"{where} must be an object with keys {list(PHASE_KEYS)}, got {phase!r}")
        if phase["name"] not in PHASE_CONTACTS:
            raise fail(f"{where}: unknown phase {phase['name']!r}; known: {list(PHASE_CONTACTS)}")
        contacts = (phase["front_contact"], phase["rear_contact"])
        if contacts != PHASE_CONTACTS[phase["name"]]:
            raise fail(f"{where}: contacts {contacts} are not those of {phase['name']}")
        if not (is_finite_number(phase["start_s"]) and is_finite_number(phase["duration_s"])
                and phase["duration_s"] > 0.0):
            raise fail(f"{where}: start_s and duration_s must be finite numbers, duration > 0")
        if abs(phase["start_s"] - expected_start_s) > TIME_TOLERANCE_S * (n + 1):
            raise fail(f"{where}: starts at {phase['start_s']} s, the previous phase ends at "
                       f"{expected_start_s} s")
        first = phase["first_sample"]
        if not _is_integer(first) or first != round(phase["start_s"] / step) or first >= num:
            raise fail(f"{where}: first_sample {first!r} is not the sample at start_s "
                       f"{phase['start_s']} s")
        end = num if n == len(phases) - 1 else round((phase["start_s"] + phase["duration_s"])
                                                     / step)
        if not np.all(gait.contact[first:end] == np.array(contacts)):
            raise fail(f"{where}: 'contact' differs from the {phase['name']} phase's {contacts}")
        expected_start_s = phase["start_s"] + phase["duration_s"]
    if abs(expected_start_s - gait.duration_s) > 1e-6 * step:
        raise fail(f"meta 'phases' end at {expected_start_s} s, the samples at "
                   f"{gait.duration_s} s")


def validate_gait(
    gait: Gait, model: PlanarModel, limits: GroundForceLimits | None = None
) -> None:
    """Check one gait against the contract and the robot's and project's limits.

    Args:
        gait: the gait (loaded or in memory).
        model: the planar model it must have been made with (digest, joint limits).
        limits: the ground force limits; ``None`` reads the project's
            (:func:`project_force_limits`). The file's own claims are only accepted if they
            are at least as strict.

    Raises:
        GaitFileError: naming the file (or ``<in memory>``) and the first problem found.
    """
    where = str(gait.path) if gait.path is not None else "<in memory>"

    def fail(problem: str) -> GaitFileError:
        return GaitFileError(f"{where}: {problem}")

    limits = project_force_limits() if limits is None else limits
    _check_meta(gait, fail)
    meta = gait.meta
    digest = model.params.digest()
    if meta["model_digest"] != digest:
        raise fail(
            f"made with model digest {meta['model_digest']}, the current planar model is "
            f"{digest}: regenerate the library (a1-jump trajopt --library)"
        )
    step = float(meta["sample_step_s"])
    if abs(gait.t[0]) > TIME_TOLERANCE_S:
        raise fail(f"t must start at 0, starts at {gait.t[0]}")
    dt = np.diff(gait.t)
    if np.any(dt <= 0.0):
        raise fail(f"t is not strictly increasing (sample {int(np.argmax(dt <= 0.0)) + 1})")
    if np.max(np.abs(dt - step)) > 1e-6 * step:
        raise fail(f"t is not sampled uniformly at sample_step_s {step}")
    params = model.params
    lower = np.asarray(params.joint_lower_rad) - LIMIT_TOLERANCE
    upper = np.asarray(params.joint_upper_rad) + LIMIT_TOLERANCE
    joints = gait.q[:, BASE_COORDINATES:]
    for name, bad in (("below", joints < lower), ("above", joints > upper)):
        if np.any(bad):
            i, j = np.argwhere(bad)[0]
            raise fail(f"joint {PLANAR_JOINTS[j]} {name} its range at sample {i}: "
                       f"{joints[i, j]:.4f} rad")
    joint_speeds = gait.dq[:, BASE_COORDINATES:]
    speed = np.abs(joint_speeds) - np.asarray(params.joint_velocity_limit_rad_s)
    if np.any(speed > LIMIT_TOLERANCE):
        i, j = np.argwhere(speed > LIMIT_TOLERANCE)[0]
        raise fail(f"joint {PLANAR_JOINTS[j]} speed {joint_speeds[i, j]:.3f} rad/s over its "
                   f"limit at sample {i}")
    torque = np.abs(gait.tau) - np.asarray(params.joint_torque_limit_nm)
    if np.any(torque > LIMIT_TOLERANCE):
        i, j = np.argwhere(torque > LIMIT_TOLERANCE)[0]
        raise fail(f"{PLANAR_JOINTS[j]} motor torque {gait.tau[i, j]:.3f} N m over its limit "
                   f"at sample {i}")
    _check_forces(gait, limits, fail)


def _check_forces(
    gait: Gait, limits: GroundForceLimits, fail: Callable[[str], GaitFileError]
) -> None:
    """Forces only in contact, within the project's normal force range and friction cone."""
    meta = gait.meta
    claims = (("friction_coefficient", limits.friction_coefficient, LIMIT_TOLERANCE),
              ("normal_force_max_n", limits.normal_force_max_n, FORCE_TOLERANCE_N))
    for key, project, tolerance in claims:
        if float(meta[key]) > project + tolerance:
            raise fail(f"meta '{key}' {meta[key]} is looser than the project's {project} "
                       "(config/trajopt.yaml grf): made for other limits")
    mu = min(float(meta["friction_coefficient"]), limits.friction_coefficient)
    fz_min = limits.normal_force_min_n
    fz_max = min(float(meta["normal_force_max_n"]), limits.normal_force_max_n)
    per_leg = gait.f.reshape(gait.num_samples, len(LEGS), FORCE_COMPONENTS)
    for leg, name in enumerate(LEGS):
        force = per_leg[:, leg]
        fx, fz = force[:, 0], force[:, 1]
        on = gait.contact[:, leg]
        off = ~on
        if np.any(np.abs(force[off]) > FORCE_TOLERANCE_N):
            i = int(np.flatnonzero(off & (np.abs(fx) + np.abs(fz) > FORCE_TOLERANCE_N))[0])
            raise fail(f"{name} force {force[i]} N without contact at {i}")
        outside = on & ((fz < fz_min - FORCE_TOLERANCE_N) | (fz > fz_max + FORCE_TOLERANCE_N))
        if np.any(outside):
            i = int(np.flatnonzero(outside)[0])
            raise fail(f"{name} normal force {fz[i]:.2f} N outside [{fz_min}, {fz_max}] at "
                       f"sample {i}")
        slip = np.abs(fx) - mu * fz
        if np.any(slip > FORCE_TOLERANCE_N):
            i = int(np.argmax(slip))
            raise fail(f"{name} force {force[i]} N outside the friction cone mu = {mu} at "
                       f"sample {i}")
