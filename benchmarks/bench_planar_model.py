"""Time the planar model's numeric methods (target: < 50 us per call).

Run: ``.venv/bin/python benchmarks/bench_planar_model.py``. Prints one line per method with the
median over repeats of the mean time per call, in microseconds.
"""

from __future__ import annotations

import statistics
import time
import timeit
from collections.abc import Callable

import numpy as np

from a1_robot import planar_casadi, planar_params
from a1_robot.planar_model import PlanarModel

CALLS_PER_REPEAT = 2000
REPEATS = 7
TARGET_US = 50.0


def _time_us(call: Callable[[], object]) -> float:
    timer = timeit.Timer(call)
    totals_s = timer.repeat(REPEATS, CALLS_PER_REPEAT)
    return statistics.median(t / CALLS_PER_REPEAT * 1e6 for t in totals_s)


def main() -> int:
    """Print the per-call times; return 1 if any exceeds the target."""
    start = time.perf_counter()
    planar_params.planar_params.cache_clear()
    planar_casadi.planar_functions.cache_clear()  # time the symbolic build too
    model = PlanarModel()
    build_s = time.perf_counter() - start
    rng = np.random.default_rng(0)
    q = np.array([0.0, 0.3, 0.1, 0.7, -1.4, 0.8, -1.5])
    v = rng.normal(size=7)
    tau = rng.normal(size=4)
    f = rng.normal(size=(2, 2))
    calls: dict[str, Callable[[], object]] = {
        "mass_matrix": lambda: model.mass_matrix(q),
        "nonlinear_effects": lambda: model.nonlinear_effects(q, v),
        "gravity": lambda: model.gravity(q),
        "foot_positions": lambda: model.foot_positions(q),
        "foot_jacobians": lambda: model.foot_jacobians(q),
        "foot_jacobian_dot_v": lambda: model.foot_jacobian_dot_v(q, v),
        "foot_velocities": lambda: model.foot_velocities(q, v),
        "knee_positions": lambda: model.knee_positions(q),
        "hip_positions": lambda: model.hip_positions(q),
        "trunk_corners": lambda: model.trunk_corners(q),
        "com_position": lambda: model.com_position(q),
        "com_velocity": lambda: model.com_velocity(q, v),
        "centroidal_angular_momentum": lambda: model.centroidal_angular_momentum(q, v),
        "actuation_matrix": model.actuation_matrix,
        "leg_joint_torques_from_force": lambda: model.leg_joint_torques_from_force(
            q, "front", f[0]
        ),
        "joint_torques_from_forces": lambda: model.joint_torques_from_forces(q, f),
        "dynamics_residual": lambda: model.dynamics_residual(q, v, v, tau, f),
        "forward_dynamics_with_contacts (both)": lambda: model.forward_dynamics_with_contacts(
            q, v, tau, (True, True)
        ),
    }
    print(f"model build (params + CasADi functions + buffers): {build_s * 1e3:.0f} ms")
    worst = 0.0
    for name, call in calls.items():
        us = _time_us(call)
        worst = max(worst, us)
        print(f"{name:40s} {us:7.2f} us")
    print(f"worst {worst:.2f} us (target < {TARGET_US:.0f} us)")
    return 0 if worst < TARGET_US else 1


if __name__ == "__main__":
    raise SystemExit(main())
