"""PNG plots of one gait: joint angles, torques against limits, GRFs and friction, stick figures.

matplotlib with the Agg backend (no display needed). Used by ``a1-jump plot-gait``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from a1_robot.course import DEFAULT_MARGIN_M, Stone, course_from_mapping
from a1_robot.planar_model import PLANAR_JOINTS, PlanarModel
from jump_planner.gait_file import Gait

STICK_FRAMES = 14
"""Number of poses in the stick-figure strip."""
MIN_NORMAL_FORCE_FOR_RATIO_N = 5.0
"""The friction ratio |fx|/fz is plotted only where fz exceeds this (it is 0/0 in the air)."""
STONE_DRAWN_DEPTH_M = 0.15
"""How far below its top a stone is drawn (gaps are deep; this is only the picture)."""
PNG_DPI = 110


def _save(fig: plt.Figure, path: Path, **savefig_options: Any) -> Path:
    """Lay out, write and close ``fig``; return ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=PNG_DPI, **savefig_options)
    plt.close(fig)
    return path


def _shade_phases(ax: plt.Axes, gait: Gait) -> None:
    colors = {"front_contact": "#d8e8ff", "double_contact": "#d8f5d8", "rear_contact": "#ffe8cc",
              "flight": "#ffffff"}
    for phase in gait.meta["phases"]:
        ax.axvspan(phase["start_s"], phase["start_s"] + phase["duration_s"],
                   color=colors.get(phase["name"], "#eeeeee"), zorder=0, lw=0)


def _title(gait: Gait, what: str) -> str:
    return f"{gait.kind} D = {gait.distance_m:.2f} m: {what}"


