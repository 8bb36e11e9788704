"""Settings of the jumping MPC and its node, loaded from ``config/mpc_node.yaml``.

One file holds them all: mpc_node's ROS parameter file, whose ``ros__parameters`` are the
node's schedule (``rate_hz``, ``horizon_steps``) and the MPC's choices (cost weights,
ground-force limits, OSQP tolerances and caps). The node declares every key as a read-only
parameter (``--params-file`` / ``-p`` override them); the harness, the replay and the tests
read the same file here. Robot facts (mass, inertia, geometry) come from the planar model.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from a1_robot.config_paths import config_dir
from a1_robot.param_schema import parameter_section
from a1_robot.settings import read_settings, setting
from a1_robot.yaml_checks import load_yaml_file

MPC_NODE_NAME = "mpc_node"
"""The node, and the top-level key of its parameter file."""
MPC_CONFIG_FILE = f"{MPC_NODE_NAME}.yaml"
WEIGHTED_STATES: tuple[str, ...] = ("com_x", "com_z", "pitch", "com_vx", "com_vz", "pitch_rate")
"""State components with a tracking weight (the gravity state is constant and unweighted)."""
DISTURBANCE_BOUNDS: tuple[str, ...] = ("max_com_ax_m_s2", "max_com_az_m_s2", "max_pitch_acc_rad_s2")
"""Keys of ``disturbance``'s bounds, one per velocity state (com_vx, com_vz, pitch_rate)."""


class MpcSettingsError(ValueError):
    """A malformed MPC config; the message names the file, the key and the problem."""


@dataclass(frozen=True)
class OsqpSettings:
    """OSQP options of the MPC's QP (``osqp``).

    Attributes:
        eps_abs: absolute tolerance.
        eps_rel: relative tolerance.
        max_iter: iteration cap of one solve.
        time_limit_s: wall-time cap of one solve (OSQP's ``time_limit``).
    """

    eps_abs: float = setting(gt=0.0)
    eps_rel: float = setting(ge=0.0)
    max_iter: int = setting(ge=1)
    time_limit_s: float = setting(gt=0.0)


@dataclass(frozen=True)
class DisturbanceSettings:
    """The disturbance estimate's filter and bounds (``disturbance``).

    Attributes:
        time_constant_s: low-pass time constant of the estimate, > 0.
        max_acceleration: bound of ``|d|`` per velocity state ``(com_vx m/s^2, com_vz m/s^2,
            pitch_rate rad/s^2)``, each >= 0 (0 switches that component off).
    """

    time_constant_s: float = setting(gt=0.0)
    max_acceleration: tuple[float, float, float] = setting(keys=DISTURBANCE_BOUNDS, ge=0.0)

    @property
    def enabled(self) -> bool:
        """Whether any component may be non-zero."""
        return any(bound > 0.0 for bound in self.max_acceleration)


@dataclass(frozen=True)
class TorqueLimitSettings:
    """Motor torque limits on the MPC's forces (``torque_limit``).

    Attributes:
        margin_nm: the MPC's feed-forward stays this far inside each motor's URDF limit (N m,
            >= 0), left to the PD.
        steps: horizon steps constrained, from the first (0: no torque rows).
    """

    margin_nm: float = setting(ge=0.0)
    steps: int = setting(ge=0)


@dataclass(frozen=True)
class PayloadWeightSettings:
    """The weights of a run that carries a payload (``payload_weights``).

    Attributes:
        threshold_kg: a run whose start finds pd_node's standing weighing at or above this
            payload (kg) is solved with the velocity weights multiplied.
        com_velocity_multiplier: the factor on ``state_weights.com_vx`` and ``com_vz`` (1: no
            change).
        max_age_s: a weighing older than this at the run's start is not used (nominal weights).
        max_abs_kg: a weighing beyond +-this is not used either: a broken weighing, not a load.
    """

    threshold_kg: float = setting(ge=0.0)
    com_velocity_multiplier: float = setting(gt=0.0)
    max_age_s: float = setting(gt=0.0)
    max_abs_kg: float = setting(gt=0.0)


