"""The per-jump table and the run summary, the same for a graph run and a headless one.

Both work on plain data: the jump records as :meth:`a1_sim_bridge.run_judge.JumpRecord.to_dict`
gives them (the headless harness directly, sim_node as JSON on ``/evaluation/summary``), so the
two modes print and write the same thing. The table fits 120 columns; the README explains each
column (``Running a course``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

SUMMARY_KEYS = (
    "course", "mode", "state", "success", "failure", "jumps_planned", "jumps_completed",
    "landing_error_m", "torque", "max_friction_ratio", "pitch_rmse_rad", "lateral_drift_m",
    "mpc_solve_ms", "pd_period_us", "pd_compute_us", "real_time_factor", "bag",
)
"""The summary JSON's keys, in order (``a1-jump run --summary``)."""

TABLE_WIDTH = 120
"""Columns a row may take (a terminal's default 120); body contacts beyond it are counted."""
TABLE_HEADER = (
    "jump kind       D_m front_x  FR_cm  FL_cm  rear_x  RR_cm  RL_cm max_cm pitch_deg "
    "law_Nm  sat landed body / calf tips"
)


def _cm(value: float | None) -> str:
    return "   nan" if value is None or not math.isfinite(value) else f"{100 * value:+6.1f}"


def jump_row(jump: dict) -> str:
    """Return one table row of a jump record (``JumpRecord.to_dict``)."""
    x = [math.nan if v is None else v for v in jump["landed_x_m"]]
    front, rear = jump["target_front_x_m"], jump["target_rear_x_m"]
    errors = [x[0] - front, x[1] - front, x[2] - rear, x[3] - rear]
    pitch = jump["takeoff_pitch_error_rad"]
    pitch_text = "      nan" if pitch is None else f"{math.degrees(pitch):+9.1f}"
    tips = ",".join(sorted({name.split("_")[0] for name in jump["calf_tip_contacts"]})) or "-"
    row = (
        f"{jump['from_stone']:4d} {jump['kind']:8s} {jump['distance_m']:5.3f} {front:7.3f} "
        f"{_cm(errors[0])} {_cm(errors[1])} {rear:7.3f} {_cm(errors[2])} {_cm(errors[3])} "
        f"{_abs_cm(jump['landing_error_m'])} {pitch_text} {jump['max_abs_law_nm']:6.1f} "
        f"{jump['saturated_ticks']:4d} {'yes' if jump['landed'] else 'NO':>6s} "
    )
    return row + _fitted(list(jump["body_contacts"]), TABLE_WIDTH - len(row) - len(tips) - 3) + (
        f" / {tips}")


def _abs_cm(value: float | None) -> str:
    return "   nan" if value is None or not math.isfinite(value) else f"{100 * value:6.1f}"


def _fitted(names: list[str], width: int) -> str:
    """``names`` joined by commas within ``width`` characters, the rest counted (``+2``)."""
    if not names:
        return "-"
    for shown in range(len(names), 0, -1):
        text = ",".join(names[:shown]) + (f",+{len(names) - shown}" if shown < len(names) else "")
        if len(text) <= width:
            return text
    return f"+{len(names)}"


def percentiles(values: Sequence[float], scale: float, names: Sequence[str]) -> dict | None:
    """Return ``{name: value * scale}`` for ``p50``, ``p99``, ``max`` of ``values`` (or None)."""
    if len(values) == 0:
        return None
    array = np.asarray(values, dtype=np.float64) * scale
    stats = {"p50": float(np.percentile(array, 50)), "p99": float(np.percentile(array, 99)),
             "max": float(array.max())}
    return {name: round(stats[name], 3) for name in names}


def run_summary(
    *,
    course: str,
    mode: str,
    state: str,
    jumps: list[dict],
    jumps_planned: int,
    failures: list[str],
    max_asked_nm: float,
    saturated_fraction: float,
    max_friction_ratio: float,
    pitch_rmse_rad: float,
    lateral_drift_m: float,
    mpc_solve_ms: dict | None,
    pd_period_us: dict | None,
    pd_compute_us: dict | None,
    real_time_factor: float,
    bag: str | None = None,
) -> dict:
    """Return the summary of one run (:data:`SUMMARY_KEYS`; the README's contract).

    ``jumps_completed`` counts the jumps that landed all four feet on their stone with no body
    contact; ``landing_error_m`` is per jump the largest |x| distance of a foot from its
    foothold (``None`` for a foot that never landed).
    """
    completed = sum(1 for j in jumps if j["landed"] and not j["body_contacts"])

    def finite(value: float) -> float | None:
        return None if value is None or not math.isfinite(value) else round(float(value), 6)

    summary = {
        "course": course, "mode": mode, "state": state, "success": not failures,
        "failure": "; ".join(failures) if failures else None,
        "jumps_planned": jumps_planned, "jumps_completed": completed,
        "landing_error_m": [finite(j["landing_error_m"]) for j in jumps],
        "torque": {"max_asked_nm": round(max_asked_nm, 3),
                   "saturated_fraction": round(saturated_fraction, 6)},
        "max_friction_ratio": finite(max_friction_ratio),
        "pitch_rmse_rad": finite(pitch_rmse_rad), "lateral_drift_m": finite(lateral_drift_m),
        "mpc_solve_ms": mpc_solve_ms, "pd_period_us": pd_period_us,
        "pd_compute_us": pd_compute_us, "real_time_factor": finite(real_time_factor),
        "bag": bag,
    }
    return summary


def format_summary(summary: dict) -> str:
    """Return the summary's closing lines (the verdict last)."""
    torque = summary["torque"]
    lines = [
        f"{summary['course']} ({summary['mode']}, state: {summary['state']}): "
        f"{summary['jumps_completed']} of {summary['jumps_planned']} jumps landed; motor law "
        f"peak {torque['max_asked_nm']:.1f} N m, {100 * torque['saturated_fraction']:.2f} % of "
        f"motor-ticks beyond 33.5 N m (clamped); lateral drift "
        f"{_cm(summary['lateral_drift_m']).strip()} cm; pitch RMSE "
        f"{math.nan if summary['pitch_rmse_rad'] is None else summary['pitch_rmse_rad']:.3f} rad",
    ]
    if summary["mpc_solve_ms"]:
        lines.append("MPC solve ms " + ", ".join(
            f"{k} {v:.2f}" for k, v in summary["mpc_solve_ms"].items()))
    for key in ("pd_period_us", "pd_compute_us"):
        if summary[key]:
            lines.append(f"{key} " + ", ".join(f"{k} {v:.0f}" for k, v in summary[key].items()))
    if summary["real_time_factor"] is not None:
        lines.append(f"real-time factor {summary['real_time_factor']:.2f}")
    lines.append("SUCCESS" if summary["success"] else f"FAILED: {summary['failure']}")
    return "\n".join(lines)
