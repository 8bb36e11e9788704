"""pd_node's loop period with and without recording, against a loopback fake robot.

The recorder's cost isolated from the simulator and the MPC: pd_node in lockstep with a fake A1
on loopback (it answers every LowCmd at once with a standing robot's LowState), armed at start
(it stands up, then holds the stance), for ``--seconds`` each way, the two ways alternated
``--rounds`` times (the machine's load drifts); the figures are pd_node's own ``/diagnostics``
(``run_period_*``, ``run_compute_*``: period start to start, compute LowState in to command
out) over the whole run, and the CPU time per loop tick of pd_node's process and of its bag's
writer process (``/proc``, between the first and the last diagnostics while active: a figure
the machine's load does not change much). Prints one line per run, then each way's median over
the rounds as a ratio to the 1 ms period.

    .venv/bin/python benchmarks/bench_recording.py [--seconds 10] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from a1_robot.joint_order import NUM_MOTORS
from a1_robot.lowlevel import LowState, decode_lowcmd, encode_lowstate
from a1_robot.robot_config import load_robot_config


def fake_robot(stop: threading.Event) -> int:
    """Serve a standing A1 on a loopback port in a thread; return the port."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(0.05)
    state = LowState()
    state.q[:NUM_MOTORS] = load_robot_config().stance_joint_angles_sdk()
    state.imu_accelerometer[:] = (0.0, 0.0, 9.81)
    state.foot_force[:] = 30

    def serve() -> None:
        count = 0
        while not stop.is_set():
            try:
                frame, sender = sock.recvfrom(2048)
            except TimeoutError:
                continue
            decode_lowcmd(frame)
            count += 1
            state.tick = (count * 1000) % 2**32
            sock.sendto(encode_lowstate(state), sender)
        sock.close()

    threading.Thread(target=serve, daemon=True).start()
    return int(sock.getsockname()[1])


def cpu_s(pid: int) -> float:
    """The process's CPU time so far (user + system, every thread) [s]; 0 once it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def child_pids(pid: int) -> list[int]:
    """The process's children (pd_node's: its bag's writer process, when it records)."""
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return out


def measure(seconds: float, record: Path | None) -> dict[str, str]:
    """Run pd_node ``seconds`` (recording into ``record`` or not); return its diagnostics."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from a1_robot.ros.diagnostics import diagnostic_values

    stop = threading.Event()
    port = fake_robot(stop)
    argv = [str(Path(sys.prefix) / "bin" / "pd_node"), "--ros-args", "-p",
            f"robot_port:={port}", "-p", "arm_on_start:=true"]
    if record is not None:
        argv += ["-p", f"record_path:={record}"]
    node_process = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                    start_new_session=True)
    rclpy.init()
    node = rclpy.create_node("bench_recording")
    values: dict[str, str] = {}
    samples: list[tuple[int, float, float]] = []
    """At each diagnostics while active: (loop ticks, pd_node's CPU s, its writer's CPU s)."""

    def on_diagnostics(msg: DiagnosticArray) -> None:
        values.update(diagnostic_values(msg).get("pd_node", {}))
        if values.get("mode") == "active" and "ticks" in values:
            writers = child_pids(node_process.pid)
            samples.append((int(values["ticks"]), cpu_s(node_process.pid),
                            sum(cpu_s(pid) for pid in writers)))

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
    try:
        deadline = time.monotonic() + 60.0
        while values.get("mode") != "active" and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        if len(samples) >= 2:
            (ticks0, pd0, writer0), (ticks1, pd1, writer1) = samples[0], samples[-1]
            ticks = ticks1 - ticks0
            values["pd_cpu_us_per_tick"] = f"{1e6 * (pd1 - pd0) / ticks:.0f}"
            values["writer_cpu_us_per_tick"] = f"{1e6 * (writer1 - writer0) / ticks:.0f}"
    finally:
        node_process.send_signal(signal.SIGINT)
        node_process.wait(timeout=30)
        node.destroy_node()
        rclpy.try_shutdown()
        stop.set()
    return values


FIGURES = ("run_period_p50_us", "run_period_p99_us", "run_compute_p50_us",
           "run_compute_p99_us", "pd_cpu_us_per_tick", "writer_cpu_us_per_tick")
PERIOD_US = 1000.0


def main() -> int:
    """Measure both ways, alternated, and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=1)
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 200)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    results: dict[str, list[dict[str, str]]] = {"without recording": [], "with recording": []}
    with tempfile.TemporaryDirectory() as directory:
        for round_index in range(args.rounds):
            for label, record in (("without recording", None),
                                  ("with recording", Path(directory) / f"bag{round_index}")):
                v = measure(args.seconds, record)
                results[label].append(v)
                print(f"{label:18s}: period p50 {v.get('run_period_p50_us')} p99 "
                      f"{v.get('run_period_p99_us')} max {v.get('run_period_max_us')} us; "
                      f"compute p50 {v.get('run_compute_p50_us')} p99 "
                      f"{v.get('run_compute_p99_us')} us; ticks {v.get('ticks')}, bag backlog "
                      f"{v.get('bag_backlog', '-')} B; CPU per tick: pd_node "
                      f"{v.get('pd_cpu_us_per_tick')} us, writer process "
                      f"{v.get('writer_cpu_us_per_tick')} us", flush=True)
    for label, runs in results.items():
        medians = {name: statistics.median(float(r.get(name, "nan")) for r in runs)
                   for name in FIGURES}
        print(f"{label:18s} (median of {len(runs)}): " + ", ".join(
            f"{name.removeprefix('run_').removesuffix('_us')} {value:.0f} us = "
            f"{value / PERIOD_US:.2f} periods" for name, value in medians.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
