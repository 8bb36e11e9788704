"""``a1-jump plot BAG --out DIR``: PNGs of a recorded run, in the manner of the paper's figures.

Each figure reads only the bag (:mod:`a1_jump_bringup.bag_data`):

- ``com_path.png``: the trunk's x, z (ground truth where recorded, and the loop's state)
  against each reference's over the stones (markers), drawn to scale (equal axes). The trunk
  frame origin stands for the CoM, as in the planar model;
- ``pitch.png``: the loop's pitch against the reference's at the same phase clock;
- ``torques.png``: each leg's measured motor torques (tauEst) and commanded feed-forward,
  against the +-33.5 N m limit;
- ``grf.png``: the reference's ground reaction forces per leg pair and the measured foot
  forces (normal), and the reference's friction ratio |f_x| / f_z against the MPC's mu;
- ``estimator.png``: the loop's state (the estimator's) against the ground truth;
- ``loop_period.png``: the 1 kHz loop's period histogram (graph runs; a headless run's
  period is the harness's wall time per simulated tick).

:func:`plot_eval_success` draws ``a1-jump eval --plot``'s figure (success against distance,
height and payload over random courses) from the evaluation's figures, not from a bag.

``--video`` also renders ``run.mp4`` into the same directory (:mod:`a1_jump_bringup.bag_video`:
MuJoCo replaying the recorded trunk pose and joint angles); it needs an offscreen OpenGL
(``MUJOCO_GL`` egl or osmesa), and without one says so and exits 3, the PNGs written.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from a1_jump_bringup.bag_data import BagData, BagReadError, odometry_poses, read_bag
from a1_robot import interfaces
from a1_robot.interfaces import LOOP_LOW_CMD, LOOP_LOW_STATE, LOOP_TIMING, LOOP_TRACKER_STATE
from a1_robot.joint_order import LEGS_SDK
from a1_robot.orientation import rpy_from_quaternion

TORQUE_LIMIT_NM = 33.5
"""The A1 motor's limit (URDF effort)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's options."""
    parser.add_argument("bag", type=Path, help="a run's bag directory (metadata.yaml + .mcap)")
    parser.add_argument("--out", type=Path, default=None,
                        help="where the PNGs go (default: BAG/plots)")
    parser.add_argument("--video", action="store_true",
                        help="also render OUT/run.mp4 from MuJoCo (needs an offscreen OpenGL: "
                             "MUJOCO_GL egl or osmesa; exit 3 without one)")
    parser.add_argument("--fps", type=float, default=None,
                        help="the video's frames per second of robot time (default 30)")


def run(args: argparse.Namespace) -> int:
    """Plot the bag (and render its video); returns the exit status.

    0: written; 2: not a readable bag, or one without what a plot or a frame needs; 3: no
    offscreen OpenGL for ``--video`` (the PNGs are written).
    """
    from a1_jump_bringup.bag_video import DEFAULT_FPS, NoOffscreenGlError, VideoError, render_video

    out = args.out or args.bag / "plots"
    try:
        written = plot_bag(args.bag, out)
    except BagReadError as error:
        print(f"a1-jump plot: {error}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    if not args.video:
        return 0
    video = out / "run.mp4"
    try:
        frames = render_video(args.bag, video, args.fps or DEFAULT_FPS)
    except NoOffscreenGlError as error:
        print(f"a1-jump plot --video: no video: {error}", file=sys.stderr)
        return 3
    except (VideoError, BagReadError) as error:
        print(f"a1-jump plot --video: {error}", file=sys.stderr)
        return 2
    print(f"{video} ({frames} frames)")
    return 0


def _mu() -> float:
    from jump_mpc.mpc_settings import load_mpc_settings

    return float(load_mpc_settings().friction_coefficient)


def _reference_at(data: BagData, times: np.ndarray, tracker: np.ndarray,
                  channel: str) -> np.ndarray:
    """The ``channel`` of the reference each tracker sample follows, on its clock (NaN off)."""
    layout = interfaces.TRACKER_STATE_LAYOUT
    by_key = {reference.key: reference.samples() for _, reference in data.references}
    column = interfaces.JUMP_REFERENCE_CHANNELS.index(channel)
    out = np.full(len(times), np.nan)
    serial = tracker[:, layout.index("serial")]
    for i in np.flatnonzero(serial >= 0):
        key = (int(tracker[i, layout.index("jump_index")]),
               interfaces.JUMP_REFERENCE_KINDS[int(tracker[i, layout.index("kind")])])
        samples = by_key.get(key)
        if samples is None:
            continue
        t = tracker[i, layout.index("time_in_segment_s")]
        if samples[0, 0] <= t <= samples[-1, 0]:
            out[i] = np.interp(t, samples[:, 0], samples[:, column])
    return out


def _truth(data: BagData) -> tuple[np.ndarray, np.ndarray] | None:
    """Ground truth ``(times, [x, y, z, pitch])`` from ``/a1/ground_truth/odom``."""
    poses = odometry_poses(data, interfaces.GROUND_TRUTH_ODOM)
    if poses is None:
        return None
    stamps, positions, quaternions = poses
    pitch = [rpy_from_quaternion(quaternion)[1] for quaternion in quaternions]
    return stamps, np.column_stack((positions, pitch))


def plot_bag(bag: Path, out: Path) -> list[Path]:
    """Write the PNGs of the module docstring into ``out``; returns their paths.

    Raises:
        BagReadError: not a readable bag of this project, or one without the loop's topics.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_bag(bag)
    times, tracker = data.array(LOOP_TRACKER_STATE)
    if len(times) == 0:
        raise BagReadError(f"{bag}: no {LOOP_TRACKER_STATE.name}: not a run's bag")
    out.mkdir(parents=True, exist_ok=True)
    layout = interfaces.TRACKER_STATE_LAYOUT
    valid = tracker[:, layout.index("state_valid")] > 0.5
    x, z, pitch = (np.where(valid, tracker[:, layout.index(c)], np.nan)
                   for c in ("x_m", "z_m", "pitch_rad"))
    truth = _truth(data)
    written = []

    def save(fig: object, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    # CoM path over the stones
    fig, ax = plt.subplots(figsize=(12, 4))
    for _, msg in data.messages.get(interfaces.TERRAIN_STONES.name, [])[-1:]:
        for marker in msg.markers:
            cx, cz = marker.pose.position.x, marker.pose.position.z
            ax.add_patch(plt.Rectangle((cx - marker.scale.x / 2, cz - marker.scale.z / 2),
                                       marker.scale.x, marker.scale.z, color="0.8"))
    for index, (_, reference) in enumerate(data.references):
        ax.plot(reference.q[:, 0], reference.q[:, 1], "k--", lw=1,
                label="reference" if index == 0 else None)
    ax.plot(x, z, lw=1.2, label="loop state")
    if truth is not None:
        ax.plot(truth[1][:, 0], truth[1][:, 2], lw=1, alpha=0.8, label="ground truth")
    ax.set_aspect("equal")
    ax.set_ylim(-0.3, 0.7)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title("trunk path over the stones (to scale)")
    ax.legend(loc="upper left")
    save(fig, "com_path.png")

    # pitch against the reference
    fig, ax = plt.subplots(figsize=(10, 3.5))
    ax.plot(times, pitch, label="loop state")
    ax.plot(times, _reference_at(data, times, tracker, "pitch_rad"), "k--", label="reference")
    ax.set_xlabel("robot time [s]")
    ax.set_ylabel("pitch [rad] (+ nose down)")
    ax.legend()
    save(fig, "pitch.png")

    # joint torques per leg
    state_t, state = data.array(LOOP_LOW_STATE)
    cmd_t, cmd = data.array(LOOP_LOW_CMD)
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for leg_index, (ax, leg) in enumerate(zip(axes, LEGS_SDK, strict=True)):
        for joint in ("hip", "thigh", "calf"):
            motor = f"{leg}_{joint}"
            column = interfaces.LOW_STATE_LAYOUT.index(f"tau_est_{motor}_nm")
            line, = ax.plot(state_t, state[:, column], lw=0.8, label=f"{joint} tauEst")
            ff = interfaces.LOW_CMD_LAYOUT.index(f"tau_ff_{motor}_nm")
            ax.plot(cmd_t, cmd[:, ff], lw=0.6, ls=":", color=line.get_color(),
                    label=f"{joint} feed-forward")
        for limit in (-TORQUE_LIMIT_NM, TORQUE_LIMIT_NM):
            ax.axhline(limit, color="r", lw=0.8)
        ax.set_ylabel(f"{leg} [N m]")
        if leg_index == 0:
            ax.legend(ncol=6, fontsize=7, loc="upper left")
    axes[-1].set_xlabel("robot time [s]")
    save(fig, "torques.png")

    # ground reaction forces and friction ratio
    mu = _mu()
    fig, (forces, ratio) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    force = {leg: state[:, interfaces.LOW_STATE_LAYOUT.index(f"foot_force_{leg}_n")]
             for leg in LEGS_SDK}
    forces.plot(state_t, force["FR"] + force["FL"], lw=0.8, label="front feet, measured normal")
    forces.plot(state_t, force["RR"] + force["RL"], lw=0.8, label="rear feet, measured normal")
    for pair in ("front", "rear"):
        fz = _reference_at(data, times, tracker, f"f_{pair}_z_n")
        fx = _reference_at(data, times, tracker, f"f_{pair}_x_n")
        forces.plot(times, fz, "--", lw=1, label=f"{pair} pair reference f_z")
        forces.plot(times, fx, ":", lw=1, label=f"{pair} pair reference f_x")
        with np.errstate(invalid="ignore", divide="ignore"):
            loaded = fz > 10.0
            ratio.plot(times, np.where(loaded, np.abs(fx) / np.where(loaded, fz, 1.0), np.nan),
                       lw=1, label=f"{pair} |f_x| / f_z (reference)")
    forces.set_ylabel("force [N]")
    forces.legend(fontsize=7, ncol=3)
    ratio.axhline(mu, color="r", label=f"mu = {mu} (MPC)")
    ratio.set_ylim(0, 1.2 * max(mu, 0.1))
    ratio.set_ylabel("friction ratio")
    ratio.set_xlabel("robot time [s]")
    ratio.legend(fontsize=7)
    save(fig, "grf.png")

    # estimator against ground truth
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for ax, values, name, index in zip(axes, (x, z, pitch), ("x [m]", "z [m]", "pitch [rad]"),
                                       (0, 2, 3), strict=True):
        ax.plot(times, values, lw=1, label="loop state (estimator)")
        if truth is not None:
            ax.plot(truth[0], truth[1][:, index], lw=1, ls="--", label="ground truth")
        ax.set_ylabel(name)
    axes[0].legend()
    axes[-1].set_xlabel("robot time [s]")
    save(fig, "estimator.png")

    # loop period histogram
    period = data.column(LOOP_TIMING, "period_us")
    period = period[np.isfinite(period)]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if len(period):
        top = float(np.percentile(period, 99.9))
        ax.hist(np.clip(period, 0, top), bins=80)
        ax.set_title(f"loop period: p50 {np.percentile(period, 50):.0f} us, p99 "
                     f"{np.percentile(period, 99):.0f} us, max {period.max():.0f} us "
                     f"({len(period)} ticks)")
    ax.set_xlabel("period [us]")
    ax.set_ylabel("ticks")
    save(fig, "loop_period.png")
    return written


def plot_eval_success(figures: dict, path: Path) -> Path:
    """Write ``a1-jump eval --plot``'s PNG to ``path`` and return it.

    Each course's success against its mean distance [m], largest |height| [m] and payload [kg],
    with the rate per bin (five equal bins of each range), so a dependence on one parameter shows.

    ``figures`` is :func:`a1_jump_bringup.eval_cli.report`'s dict (its ``runs``, ``successes``,
    ``courses`` and ``wilson_95``). Here, with the run plots, so every figure of the project
    comes from one module.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = figures["runs"]
    success = np.array([run["summary"]["success"] for run in runs], dtype=float)
    axes_data = (
        ("mean distance [m]", [np.mean(r["course"]["distances_m"]) for r in runs]),
        ("largest |height| [m]", [np.max(np.abs(r["course"]["heights_m"])) for r in runs]),
        ("payload [kg]", [r["course"]["payload_kg"] for r in runs]),
    )
    figure, axes = plt.subplots(1, 3, figsize=(12, 3.5), sharey=True)
    for axis, (label, values) in zip(axes, axes_data, strict=True):
        values = np.asarray(values, dtype=float)
        axis.scatter(values, success + np.random.default_rng(0).uniform(-0.03, 0.03, len(values)),
                     s=10, alpha=0.5)
        if np.ptp(values) > 0:
            edges = np.linspace(values.min(), values.max(), 6)
            index = np.clip(np.digitize(values, edges) - 1, 0, len(edges) - 2)
            rates = [success[index == i].mean() if np.any(index == i) else np.nan
                     for i in range(len(edges) - 1)]
            axis.plot(0.5 * (edges[1:] + edges[:-1]), rates, "o-", color="C1",
                      label="success rate per bin")
        axis.set_xlabel(label)
        axis.set_ylim(-0.1, 1.1)
    axes[0].set_ylabel("success (1) / failure (0)")
    if axes[0].get_legend_handles_labels()[0]:  # no bins when every course has one value
        axes[0].legend(loc="lower left")
    low, high = figures["wilson_95"]
    figure.suptitle(f"{figures['successes']} of {figures['courses']} courses succeeded "
                    f"(95 % interval {100 * low:.0f}-{100 * high:.0f} %)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
