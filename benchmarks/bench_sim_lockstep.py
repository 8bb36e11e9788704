"""Lockstep throughput and round-trip latency of the simulator over loopback UDP.

Usage: ``.venv/bin/python benchmarks/bench_sim_lockstep.py [--target node|core|step] [--steps N]
[--wait spin|select]``

- ``--target node`` (default): starts the real ``sim_node`` executable (own ROS domain, a free
  UDP port, stopped by its process group at the end), so the figure includes its ROS side.
- ``--target core``: the UDP server and SimCore alone in a child process, without ROS.
- ``--target step``: no sockets: ``SimCore.step`` in this process (robot standing on 4 feet
  under the stance command) and, within it, the foot contact forces, microseconds per call.

Every run also prints the machine's load averages when it finished (the figures depend on it:
the cores are shared).

A minimal client (one socket, the codec, nothing else) sends a joint PD stance command, waits
for the answer and decodes it, ``N`` times; each answer's tick must advance by exactly 1 ms.
``--wait spin`` busy-polls its non-blocking socket (what a dedicated real-time loop can afford);
``--wait select`` sleeps in ``select`` until the answer arrives. Prints steps per second (target
>= 3000, 3x real time) and the round-trip latency percentiles.
"""

from __future__ import annotations

import argparse
import fcntl
import multiprocessing
import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from a1_robot.lowlevel import decode_lowcmd, decode_lowstate, encode_lowcmd
from a1_robot.robot_config import load_robot_config
from a1_robot.stance_command import stance_lowcmd

TARGET_STEPS_PER_S = 3000.0
READY_LINE = "serving the A1 low-level UDP protocol on"
DOMAIN_IDS = range(220, 233)
"""ROS domains this benchmark may claim (the tests use 120..219; same lock directory)."""
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "a1-jump-ros-domains"
WARMUP_STEPS = 200
REPLY_TIMEOUT_S = 2.0


def stance_frame() -> bytes:
    """The LowCmd of a joint PD stance (config/robot.yaml's standing gains)."""
    return encode_lowcmd(stance_lowcmd(load_robot_config(), gravity_feedforward=False))


