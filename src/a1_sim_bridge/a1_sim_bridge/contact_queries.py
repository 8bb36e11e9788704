"""Questions about a simulated state's contacts: which feet touch, where, and does the body touch.

These are the simulator's ground truth for the run criteria ("all four feet on the next stone",
"the trunk touches nothing") and for the LowState ``footForce`` field. Call after
``mj_step``/``mj_forward`` so ``data.contact`` is current. Leg order is SDK (FR, FL, RR, RL).

Speed: :func:`foot_contact_forces_n` and :func:`feet_in_contact` run once per simulated
millisecond, so the geom roles are looked up in a per-geom table (:class:`GeomRoles`, built once
per :class:`SimModel` and cached) instead of searched in the geom id lists on every call.
"""

from __future__ import annotations

import weakref
from collections.abc import Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

from a1_sim_bridge.mujoco_model import SimModel

TERRAIN_ROLE = -2
"""Role of a terrain geom (floor, stone column, box) in :attr:`GeomRoles.role`."""
OTHER_ROLE = -1
"""Role of any geom that is neither terrain nor a foot."""
BODY_ROLE = -3
"""Role of a robot geom that is not a foot (:attr:`SimModel.body_geom_ids`), in
:attr:`GeomRoles.kinds` only (:attr:`GeomRoles.role` gives it :data:`OTHER_ROLE`)."""


@dataclass(frozen=True, eq=False)
class GeomRoles:
    """What each geom of a model is, indexed by geom id.

    Attributes:
        role: (ngeom,) the SDK leg index 0..3 of a foot geom, :data:`TERRAIN_ROLE` or
            :data:`OTHER_ROLE`.
        terrain: (ngeom,) bool, the geom is terrain.
        kinds: ``role`` as plain ints, with the robot's non-foot geoms :data:`BODY_ROLE`: the
            per-contact lookup, as a tuple index costs a fraction of a numpy call.
    """

    role: np.ndarray
    terrain: np.ndarray
    kinds: tuple[int, ...]


_ROLES: weakref.WeakKeyDictionary[SimModel, GeomRoles] = weakref.WeakKeyDictionary()


def geom_roles(sim: SimModel) -> GeomRoles:
    """Return the geom role table of ``sim`` (built on the first call, then cached)."""
    roles = _ROLES.get(sim)
    if roles is None:
        role = np.full(sim.model.ngeom, OTHER_ROLE, dtype=np.intp)
        role[sim.terrain_geom_ids] = TERRAIN_ROLE
        feet = np.asarray(sim.foot_geom_ids_sdk_legs)
        if np.any(role[feet] == TERRAIN_ROLE):
            raise ValueError("a foot geom is also listed as terrain")
        role[feet] = np.arange(len(feet))
        role.flags.writeable = False
        terrain = role == TERRAIN_ROLE
        terrain.flags.writeable = False
        kinds = role.tolist()
        for geom in np.asarray(sim.body_geom_ids, dtype=np.intp).tolist():
            if kinds[geom] == OTHER_ROLE:
                kinds[geom] = BODY_ROLE
        roles = GeomRoles(role=role, terrain=terrain, kinds=tuple(kinds))
        _ROLES[sim] = roles
    return roles


def _terrain_contacts(sim: SimModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(contact_indices, robot_geom_of_each)`` of robot-terrain contacts."""
    if data.ncon == 0:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    pairs = np.asarray(data.contact.geom)[: data.ncon]
    terrain = geom_roles(sim).terrain[pairs]
    robot_geom = np.where(terrain[:, 0], pairs[:, 1], pairs[:, 0])
    keep = terrain[:, 0] ^ terrain[:, 1]
    return np.flatnonzero(keep), robot_geom[keep]


def foot_positions_m(sim: SimModel, data: mujoco.MjData) -> np.ndarray:
    """Return the (4, 3) world positions of the foot spheres' centres."""
    return data.geom_xpos[sim.foot_geom_ids_sdk_legs].copy()


def _foot_terrain_contacts(sim: SimModel, data: mujoco.MjData) -> Iterator[tuple[int, int]]:
    """Yield ``(contact index, SDK leg)`` of every foot-terrain contact.

    A plain loop over the (few) contacts: for 4-8 contacts it is several times faster than
    vectorized numpy, whose per-call overhead dominates at this size.
    """
    ncon = data.ncon
    if not ncon:
        return
    role = geom_roles(sim).role
    for index, (first, second) in enumerate(role[data.contact.geom[:ncon]].tolist()):
        if first == TERRAIN_ROLE and second >= 0:
            yield index, second
        elif second == TERRAIN_ROLE and first >= 0:
            yield index, first


def feet_in_contact(sim: SimModel, data: mujoco.MjData) -> np.ndarray:
    """Return a (4,) bool: does each foot touch any terrain geom."""
    touching = [False] * len(sim.foot_geom_ids_sdk_legs)
    for _, leg in _foot_terrain_contacts(sim, data):
        touching[leg] = True
    return np.array(touching)


def terrain_touches(sim: SimModel, data: mujoco.MjData) -> tuple[list[bool], list[int]]:
    """Return ``(feet, body)``: the feet touching terrain, and the body geoms' terrain contacts.

    ``feet`` (4,) per SDK leg; ``body`` the indices (ascending) of the contacts between terrain
    and a robot geom that is not a foot. Both of the judge's per-step questions in one plain
    pass over the (few) contacts.
    """
    feet = [False] * len(sim.foot_geom_ids_sdk_legs)
    body: list[int] = []
    ncon = data.ncon
    if not ncon:
        return feet, body
    kinds = geom_roles(sim).kinds
    for index, (first, second) in enumerate(data.contact.geom[:ncon].tolist()):
        first, second = kinds[first], kinds[second]
        if first == TERRAIN_ROLE:
            first, second = second, first
        elif second != TERRAIN_ROLE:
            continue
        if first >= 0:
            feet[first] = True
        elif first == BODY_ROLE:
            body.append(index)
    return feet, body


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
    forces = [0.0] * len(sim.foot_geom_ids_sdk_legs)
    ncon = data.ncon
    if not ncon:
        return np.array(forces)
    model = sim.model
    wrench = np.zeros(6)
    kinds = geom_roles(sim).kinds
    # the loop of _foot_terrain_contacts inline (once per step: the generator's own cost shows)
    for index, (first, second) in enumerate(data.contact.geom[:ncon].tolist()):
        first, second = kinds[first], kinds[second]
        if first == TERRAIN_ROLE and second >= 0:
            leg = second
        elif second == TERRAIN_ROLE and first >= 0:
            leg = first
        else:
            continue
        mujoco.mj_contactForce(model, data, index, wrench)
        forces[leg] += wrench.item(0)  # the contact frame's x axis is the normal
    return np.array(forces)
