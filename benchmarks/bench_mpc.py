"""Per-solve time of the jumping MPC (QP build + OSQP) over every 30 Hz solve of a stance.

For each periodic gait, the MPC solves at every 1/30 s of the stance (touchdown to take-off) from
the reference state plus a perturbation (CoM +2 cm z, pitch +0.05 rad, vx -0.1 m/s, decaying
linearly to 0 at the take-off, so bounds become active and the warm start is exercised), repeated
``--repeats`` times with a fresh MPC each time; the first solve of each run is cold. Prints p50,
p99 and max of the whole solve (horizon + QP build + OSQP + torque map) and of OSQP alone, their
ratio, and the iterations. Target: p99 well under the 33 ms period (aim < 2 ms), and the whole
solve within 2x of OSQP alone (the build must not dominate).

    .venv/bin/python benchmarks/bench_mpc.py [--repeats 50] [--rate-hz 30] [--horizon 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from a1_robot.config_paths import data_dir
from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import JumpReference
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_settings import load_mpc_settings

TARGET_P99_S = 2e-3
TARGET_RATIO = 2.0
"""Whole solve over OSQP alone, at the median."""
PERTURBATION = np.array([0.0, 0.02, 0.05, -0.1, 0.0, 0.0, 0.0])


def _percentiles(values: list[float]) -> str:
    p50, p99 = np.percentile(values, [50, 99])
    return f"p50 {p50 * 1e3:6.3f}  p99 {p99 * 1e3:6.3f}  max {max(values) * 1e3:6.3f} ms"


def main() -> int:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50, help="runs over each stance")
    parser.add_argument("--rate-hz", type=float, default=30.0)
    parser.add_argument("--horizon", type=int, default=10)
    args = parser.parse_args()
    model = PlanarModel()
    settings = load_mpc_settings()
    gaits = sorted(data_dir("gaits", "jump_planner", "*.npz").glob("periodic_D*.npz"))
    total, osqp_only, iterations, prepare, failures = [], [], [], [], 0
    for path in gaits:
        gait = np.load(path)
        started = time.perf_counter()
        reference = JumpReference(model, gait["t"], gait["q"], gait["dq"], gait["f"],
                                  gait["contact"], tau_nm=gait["tau"])
        prepare.append(time.perf_counter() - started)
        takeoff = reference.takeoff_time_s
        solve_times = np.arange(0.0, takeoff, 1.0 / args.rate_hz)
        for _ in range(args.repeats):
            mpc = JumpingMpc(model, settings, args.rate_hz, args.horizon)
            for t in solve_times:
                x = reference.state_at(t) + PERTURBATION * (1.0 - t / takeoff)
                result = mpc.solve_srb_state(reference, t, x, gait["q"][round(t * 1000)])
                failures += not result.ok
                total.append(result.solve_time_s)
                osqp_only.append(result.osqp_time_s)
                iterations.append(result.iterations)
    print(f"{len(gaits)} periodic gaits x {args.repeats} runs x stance solves at "
          f"{args.rate_hz:g} Hz, N = {args.horizon}: {len(total)} solves, {failures} failed")
    print(f"reference preparation (once per jump): {_percentiles(prepare)}")
    print(f"whole solve (build + OSQP):            {_percentiles(total)}")
    print(f"OSQP alone:                            {_percentiles(osqp_only)}")
    ratios = np.percentile(total, [50, 99]) / np.percentile(osqp_only, [50, 99])
    print(f"solve / OSQP alone:                    p50 {ratios[0]:6.2f}  p99 {ratios[1]:6.2f} "
          f"(target p50 <= {TARGET_RATIO:g})")
    its = np.asarray(iterations)
    print(f"OSQP iterations: median {np.median(its):.0f}, p99 {np.percentile(its, 99):.0f}, "
          f"max {its.max()}")
    p99 = float(np.percentile(total, 99))
    verdict = "OK" if p99 < TARGET_P99_S else "TOO SLOW"
    print(f"p99 {p99 * 1e3:.3f} ms (target < {TARGET_P99_S * 1e3:.0f} ms, period "
          f"{1e3 / args.rate_hz:.1f} ms): {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