def free_udp_port() -> int:
    """A currently free loopback UDP port."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def claim_domain() -> tuple[int, object]:
    """Lock a ROS domain id nobody else on this machine holds; returns it and the lock handle."""
    DOMAIN_LOCK_DIR.mkdir(exist_ok=True)
    for domain_id in DOMAIN_IDS:
        handle = open(DOMAIN_LOCK_DIR / f"{domain_id}.lock", "w")  # held open: the lock
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return domain_id, handle
    raise RuntimeError(f"no free ROS domain id in {DOMAIN_IDS}")


def serve_core(port_queue: multiprocessing.Queue, busy_poll_s: float) -> None:
    """Child process of ``--target core``: SimCore behind the UDP server, until terminated."""
    from a1_robot.course import load_course, resolve_course_path
    from a1_sim_bridge.mujoco_model import build_sim_model
    from a1_sim_bridge.sim_core import SimCore
    from a1_sim_bridge.udp_server import LockstepUdpServer

    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    server = LockstepUdpServer(core, "127.0.0.1", 0, busy_poll_s=busy_poll_s)
    port_queue.put(server.address[1])
    server.serve_forever()


def time_step(steps: int) -> None:
    """``--target step``: print the cost of one SimCore.step and of its foot-force query."""
    import timeit

    from a1_robot.course import load_course, resolve_course_path
    from a1_sim_bridge.contact_queries import foot_contact_forces_n
    from a1_sim_bridge.mujoco_model import build_sim_model
    from a1_sim_bridge.sim_core import SimCore

    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    cmd = decode_lowcmd(stance_frame())
    for _ in range(WARMUP_STEPS):
        core.step(cmd)
    repeat = 5
    number = max(1, steps // repeat)
    step_us = min(timeit.repeat(lambda: core.step(cmd), number=number, repeat=repeat))
    forces_us = min(timeit.repeat(lambda: foot_contact_forces_n(core.sim, core.data),
                                  number=number, repeat=repeat))
    step_us, forces_us = 1e6 * step_us / number, 1e6 * forces_us / number
    print(f"SimCore.step in process (standing, {core.data.ncon} contacts), best of {repeat} x "
          f"{number}")
    print(f"  SimCore.step:          {step_us:7.1f} us  ({1e6 / step_us:6.0f} steps/s)")
    print(f"  foot_contact_forces_n: {forces_us:7.1f} us  (part of the step)")


def receive(sock: socket.socket, wait: str) -> bytes:
    """The next datagram, busy-polling or sleeping in select."""
    deadline = time.perf_counter() + REPLY_TIMEOUT_S
    while time.perf_counter() < deadline:
        if wait == "select":
            select.select([sock], [], [], REPLY_TIMEOUT_S)
        try:
            return sock.recv(2048)
        except BlockingIOError:
            os.sched_yield()
    raise TimeoutError(f"no LowState within {REPLY_TIMEOUT_S} s")


def run_client(port: int, steps: int, wait: str) -> tuple[float, np.ndarray]:
    """Lockstep ``steps`` commands; returns steps per second and round-trip times [s]."""
    frame = stance_frame()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.setblocking(False)
        target = ("127.0.0.1", port)
        tick = None
        round_trips = np.zeros(steps)
        start = 0.0
        for i in range(WARMUP_STEPS + steps):
            if i == WARMUP_STEPS:
                start = time.perf_counter()
            sent = time.perf_counter()
            sock.sendto(frame, target)
            state = decode_lowstate(receive(sock, wait))
            if i >= WARMUP_STEPS:
                round_trips[i - WARMUP_STEPS] = time.perf_counter() - sent
            if tick is not None and state.tick != tick + 1000:
                raise RuntimeError(f"tick went from {tick} to {state.tick}: not in lockstep")
            tick = state.tick
        elapsed = time.perf_counter() - start
    return steps / elapsed, round_trips


def start_node(port: int, domain_id: int, busy_poll_s: float) -> subprocess.Popen:
    """Start sim_node in its own process group and wait until it serves."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    log = tempfile.TemporaryFile(mode="w+")
    process = subprocess.Popen(
        [str(Path(sys.prefix) / "bin" / "sim_node"), "--ros-args", "-p", f"udp_port:={port}",
         "-p", f"busy_poll_s:={busy_poll_s}"],
        stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, env=env,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        log.seek(0)
        output = log.read()
        if READY_LINE in output:
            return process
        if process.poll() is not None:
            raise RuntimeError(f"sim_node exited:\n{output}")
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    raise RuntimeError("sim_node did not start serving within 60 s")


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", choices=("node", "core", "step"), default="node",
                        help="node: the real sim_node executable over UDP; core: UDP server and "
                             "SimCore without ROS; step: SimCore.step in-process, no sockets "
                             "(default: %(default)s)")
    parser.add_argument("--steps", type=int, default=5000,
                        help="1 ms simulation steps to time: lockstep commands sent, or "
                             "SimCore.step calls with --target step (default: %(default)s)")
    parser.add_argument("--wait", choices=("spin", "select"), default="spin",
                        help="how the client waits for each answer: spin busy-polls its socket, "
                             "select sleeps until it arrives (default: %(default)s)")
    parser.add_argument("--busy-poll-s", type=float, default=0.0003,
                        help="the server's busy_poll_s (sim_node default 0.0003)")
    args = parser.parse_args()

    if args.target == "step":
        time_step(args.steps)
        print_load()
        return
    if args.target == "node":
        domain_id, lock = claim_domain()
        port = free_udp_port()
        process = start_node(port, domain_id, args.busy_poll_s)
        try:
            steps_per_s, round_trips = run_client(port, args.steps, args.wait)
        finally:
            os.killpg(process.pid, signal.SIGINT)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
            lock.close()
    else:
        queue: multiprocessing.Queue = multiprocessing.Queue()
        child = multiprocessing.Process(target=serve_core, args=(queue, args.busy_poll_s))
        child.start()
        try:
            port = queue.get(timeout=60)
            steps_per_s, round_trips = run_client(port, args.steps, args.wait)
        finally:
            child.terminate()
            child.join()

    p50, p99, worst = np.percentile(round_trips, [50, 99, 100]) * 1e6
    verdict = "ok" if steps_per_s >= TARGET_STEPS_PER_S else "BELOW TARGET"
    print(
        f"lockstep over loopback UDP: target={args.target} client wait={args.wait} "
        f"server busy_poll_s={args.busy_poll_s} steps={args.steps}"
    )
    print(f"  throughput: {steps_per_s:8.0f} steps/s "
          f"(target >= {TARGET_STEPS_PER_S:.0f}) {verdict}")
    print(f"  round trip: p50 {p50:6.0f} us   p99 {p99:6.0f} us   max {worst:6.0f} us")
    print_load()


def print_load() -> None:
    """Print the load averages and core count the figures were measured under."""
    one, five, fifteen = os.getloadavg()
    print(f"  machine load: {one:.2f} {five:.2f} {fifteen:.2f} (1/5/15 min) on "
          f"{os.cpu_count()} cores")


if __name__ == "__main__":
    main()
