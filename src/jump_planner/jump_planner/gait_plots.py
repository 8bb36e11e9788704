"""PNG plots of one gait: joint angles, torques against limits, GRFs and friction, stick figures.

matplotlib with the Agg backend (no display needed). Used by ``a1-jump plot-gait``.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from a1_robot.planar_model import PLANAR_JOINTS, PlanarModel
from jump_planner.gait_file import Gait

STICK_FRAMES = 14
"""Number of poses in the stick-figure strip."""
MIN_NORMAL_FORCE_FOR_RATIO_N = 5.0
"""The friction ratio |fx|/fz is plotted only where fz exceeds this (it is 0/0 in the air)."""


def _shade_phases(ax: plt.Axes, gait: Gait) -> None:
    colors = {"front_contact": "#d8e8ff", "double_contact": "#d8f5d8", "rear_contact": "#ffe8cc",
              "flight": "#ffffff"}
    for phase in gait.meta["phases"]:
        ax.axvspan(phase["start_s"], phase["start_s"] + phase["duration_s"],
                   color=colors.get(phase["name"], "#eeeeee"), zorder=0, lw=0)


def _title(gait: Gait, what: str) -> str:
    return f"{gait.kind} D = {gait.distance_m:.2f} m: {what}"


def plot_joint_angles(gait: Gait, model: PlanarModel, path: Path) -> Path:
    """Joint angles and speeds against their limits."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    lower, upper = model.params.joint_lower_rad, model.params.joint_upper_rad
    for j, name in enumerate(PLANAR_JOINTS):
        (line,) = axes[0].plot(gait.t, gait.q[:, 3 + j], label=name)
        for bound in (lower[j], upper[j]):
            if "calf" in name:
                axes[0].axhline(bound, color=line.get_color(), ls=":", lw=0.8)
        axes[1].plot(gait.t, gait.dq[:, 3 + j], color=line.get_color(), label=name)
    vmax = model.params.joint_velocity_limit_rad_s[0]
    for sign in (-1, 1):
        axes[1].axhline(sign * vmax, color="k", ls="--", lw=0.8)
    axes[0].set_ylabel("angle [rad] (dotted: calf range)")
    axes[1].set_ylabel("speed [rad/s] (dashed: limit)")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(ncol=4, fontsize=8)
    axes[0].set_title(_title(gait, "joint angles (shaded: front / double / rear contact)"))
    for ax in axes:
        _shade_phases(ax, gait)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_stick_figures(gait: Gait, model: PlanarModel, path: Path) -> Path:
    """A strip of poses along the jump, over the stones' tops."""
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
    span = float(gait.meta["foot_span_m"])
    margin = 0.05
    # Front edges of the stones in view: the one stood or landed on at x = 0, and the next one.
    stone_x = [0.0] if gait.kind == "stop" else [0.0, gait.distance_m]
    for x_front in stone_x:
        ax.fill_between([x_front - span - margin, x_front + margin], [-0.15, -0.15], [0.0, 0.0],
                        color="0.6", zorder=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(_title(gait, "poses (purple -> yellow), stones in grey"))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
