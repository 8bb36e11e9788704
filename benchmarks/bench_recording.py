"""pd_node's loop period with and without recording, against a loopback fake robot.

The recorder's cost isolated from the simulator and the MPC: pd_node in lockstep with a fake A1
on loopback (it answers every LowCmd at once with a standing robot's LowState), armed at start
(it stands up, then holds the stance), for ``--seconds`` each way; the figures are pd_node's
own ``/diagnostics`` (``run_period_*``, ``run_compute_*``). Prints one line per mode.

    .venv/bin/python benchmarks/bench_recording.py [--seconds 10]
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import socket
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
    node.create_subscription(DiagnosticArray, "/diagnostics",
                             lambda msg: values.update(diagnostic_values(msg).get("pd_node", {})),
                             10)
    try:
        deadline = time.monotonic() + 60.0
        while values.get("mode") != "active" and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node_process.send_signal(signal.SIGINT)
        node_process.wait(timeout=30)
        node.destroy_node()
        rclpy.try_shutdown()
        stop.set()
    return values


def main() -> int:
    """Measure both ways and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 200)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    with tempfile.TemporaryDirectory() as directory:
        for label, record in (("without recording", None),
                              ("with recording", Path(directory) / "bag")):
            v = measure(args.seconds, record)
            print(f"{label:18s}: period p50 {v.get('run_period_p50_us')} p99 "
                  f"{v.get('run_period_p99_us')} max {v.get('run_period_max_us')} us; compute "
                  f"p50 {v.get('run_compute_p50_us')} p99 {v.get('run_compute_p99_us')} us; "
                  f"ticks {v.get('ticks')}, bag backlog {v.get('bag_backlog', '-')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
