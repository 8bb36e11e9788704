"""One gait file (``.npz``, readable with numpy alone): the data, writing, loading, validation.

The contract is documented in ``gaits/README.md``; :data:`ARRAY_SHAPES` is its machine form.
Loading validates everything a controller relies on and raises :class:`GaitFileError` naming
the file and the problem; nothing here trusts the optimizer that wrote the file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from a1_robot.planar_model import PlanarModel

FORMAT_VERSION = 1
ARRAY_SHAPES: dict[str, tuple[int | None, ...]] = {
    "t": (None,),
    "q": (None, 7),
    "dq": (None, 7),
    "tau": (None, 4),
    "f": (None, 4),
    "contact": (None, 2),
    "distance_m": (),
    "meta": (),
}
"""Every array of a gait file and its shape (``None`` = the number of samples N)."""

KINDS = ("periodic", "start", "stop")
LIMIT_TOLERANCE = 1e-4
"""Slack on joint, speed and torque limits (relative units: rad, rad/s, N m) and friction."""
FORCE_TOLERANCE_N = 1e-3
TIME_TOLERANCE_S = 1e-9


class GaitFileError(ValueError):
    """A gait file is unreadable or violates the contract; the message names the file."""


@dataclass
class Gait:
    """One gait: samples at a fixed step (SI units, planar model coordinates).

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
        """``periodic``, ``start`` or ``stop``."""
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


def load_gait(path: str | Path, model: PlanarModel | None = None) -> Gait:
    """Load and validate one gait file.

    Args:
        path: the ``.npz`` file.
        model: the planar model whose parameters the gait must have been made with (its
            digest is compared); ``None`` builds the nominal one.

    Raises:
        GaitFileError: missing or extra arrays, wrong shapes or dtypes, non-finite values,
            non-uniform or non-monotonic time, a limit violated, a force without contact, a
            stale model digest or a malformed meta; the message names the file.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError) as exc:
        raise GaitFileError(f"{path}: cannot read gait file: {exc}") from exc
    gait = _gait_from_arrays(path, arrays)
    validate_gait(gait, model if model is not None else PlanarModel())
    return gait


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


def validate_gait(gait: Gait, model: PlanarModel) -> None:
    """Check one gait against the contract and the robot's limits.

    Raises:
        GaitFileError: naming the file (or ``<in memory>``) and the first problem found.
    """
    where = str(gait.path) if gait.path is not None else "<in memory>"

    def fail(problem: str) -> GaitFileError:
        return GaitFileError(f"{where}: {problem}")

    meta = gait.meta
    missing = [k for k in REQUIRED_META if k not in meta]
    if missing:
        raise fail(f"meta lacks {missing}")
    if meta["format_version"] != FORMAT_VERSION:
        raise fail(f"format_version {meta['format_version']} is not {FORMAT_VERSION}")
    if meta["kind"] not in KINDS:
        raise fail(f"meta kind {meta['kind']!r} is not one of {KINDS}")
    if abs(float(meta["distance_m"]) - gait.distance_m) > 1e-12:
        raise fail(f"meta distance {meta['distance_m']} != distance_m {gait.distance_m}")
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
    joints = gait.q[:, 3:]
    for name, bad in (("below", joints < lower), ("above", joints > upper)):
        if np.any(bad):
            i, j = np.argwhere(bad)[0]
            raise fail(f"joint {j} {name} its range at sample {i}: {joints[i, j]:.4f} rad")
    speed = np.abs(gait.dq[:, 3:]) - np.asarray(params.joint_velocity_limit_rad_s)
    if np.any(speed > LIMIT_TOLERANCE):
        i, j = np.argwhere(speed > LIMIT_TOLERANCE)[0]
        raise fail(f"joint {j} speed {gait.dq[i, 3 + j]:.3f} rad/s over its limit at sample {i}")
    torque = np.abs(gait.tau) - np.asarray(params.joint_torque_limit_nm)
    if np.any(torque > LIMIT_TOLERANCE):
        i, j = np.argwhere(torque > LIMIT_TOLERANCE)[0]
        raise fail(f"motor {j} torque {gait.tau[i, j]:.3f} N m over its limit at sample {i}")
    mu = float(meta["friction_coefficient"])
    fz_max = float(meta["normal_force_max_n"])
    for leg, name in enumerate(("front", "rear")):
        fx, fz = gait.f[:, 2 * leg], gait.f[:, 2 * leg + 1]
        off = ~gait.contact[:, leg]
        if np.any(np.abs(gait.f[off, 2 * leg : 2 * leg + 2]) > FORCE_TOLERANCE_N):
            i = int(np.flatnonzero(off & (np.abs(fx) + np.abs(fz) > FORCE_TOLERANCE_N))[0])
            raise fail(f"{name} force {gait.f[i, 2 * leg : 2 * leg + 2]} N without contact at {i}")
        if np.any(fz < -FORCE_TOLERANCE_N) or np.any(fz > fz_max + FORCE_TOLERANCE_N):
            outside = (fz < -FORCE_TOLERANCE_N) | (fz > fz_max + FORCE_TOLERANCE_N)
            i = int(np.flatnonzero(outside)[0])
            raise fail(f"{name} normal force {fz[i]:.2f} N outside [0, {fz_max}] at sample {i}")
        slip = np.abs(fx) - mu * fz
        if np.any(slip > FORCE_TOLERANCE_N):
            i = int(np.argmax(slip))
            raise fail(f"{name} force {gait.f[i, 2 * leg : 2 * leg + 2]} N outside the friction "
                       f"cone mu = {mu} at sample {i}")
