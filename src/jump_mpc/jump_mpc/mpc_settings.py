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
DISTURBANCE_BOUNDS: tuple[str, ...] = ("max_com_ax_m_s2", "max_com_az_m_s2", "max_pitch_acc_rad_s2")
"""Keys of ``disturbance``'s bounds, one per velocity state (com_vx, com_vz, pitch_rate)."""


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
class DisturbanceSettings:
    """The disturbance estimate's filter and bounds (``config/mpc.yaml`` ``disturbance``).

    Attributes:
        time_constant_s: low-pass time constant of the estimate, > 0.
        max_acceleration: bound of ``|d|`` per velocity state ``(com_vx m/s^2, com_vz m/s^2,
            pitch_rate rad/s^2)``, each >= 0 (0 switches that component off).
    """

    time_constant_s: float
    max_acceleration: tuple[float, float, float]

    @property
    def enabled(self) -> bool:
        """Whether any component may be non-zero."""
        return any(bound > 0.0 for bound in self.max_acceleration)


@dataclass(frozen=True)
class TorqueLimitSettings:
    """Motor torque limits on the MPC's forces (``config/mpc.yaml`` ``torque_limit``).

    Attributes:
        margin_nm: the MPC's feed-forward stays this far inside each motor's URDF limit (N m,
            >= 0), left to the PD.
        steps: horizon steps constrained, from the first (0: no torque rows).
    """

    margin_nm: float
    steps: int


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
        disturbance: the estimate of an unknown constant acceleration in stance
            (:mod:`jump_mpc.disturbance`).
        torque_limit: motor torque rows of the QP (:mod:`jump_mpc.condensed_qp`).
        osqp: solver options.
    """

    state_weights: tuple[float, ...]
    force_weight: float
    terminal_weight_multiplier: float
    friction_coefficient: float
    normal_force_min_n: float
    normal_force_max_n: float
    reference_residual_correction: bool
    disturbance: DisturbanceSettings
    torque_limit: TorqueLimitSettings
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
            "reference_residual_correction", "grf", "disturbance", "torque_limit", "osqp",
        },
    )
    disturbance = checks.exact_mapping(
        top["disturbance"], "disturbance", {"time_constant_s", *DISTURBANCE_BOUNDS}
    )
    torque_limit = checks.exact_mapping(top["torque_limit"], "torque_limit", {"margin_nm", "steps"})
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
    def integer(value: Any, key: str, low: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise fail(key, f"must be an integer >= {low}, got {value!r}")
        return value

    max_iter = integer(osqp["max_iter"], "osqp.max_iter", 1)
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
        disturbance=DisturbanceSettings(
            time_constant_s=number(disturbance["time_constant_s"], "disturbance.time_constant_s",
                                   0.0, low_open=True),
            max_acceleration=tuple(
                number(disturbance[name], f"disturbance.{name}", 0.0)
                for name in DISTURBANCE_BOUNDS
            ),
        ),
        torque_limit=TorqueLimitSettings(
            margin_nm=number(torque_limit["margin_nm"], "torque_limit.margin_nm", 0.0),
            steps=integer(torque_limit["steps"], "torque_limit.steps", 0),
        ),
        osqp=OsqpSettings(
            eps_abs=number(osqp["eps_abs"], "osqp.eps_abs", 0.0, low_open=True),
            eps_rel=number(osqp["eps_rel"], "osqp.eps_rel", 0.0),
            max_iter=max_iter,
            time_limit_s=number(osqp["time_limit_s"], "osqp.time_limit_s", 0.0, low_open=True),
        ),
    )
