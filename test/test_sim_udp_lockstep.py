"""sim_node as a real process, driven over the A1 low-level UDP protocol on loopback.

Each test starts its own sim_node (own ROS domain from the conftest, a free UDP port), talks to it
with the PD node's UDP client, reads the ground truth and diagnostics over DDS, and the conftest
kills the process group at teardown even when the test fails.
"""

import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from a1_robot.interfaces import DIAGNOSTICS, GROUND_TRUTH_ODOM
from a1_robot.lowlevel import (
    MODE_OFF,
    LowCmd,
    a1_crc32,
    decode_lowcmd,
    encode_lowcmd,
)
from a1_robot.lowlevel.fuzzing import crc_valid_random_lowcmd_frame
from a1_robot.robot_config import load_robot_config
from a1_robot.robot_description import total_mass_kg
from a1_robot.stance_command import stance_lowcmd
from a1_robot.testing import poll_until, wait_until
from joint_pd_bridge.udp_client import A1UdpClient

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
READY_LINE = "serving the A1 low-level UDP protocol on"
READY_TIMEOUT_S = 60.0
REPLY_TIMEOUT_S = 2.0
NO_REPLY_WAIT_S = 0.2
GRAVITY_M_S2 = 9.81
CLIENT_TIMEOUT_S = 10.0
"""Longer than any pause of these tests, so the test's client stays the one being served."""


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class RosListener:
    """Collects /a1/ground_truth/odom and /diagnostics in the test's domain (background spin)."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor

        from a1_robot.ros.qos import qos_profile

        self._rclpy = rclpy
        self._context = rclpy.Context()
        rclpy.init(context=self._context, domain_id=domain_id)
        self.node = rclpy.create_node("a1_sim_udp_test_listener", context=self._context)
        self._lock = threading.Lock()
        self.odom_z: list[float] = []
        self.diagnostics: list[dict[str, str]] = []
        self.node.create_subscription(
            Odometry, GROUND_TRUTH_ODOM.name, self._on_odom, qos_profile(GROUND_TRUTH_ODOM)
        )
        self.node.create_subscription(
            DiagnosticArray, DIAGNOSTICS.name, self._on_diagnostics, qos_profile(DIAGNOSTICS)
        )
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_odom(self, msg) -> None:
        with self._lock:
            self.odom_z.append(msg.pose.pose.position.z)

    def _on_diagnostics(self, msg) -> None:
        with self._lock:
            for status in msg.status:
                if status.name.startswith("sim_node"):
                    values = {kv.key: kv.value for kv in status.values}
                    level = status.level
                    values["level"] = str(level[0] if isinstance(level, bytes) else int(level))
                    values["message"] = status.message
                    self.diagnostics.append(values)

    def heights(self) -> list[float]:
        with self._lock:
            return list(self.odom_z)

    def wait_for_publishers(self, timeout_s: float = 30.0) -> None:
        """Return once sim_node's odom and diagnostics publishers are matched."""
        wait_until(
            lambda: (self.node.count_publishers(GROUND_TRUTH_ODOM.name) >= 1
                     and self.node.count_publishers(DIAGNOSTICS.name) >= 1),
            "sim_node's odom and diagnostics publishers to be discovered", timeout_s,
        )
        # discovery is mutual, and the writer side's match cannot be seen from here: a settle
        time.sleep(1.0)

    def wait_for_diagnostics(self, done, timeout_s: float = 15.0) -> dict[str, str]:
        """Return the first diagnostics values for which ``done(values)`` holds."""

        def first_done() -> dict[str, str] | None:
            with self._lock:
                return next((values for values in self.diagnostics if done(values)), None)

        def last() -> str:
            with self._lock:
                return f"last: {self.diagnostics[-1] if self.diagnostics else None}"

        return wait_until(first_done, "matching diagnostics", timeout_s, details=last)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self._context)


