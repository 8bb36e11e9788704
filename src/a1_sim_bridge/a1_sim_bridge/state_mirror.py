"""A private copy of a running simulation for a reader in another thread (MuJoCo's viewer).

The lockstep thread steps :class:`~a1_sim_bridge.sim_core.SimCore`'s model and data under the
server lock; a reader that worked on them directly would have to hold that lock for as long
as it reads (MuJoCo's passive viewer ``sync`` also waits for its render thread, up to a
frame). A :class:`StateMirror` splits that in two: :meth:`StateMirror.copy_from` copies the
state (a few small arrays, microseconds) under the lock, and :meth:`StateMirror.refresh`
recomputes the derived quantities (positions, contacts) on the copy outside it. The mirror has
its own model too, so nothing the reader does (a viewer's mouse perturbation, an option
toggled in its UI) reaches the simulation.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np


class StateMirror:
    """A model copy and a data of its own, updated from a simulation's state on request."""

    def __init__(self, model: mujoco.MjModel) -> None:
        """Copy ``model`` (a deep copy: later changes to either do not reach the other)."""
        self.model: mujoco.MjModel = copy.copy(model)
        self.data = mujoco.MjData(self.model)

    def copy_from(self, data: mujoco.MjData) -> None:
        """Copy the state of ``data`` (time, qpos, qvel, act); hold its owner's lock meanwhile.

        ``data`` must belong to a model of the same structure as the mirror's.
        """
        mirror = self.data
        mirror.time = data.time
        np.copyto(mirror.qpos, data.qpos)
        np.copyto(mirror.qvel, data.qvel)
        np.copyto(mirror.act, data.act)

    def refresh(self) -> None:
        """Recompute the copy's kinematics and contacts from its state (no lock needed)."""
        mujoco.mj_forward(self.model, self.data)
