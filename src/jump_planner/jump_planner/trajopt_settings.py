"""Settings of the jump trajectory optimizer, loaded from ``config/trajopt.yaml``.

Only choices live here (knot step, phase durations, weights, GRF limits, clearances, IPOPT
options). Robot facts (masses, joint ranges, torque and speed limits, foot radius, the foothold
span ``d``) come from :mod:`a1_robot` when the problem is built, never from this file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from a1_robot.config_paths import config_dir
from a1_robot.yaml_checks import YamlChecks, is_finite_number, is_number, load_yaml_file

TRAJOPT_CONFIG_FILE = "trajopt.yaml"
PHASE_NAMES = ("front_contact", "double_contact", "rear_contact", "flight")
"""All phase names; a phase's contacts follow from its name (see :data:`PHASE_CONTACTS`)."""
PHASE_CONTACTS: dict[str, tuple[bool, bool]] = {
    "front_contact": (True, False),
    "double_contact": (True, True),
    "rear_contact": (False, True),
    "flight": (False, False),
}
"""(front pair in contact, rear pair in contact) of each phase."""


class TrajoptSettingsError(ValueError):
    """A malformed trajopt config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class TrajoptSettings:
    """The optimizer's choices (SI units). See ``config/trajopt.yaml`` for each one's meaning."""

    knot_step_s: float
    periodic_phases_s: tuple[tuple[str, float], ...]
    start_phases_s: tuple[tuple[str, float], ...]
    stop_phases_s: tuple[tuple[str, float], ...]
    rest_knots: int
    prelanding_knots: int
    joint_position_weight: float
    torque_weight: float
    normal_force_min_n: float
    normal_force_max_n: float
    friction_coefficient: float
    torque_limit_fraction: float
    trunk_clearance_m: float
    knee_clearance_m: float
    leg_separation_m: float
    foot_below_trunk_m: float
    library_distances_m: tuple[float, ...]
    probe_distances_m: tuple[float, ...]
    sample_step_s: float
    ipopt_options: dict[str, Any]
    raw: dict[str, Any]
    """The parsed YAML, stored verbatim in each gait's meta."""

    def phase_knots(self, phases_s: tuple[tuple[str, float], ...]) -> tuple[tuple[str, int], ...]:
        """Return each phase's number of knot intervals for a phase list of this settings."""
        return tuple((name, round(dur / self.knot_step_s)) for name, dur in phases_s)


def default_trajopt_config_path() -> Path:
    """Return ``<config dir>/trajopt.yaml``."""
    return config_dir() / TRAJOPT_CONFIG_FILE


