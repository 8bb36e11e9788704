"""Settings of the jump trajectory optimizer, loaded from ``config/trajopt.yaml``.

Only choices live here (knot step, phase durations, weights, GRF limits, clearances, IPOPT
options). Robot facts (masses, joint ranges, torque and speed limits, foot radius, the foothold
span ``d``) come from :mod:`a1_robot` when the problem is built, never from this file.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from a1_robot.config_paths import config_dir
from a1_robot.settings import SettingError, read_settings, setting
from a1_robot.yaml_checks import is_number, load_yaml_file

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


def _phases(value: object) -> tuple[tuple[str, float], ...]:
    """Read a ``phase_name: duration_s`` mapping, in its order."""
    if not isinstance(value, dict) or not value:
        raise ValueError("must be a non-empty mapping phase_name: duration_s")
    for name, duration in value.items():
        if name not in PHASE_CONTACTS:
            raise SettingError(str(name), f"unknown phase; known: {list(PHASE_CONTACTS)}")
        if not is_number(duration) or duration <= 0:
            raise SettingError(name, f"must be a positive duration, got {duration!r}")
    return tuple((name, float(duration)) for name, duration in value.items())


@dataclass(frozen=True)
class TrajoptSettings:
    """The optimizer's choices (SI units). See ``config/trajopt.yaml`` for each one's meaning."""

    knot_step_s: float = setting(gt=0.0)
    periodic_phases_s: tuple[tuple[str, float], ...] = setting(parse=_phases)
    start_phases_s: tuple[tuple[str, float], ...] = setting(parse=_phases)
    stop_phases_s: tuple[tuple[str, float], ...] = setting(parse=_phases)
    rest_knots: int = setting(ge=1)
    prelanding_knots: int = setting(ge=1)
    joint_position_weight: float = setting("cost.joint_position_weight", ge=0.0)
    torque_weight: float = setting("cost.torque_weight", ge=0.0)
    normal_force_min_n: float = setting("grf.normal_min_n", ge=0.0)
    normal_force_max_n: float = setting("grf.normal_max_n", gt=0.0)
    friction_coefficient: float = setting("grf.friction_coefficient", gt=0.0)
    liftoff_ramp_s: float = setting("grf.liftoff_ramp_s", ge=0.0)
    torque_limit_fraction: float = setting(gt=0.0, le=1.0, note="a fraction of the URDF's limit")
    trunk_clearance_m: float = setting("geometry.trunk_clearance_m", ge=0.0)
    knee_clearance_m: float = setting("geometry.knee_clearance_m", ge=0.0)
    leg_separation_m: float = setting("geometry.leg_separation_m", ge=0.0)
    foot_below_trunk_m: float = setting("geometry.foot_below_trunk_m", ge=0.0)
    library_distances_m: tuple[float, ...] = setting(gt=0.0)
    probe_distances_m: tuple[float, ...] = setting(gt=0.0)
    sample_step_s: float = setting(gt=0.0)
    ipopt_options: dict[str, Any] = setting("ipopt")
    raw: dict[str, Any]
    """The parsed YAML, stored verbatim in each gait's meta."""

    def phase_knots(self, phases_s: tuple[tuple[str, float], ...]) -> tuple[tuple[str, int], ...]:
        """Return each phase's number of knot intervals for a phase list of this settings."""
        return tuple((name, round(dur / self.knot_step_s)) for name, dur in phases_s)

    def setting_problems(self) -> Iterator[tuple[str, str]]:
        """The phases on the knot grid and in order, the knots on the sample grid (and so on)."""
        step = self.knot_step_s
        for key in ("periodic_phases_s", "start_phases_s", "stop_phases_s"):
            for name, duration in getattr(self, key):
                if abs(duration / step - round(duration / step)) > 1e-9:
                    yield f"{key}.{name}", (f"{duration} s is not a multiple of knot_step_s "
                                            f"{step}")
        if tuple(name for name, _ in self.periodic_phases_s) != PHASE_NAMES:
            yield "periodic_phases_s", f"must list exactly {PHASE_NAMES} in this order"
        if round(dict(self.periodic_phases_s)["flight"] / step) <= self.prelanding_knots:
            yield "periodic_phases_s.flight", f"needs more than {self.prelanding_knots} knots"
        ratio = step / self.sample_step_s
        if abs(ratio - round(ratio)) > 1e-9:
            yield "sample_step_s", f"knot_step_s {step} must be a multiple of it"
        if self.normal_force_max_n <= self.normal_force_min_n:
            yield "normal_force_max_n", (f"must be > grf.normal_min_n ({self.normal_force_min_n}),"
                                         f" got {self.normal_force_max_n}")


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
    return read_settings(TrajoptSettings, raw, str(path), TrajoptSettingsError, raw=raw)
