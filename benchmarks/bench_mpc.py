"""Per-solve time of the jumping MPC (state, horizon, QP build, OSQP, torque map) over the stances.

Each repeat is a run as the MPC runner sees one: one MPC, reset at the run's start, then the
four periodic gaits' jumps in turn, each from its own freshly prepared reference (as a jump's
reference arrives from the planner and the runner prepares it for the MPC's step, its time
counted apart), solved at every 1/30 s of
its stance (touchdown to take-off) through ``JumpingMpc.solve`` as the MPC runner calls it (the
planar state in, the SRB state computed inside the timed solve), from the reference's planar
state plus a perturbation (trunk +2 cm z, pitch +0.05 rad, vx -0.1 m/s, decaying linearly to 0
at the take-off, so bounds become active and the warm start is exercised). The first solve of a
run is cold; a jump's first solve starts from the previous jump's last solution, as in the
runner. ``--repeats`` runs. Prints p50, p99 and max of the whole solve (wall clock, and the
solving thread's CPU time, which leaves out the preemption of a loaded machine), of OSQP alone
(its own run time: update + solve), their ratio, and the iterations. Targets: p99 under 2 ms
(the 33 ms period), and the whole solve within 2x of OSQP alone (the build must not dominate).

    .venv/bin/python benchmarks/bench_mpc.py [--repeats 50] [--rate-hz 30] [--horizon 10]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from a1_robot.config_paths import data_dir
from a1_robot.planar_model import PlanarModel
from jump_mpc.horizon_reference import HorizonTable
from jump_mpc.jumping_mpc import JumpingMpc
from jump_mpc.mpc_settings import load_mpc_settings
from jump_planner.gait_file import load_gait

TARGET_P99_S = 2e-3
TARGET_RATIO = 2.0
"""Whole solve over OSQP alone, at the median."""
PERTURBATION_Q = np.array([0.0, 0.02, 0.05, 0.0, 0.0, 0.0, 0.0])
"""Added to the planar ``q`` (7,) at the touchdown: trunk z (m) and pitch (rad)."""
PERTURBATION_V = np.array([-0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
"""Added to the planar ``v`` (7,) at the touchdown: trunk vx (m/s)."""


def _percentiles(values: list[float]) -> str:
    p50, p99 = np.percentile(values, [50, 99])
    return f"p50 {p50 * 1e3:6.3f}  p99 {p99 * 1e3:6.3f}  max {max(values) * 1e3:6.3f} ms"


def main() -> int:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50, help="runs over the four gaits")
    parser.add_argument("--rate-hz", type=float, default=30.0)
    parser.add_argument("--horizon", type=int, default=10)
    args = parser.parse_args()
    model = PlanarModel()
    settings = load_mpc_settings()
    paths = sorted(data_dir("gaits", "jump_planner", "*.npz").glob("periodic_D*.npz"))
    gaits = [load_gait(path, model) for path in paths]
    references = [gait.placed(0, 0.0, 0.0, distance_m=gait.distance_m) for gait in gaits]
    total, cpu, osqp_only, iterations, prepare, failures = [], [], [], [], [], 0
    mpc = JumpingMpc(model, settings, args.rate_hz, args.horizon)
    for _ in range(args.repeats):
        mpc.reset()
        for reference in references:
            started = time.perf_counter()
            table = HorizonTable(model, reference, mpc.step_s)
            prepare.append(time.perf_counter() - started)
            takeoff = reference.takeoff_time_s
            for t in np.arange(0.0, takeoff, 1.0 / args.rate_hz).tolist():
                sample = reference.sample_index(t)
                decay = 1.0 - t / takeoff
                q = reference.q[sample] + PERTURBATION_Q * decay
                v = reference.dq[sample] + PERTURBATION_V * decay
                started_cpu = time.thread_time()
                result = mpc.solve(table, t, q, v)
                cpu.append(time.thread_time() - started_cpu)
                failures += not result.ok
                total.append(result.solve_time_s)
                osqp_only.append(result.osqp_time_s)
                iterations.append(result.iterations)
    print(f"{len(references)} periodic gaits x {args.repeats} runs x stance solves at "
          f"{args.rate_hz:g} Hz, N = {args.horizon}: {len(total)} solves, {failures} failed")
    print(f"reference preparation (once per jump): {_percentiles(prepare)}")
    print(f"whole solve (state, build, OSQP, map): {_percentiles(total)}")
    print(f"whole solve, thread CPU time:          {_percentiles(cpu)}")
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