@pytest.fixture
def sim(node_runner, ros_domain_id, tmp_path):
    """A started sim_node: ``(client, listener, port)``."""
    port = free_udp_port()
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "sim_node"), "--ros-args", "-p", f"udp_port:={port}",
         "-p", f"client_timeout_s:={CLIENT_TIMEOUT_S}"],
        tmp_path, "sim_node",
    )
    node_runner.wait_for_output(started, [READY_LINE], READY_TIMEOUT_S)
    listener = RosListener(ros_domain_id)
    client = A1UdpClient("127.0.0.1", port, local_port=0, local_host="127.0.0.1")
    try:
        yield client, listener, started
    finally:
        client.close()
        listener.close()
    assert started.process.poll() is None, f"sim_node died:\n{started.output()}"
    node_runner.stop_cleanly(started)


def stance_command() -> LowCmd:
    """The standing command, joint PD only (no gravity feed-forward)."""
    return stance_lowcmd(load_robot_config(), gravity_feedforward=False)


def step(client: A1UdpClient, cmd: LowCmd):
    assert client.send(cmd)
    state = client.wait_for_state(REPLY_TIMEOUT_S)
    assert state is not None, f"no LowState within {REPLY_TIMEOUT_S} s: {client.counters}"
    return state


def wait_for_heights(listener: RosListener, count: int, timeout_s: float = 10.0) -> list[float]:
    """The heights received once there are ``count`` of them, or all that came in ``timeout_s``."""
    poll_until(lambda: len(listener.heights()) >= count, timeout_s)
    return listener.heights()


def test_joint_pd_stance_keeps_the_robot_standing_for_two_seconds(sim):
    client, listener, _ = sim
    listener.wait_for_publishers()
    cmd = stance_command()
    states = [step(client, cmd) for _ in range(2000)]
    assert [s.tick for s in states[:3]] == [1000, 2000, 3000]
    assert states[-1].tick == 2_000_000
    heights = wait_for_heights(listener, 400)  # 200 Hz of simulated time over 2 s
    assert len(heights) >= 200, f"only {len(heights)} ground-truth samples arrived"
    assert 0.25 < heights[0] < 0.33  # standing on the first stone (stance height 0.29 m)
    assert max(abs(z - heights[0]) for z in heights) < 0.01
    weight_n = total_mass_kg() * GRAVITY_M_S2
    assert states[-1].foot_force.sum() == pytest.approx(weight_n, rel=0.05)
    np.testing.assert_allclose(states[-1].imu_accelerometer, [0, 0, GRAVITY_M_S2], atol=0.2)
    assert client.counters.lost == 0 and client.counters.received == 2000