@dataclass(frozen=True)
class MpcSettings:
    """The MPC's choices (SI units); see ``config/mpc_node.yaml`` for each one's meaning.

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
        payload_weights: the weights of a run with a payload (:mod:`jump_mpc.mpc_runner`).
        osqp: solver options.
    """

    state_weights: tuple[float, ...] = setting(
        keys=tuple(f"state_weights.{name}" for name in WEIGHTED_STATES), ge=0.0)
    force_weight: float = setting(gt=0.0)
    terminal_weight_multiplier: float = setting(ge=1.0)
    friction_coefficient: float = setting("grf.friction_coefficient", gt=0.0)
    normal_force_min_n: float = setting("grf.normal_min_n", ge=0.0)
    normal_force_max_n: float = setting("grf.normal_max_n", gt=0.0)
    reference_residual_correction: bool = setting()
    disturbance: DisturbanceSettings = setting()
    torque_limit: TorqueLimitSettings = setting()
    payload_weights: PayloadWeightSettings = setting()
    osqp: OsqpSettings = setting()

    def with_payload_weights(self) -> MpcSettings:
        """These settings with the velocity weights of a run that carries a payload."""
        factor = self.payload_weights.com_velocity_multiplier
        weights = tuple(weight * factor if name in ("com_vx", "com_vz") else weight
                        for name, weight in zip(WEIGHTED_STATES, self.state_weights, strict=True))
        return dataclasses.replace(self, state_weights=weights)

    def setting_problems(self) -> Iterator[tuple[str, str]]:
        """The force bounds' order (:mod:`a1_robot.settings`)."""
        if self.normal_force_max_n <= self.normal_force_min_n:
            yield "normal_force_max_n", (f"must be > grf.normal_min_n "
                                         f"({self.normal_force_min_n}), got "
                                         f"{self.normal_force_max_n}")


@dataclass(frozen=True)
class MpcNodeSettings:
    """Everything ``config/mpc_node.yaml`` holds: the node's schedule and the MPC's choices.

    Attributes:
        rate_hz: solve rate on the robot clock; one horizon step lasts ``1 / rate_hz``.
        horizon_steps: N, the horizon in MPC steps; fixes the QP's sparsity.
        mpc: the MPC's choices, at the same level of the file.
    """

    rate_hz: float = setting(ge=1.0, le=1000.0, doc="MPC solve rate [Hz] on the robot clock; "
                                                    "one horizon step lasts 1 / rate_hz")
    horizon_steps: int = setting(ge=1, le=100, doc="prediction horizon N in MPC steps of "
                                                   "1/rate_hz; fixes the QP's sparsity")
    mpc: MpcSettings = setting("")


def default_mpc_config_path() -> Path:
    """Return ``<config dir>/mpc_node.yaml``."""
    return config_dir() / MPC_CONFIG_FILE


def load_mpc_node_settings(path: str | Path | None = None) -> MpcNodeSettings:
    """Load and validate ``ros__parameters`` of ``mpc_node`` (default ``config/mpc_node.yaml``).

    Raises:
        MpcSettingsError: unreadable file, not a parameter file of ``mpc_node``, missing or
            unknown key, a value of the wrong type or out of range (negative weight,
            alpha <= 0, fz_max <= fz_min, ...).
    """
    path = default_mpc_config_path() if path is None else Path(path)
    document = load_yaml_file(path, MpcSettingsError, "MPC config")
    section = parameter_section(document, MPC_NODE_NAME, path, MpcSettingsError)
    return read_settings(MpcNodeSettings, section, str(path), MpcSettingsError)


def load_mpc_settings(path: str | Path | None = None) -> MpcSettings:
    """Return the MPC's choices of :func:`load_mpc_node_settings` (same file, same errors)."""
    return load_mpc_node_settings(path).mpc
