"""Settings of the jumping MPC, loaded from ``config/mpc.yaml`` (not a ROS parameter file).

Only choices live here: cost weights, ground-force limits, OSQP tolerances and caps. The rate
and the horizon are the node's parameters (``config/mpc_node.yaml``) and are passed to
:class:`jump_mpc.jumping_mpc.JumpingMpc` directly; robot facts (mass, inertia, geometry) come
from the planar model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from a1_robot.config_paths import config_dir
from a1_robot.yaml_checks import YamlChecks, load_yaml_file

MPC_CONFIG_FILE = "mpc.yaml"
WEIGHTED_STATES: tuple[str, ...] = ("com_x", "com_z", "pitch", "com_vx", "com_vz", "pitch_rate")
"""State components with a tracking weight (the gravity state is constant and unweighted)."""


class MpcSettingsError(ValueError):
    """A malformed MPC config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class OsqpSettings:
    """OSQP options of the MPC's QP.

    Attributes:
        eps_abs: absolute tolerance.
        eps_rel: relative tolerance.
        max_iter: iteration cap of one solve.
        time_limit_s: wall-time cap of one solve (OSQP's ``time_limit``).
    """

    eps_abs: float
    eps_rel: float
    max_iter: int
    time_limit_s: float


@dataclass(frozen=True)
class MpcSettings:
    """The MPC's choices (SI units); see ``config/mpc.yaml`` for each one's meaning.

    Attributes:
        state_weights: weight of each :data:`WEIGHTED_STATES` component, in that order (6,).
        force_weight: ``alpha``, weight of ``||f - f_d||^2`` per force component, > 0.
        terminal_weight_multiplier: the last horizon step's state weights are this times
            ``state_weights`` (>= 1).
        friction_coefficient: mu of the cone ``|fx| <= mu fz``.
        normal_force_min_n: lower bound of ``fz`` of a leg pair in contact.
        normal_force_max_n: upper bound of ``fz`` of a leg pair in contact.
        reference_residual_correction: predict with the reference's residual added (the
            reference is then a solution of the MPC's model; see
            :mod:`jump_mpc.condensed_qp`); false is the paper's plain SRB prediction.
        osqp: solver options.
    """

    state_weights: tuple[float, ...]
    force_weight: float
    terminal_weight_multiplier: float
    friction_coefficient: float
    normal_force_min_n: float
    normal_force_max_n: float
    reference_residual_correction: bool
    osqp: OsqpSettings


def default_mpc_config_path() -> Path:
    """Return ``<config dir>/mpc.yaml``."""
    return config_dir() / MPC_CONFIG_FILE


def load_mpc_settings(path: str | Path | None = None) -> MpcSettings:
    """Load and validate the MPC settings (default: ``config/mpc.yaml``).

    Raises:
        MpcSettingsError: unreadable file, missing or unknown key, a value that is not a finite
            number, or out of range (negative weight, alpha <= 0, fz_max <= fz_min, ...).
    """
    path = default_mpc_config_path() if path is None else Path(path)
    raw = load_yaml_file(path, MpcSettingsError, "MPC config")
    checks = YamlChecks(
        path,
        MpcSettingsError,
        not_number="must be a finite number, got {value}",
        not_finite="must be a finite number, got {value}",
    )
    fail = checks.fail
    top = checks.exact_mapping(
        raw, "", {
            "state_weights", "force_weight", "terminal_weight_multiplier",
            "reference_residual_correction", "grf", "osqp",
        },
    )
    weights = checks.exact_mapping(top["state_weights"], "state_weights", set(WEIGHTED_STATES))
    grf = checks.exact_mapping(
        top["grf"], "grf", {"friction_coefficient", "normal_min_n", "normal_max_n"}
    )
    osqp = checks.exact_mapping(
        top["osqp"], "osqp", {"eps_abs", "eps_rel", "max_iter", "time_limit_s"}
    )

    def number(value: Any, key: str, low: float = -math.inf, low_open: bool = False) -> float:
        out = checks.number(value, key)
        if out < low or (low_open and out == low):
            raise fail(key, f"must be {'>' if low_open else '>='} {low}, got {value!r}")
        return out

    state_weights = tuple(
        number(weights[name], f"state_weights.{name}", 0.0) for name in WEIGHTED_STATES
    )
    fz_min = number(grf["normal_min_n"], "grf.normal_min_n", 0.0)
    max_iter = osqp["max_iter"]
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise fail("osqp.max_iter", f"must be an integer >= 1, got {max_iter!r}")
    correction = top["reference_residual_correction"]
    if not isinstance(correction, bool):
        raise fail("reference_residual_correction", f"must be true or false, got {correction!r}")
    return MpcSettings(
        state_weights=state_weights,
        force_weight=number(top["force_weight"], "force_weight", 0.0, low_open=True),
        terminal_weight_multiplier=number(
            top["terminal_weight_multiplier"], "terminal_weight_multiplier", 1.0
        ),
        friction_coefficient=number(
            grf["friction_coefficient"], "grf.friction_coefficient", 0.0, low_open=True
        ),
        normal_force_min_n=fz_min,
        normal_force_max_n=number(grf["normal_max_n"], "grf.normal_max_n", fz_min, low_open=True),
        reference_residual_correction=correction,
        osqp=OsqpSettings(
            eps_abs=number(osqp["eps_abs"], "osqp.eps_abs", 0.0, low_open=True),
            eps_rel=number(osqp["eps_rel"], "osqp.eps_rel", 0.0),
            max_iter=max_iter,
            time_limit_s=number(osqp["time_limit_s"], "osqp.time_limit_s", 0.0, low_open=True),
        ),
    )
