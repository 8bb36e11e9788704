"""Per-frame cost of the A1 low-level codec: CRC, encode and decode of LowCmd and LowState.

Usage: ``.venv/bin/python benchmarks/bench_lowlevel_codec.py [--number N] [--repeat R]``

Prints the best and the median of ``R`` timing runs of ``N`` calls each, in microseconds per call,
for realistic (random, in-range) messages, and whether each meets the 20 us target.
"""

from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np

from a1_robot.lowlevel import (
    LowCmd,
    LowState,
    a1_crc32,
    decode_lowcmd,
    decode_lowstate,
    encode_lowcmd,
    encode_lowstate,
)

TARGET_US = 20.0


def sample_messages(rng: np.random.Generator) -> tuple[LowCmd, LowState]:
    """A servo command and a state with values in the A1's ranges."""
    cmd = LowCmd()
    cmd.q[:12] = rng.uniform(-2.5, 2.5, 12)
    cmd.dq[:12] = rng.uniform(-20, 20, 12)
    cmd.tau[:12] = rng.uniform(-33.5, 33.5, 12)
    cmd.kp[:12] = rng.uniform(0, 300, 12)
    cmd.kd[:12] = rng.uniform(0, 10, 12)
    quaternion = rng.normal(size=4)
    state = LowState(
        imu_quaternion=quaternion / np.linalg.norm(quaternion),
        imu_gyroscope=rng.normal(size=3),
        imu_accelerometer=rng.normal(size=3) * 10,
        imu_rpy=rng.uniform(-3, 3, 3),
        q=rng.uniform(-2.5, 2.5, 20),
        dq=rng.uniform(-20, 20, 20),
        tau_est=rng.uniform(-33.5, 33.5, 20),
        foot_force=rng.integers(0, 300, 4),
        tick=int(rng.integers(0, 2**32)),
    )
    return cmd, state


def main() -> None:
    """Time every codec function and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20_000, help="calls per timing run")
    parser.add_argument("--repeat", type=int, default=7, help="timing runs")
    args = parser.parse_args()

    cmd, state = sample_messages(np.random.default_rng(0))
    cmd_frame, state_frame = encode_lowcmd(cmd), encode_lowstate(state)
    cases = {
        "crc LowCmd (151 words)": lambda: a1_crc32(cmd_frame[:604]),
        "crc LowState (191 words)": lambda: a1_crc32(state_frame[:764]),
        "encode_lowcmd (610 B, incl. CRC)": lambda: encode_lowcmd(cmd),
        "decode_lowcmd (610 B, incl. CRC check)": lambda: decode_lowcmd(cmd_frame),
        "encode_lowstate (771 B, incl. CRC)": lambda: encode_lowstate(state),
        "decode_lowstate (771 B, incl. CRC check)": lambda: decode_lowstate(state_frame),
    }
    print(f"A1 low-level codec, {args.repeat} runs x {args.number} calls, us per call")
    print(f"{'operation':44s} {'best':>8s} {'median':>8s}  target <= {TARGET_US:.0f} us")
    for name, call in cases.items():
        runs = timeit.repeat(call, number=args.number, repeat=args.repeat)
        per_call_us = [1e6 * t / args.number for t in runs]
        best, median = min(per_call_us), statistics.median(per_call_us)
        verdict = "" if name.startswith("crc") else ("ok" if median <= TARGET_US else "SLOW")
        print(f"{name:44s} {best:8.2f} {median:8.2f}  {verdict}")


if __name__ == "__main__":
    main()