def load_trajopt_settings(path: str | Path | None = None) -> TrajoptSettings:
    """Load and validate the optimizer settings (default: ``config/trajopt.yaml``).

    Raises:
        TrajoptSettingsError: unreadable file, missing or unknown key, wrong type or a value out
            of range (a phase not a multiple of the knot step, too short a flight, ...).
    """
    path = default_trajopt_config_path() if path is None else Path(path)
    raw = load_yaml_file(path, TrajoptSettingsError, "trajopt config")

    checks = YamlChecks(
        path,
        TrajoptSettingsError,
        not_number="must be a finite number, got {value}",
        not_finite="must be a finite number, got {value}",
    )
    fail = checks.fail

    def get(key: str) -> Any:
        return checks.lookup(raw, key)

    def number(full_key: str, low: float = -math.inf, low_open: bool = False) -> float:
        node = get(full_key)
        value = checks.number(node, full_key)
        if value < low or (low_open and value == low):
            raise fail(full_key, f"must be {'>' if low_open else '>='} {low}, got {node}")
        return value

    def integer(full_key: str, low: int) -> int:
        value = get(full_key)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise fail(full_key, f"must be an integer >= {low}, got {value!r}")
        return value

    def distances(full_key: str) -> tuple[float, ...]:
        value = get(full_key)
        if not isinstance(value, list) or not all(is_finite_number(v) and v > 0 for v in value):
            raise fail(full_key, f"must be a list of finite positive numbers, got {value!r}")
        return tuple(float(v) for v in value)

    if not isinstance(raw, dict):
        raise TrajoptSettingsError(f"{path}: must be a mapping at the top level")
    known = {
        "knot_step_s", "periodic_phases_s", "start_phases_s", "stop_phases_s", "rest_knots",
        "prelanding_knots", "cost", "grf", "geometry", "library_distances_m",
        "probe_distances_m", "sample_step_s", "ipopt", "torque_limit_fraction",
    }
    unknown = sorted(set(raw) - known)
    if unknown:
        raise fail(unknown[0], "unknown key")
    step = number("knot_step_s", 0.0, low_open=True)

    def phases(key: str) -> tuple[tuple[str, float], ...]:
        value = get(key)
        if not isinstance(value, dict) or not value:
            raise fail(key, "must be a non-empty mapping phase_name: duration_s")
        out = []
        for name, dur in value.items():
            if name not in PHASE_CONTACTS:
                raise fail(f"{key}.{name}", f"unknown phase; known: {list(PHASE_CONTACTS)}")
            if not is_number(dur) or dur <= 0:
                raise fail(f"{key}.{name}", f"must be a positive duration, got {dur!r}")
            if abs(dur / step - round(dur / step)) > 1e-9:
                raise fail(f"{key}.{name}", f"{dur} s is not a multiple of knot_step_s {step}")
            out.append((name, float(dur)))
        return tuple(out)

    periodic = phases("periodic_phases_s")
    if tuple(n for n, _ in periodic) != PHASE_NAMES:
        raise fail("periodic_phases_s", f"must list exactly {PHASE_NAMES} in this order")
    prelanding = integer("prelanding_knots", 1)
    flight_knots = round(dict(periodic)["flight"] / step)
    if flight_knots <= prelanding:
        raise fail("periodic_phases_s.flight", f"needs more than {prelanding} knots")
    sample_step = number("sample_step_s", 0.0, low_open=True)
    ratio = step / sample_step
    if abs(ratio - round(ratio)) > 1e-9:
        raise fail("sample_step_s", f"knot_step_s {step} must be a multiple of it")
    ipopt = get("ipopt")
    if not isinstance(ipopt, dict):
        raise fail("ipopt", "must be a mapping of IPOPT options")
    friction = number("grf.friction_coefficient", 0.0, low_open=True)
    torque_fraction = number("torque_limit_fraction", 0.0, low_open=True)
    if torque_fraction > 1.0:
        raise fail("torque_limit_fraction", f"must be <= 1 (of the URDF's limit), got "
                                            f"{torque_fraction}")
    fz_min = number("grf.normal_min_n", 0.0)
    fz_max = number("grf.normal_max_n", fz_min, low_open=True)
    return TrajoptSettings(
        knot_step_s=step,
        periodic_phases_s=periodic,
        start_phases_s=phases("start_phases_s"),
        stop_phases_s=phases("stop_phases_s"),
        rest_knots=integer("rest_knots", 1),
        prelanding_knots=prelanding,
        joint_position_weight=number("cost.joint_position_weight", 0.0),
        torque_weight=number("cost.torque_weight", 0.0),
        normal_force_min_n=fz_min,
        normal_force_max_n=fz_max,
        friction_coefficient=friction,
        torque_limit_fraction=torque_fraction,
        trunk_clearance_m=number("geometry.trunk_clearance_m", 0.0),
        knee_clearance_m=number("geometry.knee_clearance_m", 0.0),
        leg_separation_m=number("geometry.leg_separation_m", 0.0),
        foot_below_trunk_m=number("geometry.foot_below_trunk_m", 0.0),
        library_distances_m=distances("library_distances_m"),
        probe_distances_m=distances("probe_distances_m"),
        sample_step_s=sample_step,
        ipopt_options={str(k): v for k, v in ipopt.items()},
        raw=raw,
    )