def plot_joint_angles(gait: Gait, model: PlanarModel, path: Path) -> Path:
    """Thigh and calf angles against their ranges, and joint speeds against their limit."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
    lower, upper = model.params.joint_lower_rad, model.params.joint_upper_rad
    for j, name in enumerate(PLANAR_JOINTS):
        ax = axes[0] if "thigh" in name else axes[1]
        color = f"C{j}"
        ax.plot(gait.t, gait.q[:, 3 + j], color=color, label=name)
        for bound in (lower[j], upper[j]):
            ax.axhline(bound, color=color, ls=":", lw=0.8)
        axes[2].plot(gait.t, gait.dq[:, 3 + j], color=color, label=name)
    vmax = model.params.joint_velocity_limit_rad_s[0]
    for sign in (-1, 1):
        axes[2].axhline(sign * vmax, color="k", ls="--", lw=0.8)
    axes[0].set_ylabel("thigh [rad] (dotted: range)")
    axes[1].set_ylabel("calf [rad] (dotted: range)")
    axes[2].set_ylabel("speed [rad/s] (dashed: limit)")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.legend(ncol=4, fontsize=8)
    axes[0].set_title(_title(gait, "joint angles (shaded: front / double / rear contact)"))
    for ax in axes:
        _shade_phases(ax, gait)
        ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_torques(gait: Gait, model: PlanarModel, path: Path) -> Path:
    """Per-motor torques against the motor limit."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for j, name in enumerate(PLANAR_JOINTS):
        ax.step(gait.t, gait.tau[:, j], where="post", label=name)
    limit = model.params.joint_torque_limit_nm[0]
    for sign in (-1, 1):
        ax.axhline(sign * limit, color="k", ls="--", lw=0.8, label="limit" if sign > 0 else None)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("per-motor torque [N m]")
    ax.set_title(_title(gait, "torques"))
    ax.legend(ncol=5, fontsize=8)
    _shade_phases(ax, gait)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_forces(gait: Gait, path: Path) -> Path:
    """Ground reaction forces of each pair and the friction ratio against mu."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    mu = float(gait.meta["friction_coefficient"])
    for leg, name in enumerate(("front", "rear")):
        fx, fz = gait.f[:, 2 * leg], gait.f[:, 2 * leg + 1]
        (line,) = axes[0].step(gait.t, fz, where="post", label=f"{name} fz")
        axes[0].step(gait.t, fx, where="post", ls="--", color=line.get_color(), label=f"{name} fx")
        ratio = np.full_like(fz, np.nan)
        loaded = fz > MIN_NORMAL_FORCE_FOR_RATIO_N
        ratio[loaded] = np.abs(fx[loaded]) / fz[loaded]
        axes[1].step(gait.t, ratio, where="post", color=line.get_color(), label=f"{name} |fx|/fz")
    axes[0].axhline(float(gait.meta["normal_force_max_n"]), color="k", ls="--", lw=0.8,
                    label="fz max")
    axes[1].axhline(mu, color="k", ls="--", lw=0.8, label=f"mu = {mu}")
    axes[0].set_ylabel("pair force, world [N]")
    axes[1].set_ylabel("|fx| / fz")
    axes[1].set_ylim(0.0, 1.2 * mu)
    axes[1].set_xlabel("t [s]")
    axes[0].set_title(_title(gait, "ground reaction forces"))
    for ax in axes:
        ax.legend(ncol=3, fontsize=8)
        _shade_phases(ax, gait)
        ax.grid(alpha=0.3)
    return _save(fig, path)


def stones_in_view(gait: Gait, margin_m: float = DEFAULT_MARGIN_M) -> list[Stone]:
    """Return the stones a gait is about, in its coordinates (front foothold of ``x = 0``).

    The geometry is the course module's (:func:`a1_robot.course.stone_top_length_m`, footholds
    at the centre +- d / 2) for the gait's foot span and ``margin_m``: the stone stood or
    landed on at ``x = 0`` and, unless the gait is a stop, the next one ``D`` ahead.
    """
    span = float(gait.meta["foot_span_m"])
    course = course_from_mapping({"distances_m": [gait.distance_m], "margin_m": margin_m},
                                 f"<stones of {gait.kind} D = {gait.distance_m} m>")
    stones = course.stones(span)
    shift = -stones[0].front_foothold_x_m
    shifted = [
        dataclasses.replace(s, center_x_m=s.center_x_m + shift,
                            front_foothold_x_m=s.front_foothold_x_m + shift,
                            rear_foothold_x_m=s.rear_foothold_x_m + shift)
        for s in stones
    ]
    return shifted[:1] if gait.kind == "stop" else shifted


def plot_stick_figures(gait: Gait, model: PlanarModel, path: Path,
                       margin_m: float = DEFAULT_MARGIN_M) -> Path:
    """A strip of poses along the jump, over the stones' tops (course geometry, ``margin_m``)."""
    fig, ax = plt.subplots(figsize=(12, 4))
    indices = np.linspace(0, gait.num_samples - 1, STICK_FRAMES).round().astype(int)
    cmap = plt.get_cmap("viridis")
    for n, i in enumerate(indices):
        color = cmap(n / max(1, len(indices) - 1))
        q = gait.q[i]
        corners = model.trunk_corners(q)
        box = np.vstack((corners, corners[:1]))
        ax.plot(box[:, 0], box[:, 1], color=color, lw=1.2)
        hips, knees, feet = model.hip_positions(q), model.knee_positions(q), model.foot_positions(q)
        for leg in range(2):
            chain = np.vstack((hips[leg], knees[leg], feet[leg]))
            ax.plot(chain[:, 0], chain[:, 1], color=color, lw=1.5, marker="o", ms=2)
    for stone in stones_in_view(gait, margin_m):
        ax.fill_between([stone.x_min_m, stone.x_max_m],
                        [stone.top_z_m - STONE_DRAWN_DEPTH_M] * 2, [stone.top_z_m] * 2,
                        color="0.6", zorder=0)
        ax.plot([stone.rear_foothold_x_m, stone.front_foothold_x_m],
                [stone.top_z_m] * 2, "kx", ms=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(_title(gait, "poses (purple -> yellow), stones in grey, footholds x"))
    ax.grid(alpha=0.3)
    # The equal aspect narrows the axes inside the figure: crop the blank sides off the PNG.
    return _save(fig, path, bbox_inches="tight", pad_inches=0.1)


def plot_gait(gait: Gait, out_dir: str | Path, model: PlanarModel | None = None) -> list[Path]:
    """Write the four PNGs of ``gait`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = PlanarModel() if model is None else model
    stem = f"{gait.kind}_D{gait.distance_m:.2f}"
    return [
        plot_joint_angles(gait, model, out / f"{stem}_joints.png"),
        plot_torques(gait, model, out / f"{stem}_torques.png"),
        plot_forces(gait, out / f"{stem}_forces.png"),
        plot_stick_figures(gait, model, out / f"{stem}_sticks.png"),
    ]