def test_the_same_client_sending_mode_off_makes_the_robot_collapse(sim):
    client, listener, _ = sim
    listener.wait_for_publishers()
    for _ in range(200):
        step(client, stance_command())
    standing = wait_for_heights(listener, 30)
    assert standing and standing[-1] > 0.25
    off = stance_command()
    off.mode[:] = MODE_OFF
    for _ in range(1000):
        state = step(client, off)
        assert not state.tau_est.any()
    # every ground-truth sample of the 1200 steps (200 Hz of simulated time, a 1 kHz physics)
    heights = wait_for_heights(listener, (200 + 1000) // 5)
    assert heights[-1] < standing[-1] - 0.15, f"trunk at {heights[-1]:.3f} m, did not collapse"


def test_corrupted_and_foreign_frames_are_not_applied(sim):
    client, listener, _ = sim
    assert step(client, LowCmd()).tick == 1000
    valid = encode_lowcmd(LowCmd())
    bad_crc = bytearray(valid)
    bad_crc[200] ^= 0x01
    bad_flag = bytearray(valid)
    bad_flag[0] = 0x00
    bad_flag[606:610] = a1_crc32(bytes(bad_flag[:604])).to_bytes(4, "little")  # CRC still right
    for frame in (bytes(bad_crc), valid[:-1], valid + b"\x00", bytes(bad_flag)):
        assert client.send_frame(frame)
        assert client.wait_for_state(NO_REPLY_WAIT_S) is None
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
        stranger.bind(("127.0.0.1", 0))
        stranger.settimeout(NO_REPLY_WAIT_S)
        for _ in range(3):
            stranger.sendto(valid, client.robot_address)
            with pytest.raises(TimeoutError):
                stranger.recvfrom(2048)
    assert step(client, LowCmd()).tick == 2000  # exactly one more step: nothing else applied
    values = listener.wait_for_diagnostics(lambda v: v["steps"] == "2" and v["dropped"] == "7")
    assert (values["dropped_crc"], values["dropped_length"], values["dropped_level_flag"],
            values["dropped_foreign"]) == ("1", "2", "1", "3")
    assert values["client"] == "{}:{}".format(*client.local_address)


def test_ten_thousand_random_and_truncated_frames_do_not_crash_it(sim):
    client, listener, started = sim
    rng = np.random.default_rng(11)
    valid = encode_lowcmd(LowCmd())
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
        stranger.bind(("127.0.0.1", 0))
        for i in range(10_000):
            if i % 2:
                frame = rng.integers(0, 256, int(rng.integers(0, 1400)), dtype=np.uint8).tobytes()
            else:
                frame = valid[: int(rng.integers(0, len(valid)))]
            if i % 4 == 3:
                stranger.sendto(frame, client.robot_address)
            else:
                client.send_frame(frame)
            if i % 50 == 49:
                time.sleep(0.01)  # stay within the socket buffers: count every frame
    assert client.wait_for_state(NO_REPLY_WAIT_S) is None
    assert started.process.poll() is None, started.output()
    assert step(client, LowCmd()).tick == 1000  # none of them was applied
    values = listener.wait_for_diagnostics(lambda v: v["received"] == "10001")
    assert values["steps"] == "1" and values["dropped"] == "10000"


def test_fuzzed_frames_that_pass_the_crc_never_break_the_lockstep(sim):
    client, listener, started = sim
    rng = np.random.default_rng(23)
    tick, refused = 0, 0
    for _ in range(1000):
        frame = crc_valid_random_lowcmd_frame(rng)
        cmd = decode_lowcmd(frame)
        assert client.send_frame(frame)
        if np.isnan(cmd.q[:12]).any() or np.isnan(cmd.dq[:12]).any():
            refused += 1  # not answered: the next answer proves it was not applied either
            continue
        state = client.wait_for_state(REPLY_TIMEOUT_S)
        assert state is not None, f"no answer: {client.counters}\n{started.output()}"
        assert state.tick == tick + 1000
        tick = state.tick
        for name in ("imu_quaternion", "imu_gyroscope", "imu_accelerometer", "q", "dq",
                     "tau_est"):
            assert np.isfinite(getattr(state, name)).all(), name
    assert refused > 10 and tick == (1000 - refused) * 1000
    assert client.counters.superseded == 0  # no refused frame was answered
    values = listener.wait_for_diagnostics(lambda v: v["received"] == "1000")
    assert values["dropped_invalid_values"] == str(refused)
    assert values["sim_fault"] == "none" and values["serving_thread"] == "alive"
    warnings = {k: v for k, v in values.items() if k.startswith("mujoco_warning_")}
    assert warnings and set(warnings.values()) == {"0"}, warnings
    assert values["internal_errors"] == "0"
    assert started.process.poll() is None, started.output()


@pytest.mark.parametrize(("override", "named"), [
    ("odom_rate_hz:=300.0", "'odom_rate_hz' (override): 300.0: odom rate 300.0 Hz does not divide"),
    ("course_file:=no_such_course", "parameter 'course_file': no_such_course: no such course"),
    ("udp_host:=robot.local", "'udp_host' (override): 'robot.local': not a dotted IPv4"),
])
def test_wrong_parameters_exit_with_status_2_naming_them(node_runner, tmp_path, override, named):
    started = node_runner.start(
        [str(Path(sys.prefix) / "bin" / "sim_node"), "--ros-args", "-p", override,
         "-p", f"udp_port:={free_udp_port()}"],
        tmp_path, "sim_node",
    )
    status = node_runner.wait_exit(started)
    output = started.output()
    assert status == 2, output
    assert named in output, output
    assert "Traceback" not in output, output
