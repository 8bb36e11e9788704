"""Time the PD node's state estimator per update (target: well under 100 us at 1 kHz).

Run: ``.venv/bin/python benchmarks/bench_state_estimator.py``. Records the LowStates of the
committed 0.6 m jump in MuJoCo (stance, push-off on the rear pair, flight, touchdowns, standing
again; PD + feed-forward through ``SimCore``), then replays them through a fresh estimator
``REPEATS`` times, timing every update. Prints the median, 99th percentile and maximum per
update, overall and by what the update did (both pairs, one pair, no pair in the Kalman
update; a rejected state), in microseconds. Exit status 1 if the overall median exceeds the
target.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from a1_robot.course import course_from_mapping
from a1_robot.joint_order import LEGS_SDK, NUM_MOTORS
from a1_robot.lowlevel import LowCmd, LowState
from a1_sim_bridge.mujoco_model import build_sim_model
from a1_sim_bridge.sim_core import SimCore
from joint_pd_bridge.estimator_settings import load_estimator_settings
from joint_pd_bridge.state_estimator import StateEstimator, UpdateStatus
from jump_planner.gait_file import load_gait

GAITS_DIR = Path(__file__).resolve().parents[1] / "gaits"
REPEATS = 10
TARGET_US = 100.0
PERIOD_S = 0.001


def _planar_to_sdk(per_pair: np.ndarray) -> np.ndarray:
    out = np.zeros(NUM_MOTORS)
    for i, leg in enumerate(LEGS_SDK):
        j = 0 if leg.startswith("F") else 2
        out[3 * i + 1 : 3 * i + 3] = per_pair[j : j + 2]
    return out


def record_jump_states() -> list[LowState]:
    """Return the LowStates of the 0.6 m start + stop gait played in MuJoCo."""
    course = course_from_mapping({"distances_m": [0.6], "flat_ground": True}, "bench")
    core = SimCore(build_sim_model(course))
    kp, kd = core.sim.robot.standing_gains_sdk()
    start = load_gait(GAITS_DIR / "start_D0.60.npz")
    stop = load_gait(GAITS_DIR / "stop_D0.60.npz")
    samples = [(start, i) for i in range(start.num_samples - 1)]
    samples += [(stop, i) for i in range(stop.num_samples)]
    states = []
    for gait, i in samples:
        cmd = LowCmd()
        cmd.q[:NUM_MOTORS] = _planar_to_sdk(gait.q[i, 3:])
        cmd.dq[:NUM_MOTORS] = _planar_to_sdk(gait.dq[i, 3:])
        cmd.tau[:NUM_MOTORS] = _planar_to_sdk(gait.tau[i])
        cmd.kp[:NUM_MOTORS] = kp
        cmd.kd[:NUM_MOTORS] = kd
        states.append(core.step(cmd))
    return states


def _category(status: UpdateStatus, stance_used: np.ndarray) -> str:
    if not status.accepted:
        return "rejected state"
    return {2: "both pairs in update", 1: "one pair in update", 0: "no pair (flight)"}[
        int(stance_used.sum())
    ]


def main() -> int:
    """Print the per-update times; return 1 if the overall median exceeds the target."""
    states = record_jump_states()
    # every 50th state duplicated: a stale state, rejected
    sequence = [s for k, s in enumerate(states) for _ in range(2 if k % 50 == 25 else 1)]
    estimator = StateEstimator(load_estimator_settings(), PERIOD_S)
    times_us: dict[str, list[float]] = {}
    overall: list[float] = []
    for _ in range(REPEATS):
        estimator.reset()
        for state in sequence:
            start = time.perf_counter_ns()
            estimate = estimator.update(state)
            elapsed_us = (time.perf_counter_ns() - start) * 1e-3
            overall.append(elapsed_us)
            times_us.setdefault(_category(estimate.status, estimate.stance_used), []).append(
                elapsed_us
            )
    print(f"state estimator update, {len(sequence)} LowStates x {REPEATS} replays "
          f"(0.6 m jump in MuJoCo), microseconds:")
    print(f"  {'':24s} {'median':>8s} {'p99':>8s} {'max':>8s} {'count':>7s}")
    for name, values in [("all updates", overall), *sorted(times_us.items())]:
        array = np.array(values)
        print(f"  {name:24s} {np.median(array):8.1f} {np.percentile(array, 99):8.1f} "
              f"{array.max():8.1f} {array.size:7d}")
    median = float(np.median(overall))
    verdict = "OK" if median < TARGET_US else "TOO SLOW"
    print(f"target: median < {TARGET_US:.0f} us -> {verdict}")
    return 0 if median < TARGET_US else 1


if __name__ == "__main__":
    raise SystemExit(main())
