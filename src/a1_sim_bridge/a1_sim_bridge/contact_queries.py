"""Questions about a simulated state's contacts: which feet touch, where, and does the body touch.

These are the simulator's ground truth for the run criteria ("all four feet on the next stone",
"the trunk touches nothing") and for the LowState ``footForce`` field. Call after
``mj_step``/``mj_forward`` so ``data.contact`` is current. Leg order is SDK (FR, FL, RR, RL).
"""

from __future__ import annotations

import mujoco
import numpy as np

from a1_sim_bridge.mujoco_model import SimModel


def _terrain_contacts(sim: SimModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(contact_indices, robot_geom_of_each)`` of robot-terrain contacts."""
    if data.ncon == 0:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    pairs = np.asarray(data.contact.geom)[: data.ncon]
    terrain_first = np.isin(pairs[:, 0], sim.terrain_geom_ids)
    terrain_second = np.isin(pairs[:, 1], sim.terrain_geom_ids)
    robot_geom = np.where(terrain_first, pairs[:, 1], pairs[:, 0])
    keep = terrain_first ^ terrain_second
    return np.flatnonzero(keep), robot_geom[keep]


def foot_positions_m(sim: SimModel, data: mujoco.MjData) -> np.ndarray:
    """Return the (4, 3) world positions of the foot spheres' centres."""
    return data.geom_xpos[sim.foot_geom_ids_sdk_legs].copy()


def feet_in_contact(sim: SimModel, data: mujoco.MjData) -> np.ndarray:
    """Return a (4,) bool: does each foot touch any terrain geom."""
    _, robot_geoms = _terrain_contacts(sim, data)
    return np.isin(sim.foot_geom_ids_sdk_legs, robot_geoms)


def feet_on_stone(sim: SimModel, data: mujoco.MjData, stone_index: int) -> np.ndarray:
    """Return a (4,) bool: is each foot touching terrain with its centre over that stone's top.

    "Over the top" uses the stone's top rectangle in x and y; touching terrain there means
    standing on the stone (gaps are deep) or on the box lying on it.
    """
    stone = sim.stones[stone_index]
    positions = foot_positions_m(sim, data)
    over = np.array([stone.covers_xy(float(p[0]), float(p[1])) for p in positions])
    return over & feet_in_contact(sim, data)


def body_geoms_touching_terrain(sim: SimModel, data: mujoco.MjData) -> tuple[str, ...]:
    """Return the names of the robot's non-foot geoms touching terrain (should be empty)."""
    _, robot_geoms = _terrain_contacts(sim, data)
    touching = np.intersect1d(robot_geoms, sim.body_geom_ids)
    return tuple(sim.model.geom(int(g)).name for g in touching)


def foot_contact_forces_n(sim: SimModel, data: mujoco.MjData) -> np.ndarray:
    """Return the (4,) total normal contact force on each foot from the terrain, N."""
    forces = np.zeros(len(sim.foot_geom_ids_sdk_legs))
    indices, robot_geoms = _terrain_contacts(sim, data)
    wrench = np.zeros(6)
    for contact_index, robot_geom in zip(indices, robot_geoms, strict=True):
        legs = np.flatnonzero(sim.foot_geom_ids_sdk_legs == robot_geom)
        if legs.size:
            mujoco.mj_contactForce(sim.model, data, int(contact_index), wrench)
            forces[legs[0]] += wrench[0]  # the contact frame's x axis is the normal
    return forces
