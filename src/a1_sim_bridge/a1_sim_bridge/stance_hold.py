"""Hold the standing stance in MuJoCo and report whether the robot held.

The first brick's end-to-end check of the simulated robot: motors, joint orders, mass,
contacts and stones together. The standing command goes through the motors' own law
(:meth:`a1_sim_bridge.sim_core.SimCore.step`, as every simulated command does): the joint PD of
``config/robot.yaml`` (``standing_pd``) towards the designed standing pose of
:func:`a1_sim_bridge.standing.standing_joint_angles_sdk`, plus the gravity feed-forward of the
nominal robot (:func:`a1_sim_bridge.standing.standing_lowcmd`; a payload is not known to it).
The trunk height drift is measured from the designed stance height (the trunk placed in that
pose on the footholds), so any sag, in the contact settle of :meth:`SimCore.reset` included,
counts.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from a1_robot.joint_order import NUM_MOTORS
from a1_sim_bridge.contact_queries import body_geoms_touching_terrain, feet_on_stone
from a1_sim_bridge.sim_core import SimCore
from a1_sim_bridge.standing import standing_joint_angles_sdk, standing_lowcmd

MAX_TRUNK_HEIGHT_DRIFT_M = 0.01
"""A held stance keeps the trunk height within 1 cm of the designed stance height."""


@dataclass(frozen=True)
class StanceHoldResult:
    """Outcome of :func:`hold_stance` (SI units).

    Attributes:
        duration_s: simulated time held.
        trunk_height_designed_m: trunk origin z of the designed stance (the reference).
        trunk_height_start_m: trunk origin z when the hold began.
        trunk_height_end_m: trunk origin z when it ended.
        max_trunk_height_drift_m: largest |z(t) - z_designed| over the start and every step.
        feet_always_on_stone: (4,) bool, SDK legs: the foot stayed on the stone every step.
        body_geoms_touched: names of non-foot robot geoms that touched terrain at some step.
        max_abs_torque_nm: largest motor torque magnitude applied (after the clamp).
    """

    duration_s: float
    trunk_height_designed_m: float
    trunk_height_start_m: float
    trunk_height_end_m: float
    max_trunk_height_drift_m: float
    feet_always_on_stone: np.ndarray
    body_geoms_touched: tuple[str, ...]
    max_abs_torque_nm: float

    @property
    def held(self) -> bool:
        """All feet stayed on the stone, nothing else touched, trunk drift under 1 cm."""
        return (
            bool(np.all(self.feet_always_on_stone))
            and not self.body_geoms_touched
            and self.max_trunk_height_drift_m < MAX_TRUNK_HEIGHT_DRIFT_M
        )


def hold_stance(
    core: SimCore, duration_s: float, gravity_feedforward: bool = True
) -> StanceHoldResult:
    """Step ``core`` for ``duration_s`` under the standing command and measure the result.

    The robot stands on the core's start stone (as a reset leaves it, or as the last steps
    did). ``gravity_feedforward=False`` runs the joint PD alone (to show what the check
    catches).

    Raises:
        ValueError: if ``duration_s`` is negative.
    """
    if duration_s < 0.0:
        raise ValueError(f"duration must be non-negative, got {duration_s} s")
    sim, data, stone_index = core.sim, core.data, core.start_stone
    trunk_designed, _ = standing_joint_angles_sdk(sim, stone_index)
    z_designed = float(trunk_designed[2])
    cmd = standing_lowcmd(sim, stone_index, gravity_feedforward)
    z_adr = sim.root_qpos_adr + 2
    z0 = float(data.qpos[z_adr])
    max_drift = abs(z0 - z_designed)
    max_torque = 0.0
    feet_ok = feet_on_stone(sim, data, stone_index)
    touched: set[str] = set(body_geoms_touching_terrain(sim, data))
    steps = round(duration_s / core.timestep_s)
    for _ in range(steps):
        state = core.step(cmd)
        max_torque = max(max_torque, float(np.abs(state.tau_est[:NUM_MOTORS]).max()))
        max_drift = max(max_drift, abs(float(data.qpos[z_adr]) - z_designed))
        feet_ok &= feet_on_stone(sim, data, stone_index)
        touched.update(body_geoms_touching_terrain(sim, data))
    return StanceHoldResult(
        duration_s=steps * core.timestep_s,
        trunk_height_designed_m=z_designed,
        trunk_height_start_m=z0,
        trunk_height_end_m=float(data.qpos[z_adr]),
        max_trunk_height_drift_m=max_drift,
        feet_always_on_stone=feet_ok,
        body_geoms_touched=tuple(sorted(touched)),
        max_abs_torque_nm=max_torque,
    )
