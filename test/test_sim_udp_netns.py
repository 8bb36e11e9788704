"""The hardware addresses, end to end, inside a private network namespace this test creates.

``config/hardware.yaml`` says the PD node binds port 8080 and talks to 192.168.123.10:8007. This
test runs the simulator's UDP server on exactly that address and the PD node's UDP client with
exactly those parameters, in a fresh network namespace (``unshare --net``) whose only interface
is its own loopback carrying 192.168.123.10: no packet can leave it, so no robot network is ever
reached. The child refuses to run if the namespace has any other interface.

Needs the privilege to create a network namespace (CAP_SYS_ADMIN); skipped, with the reason,
where the machine does not grant it.
"""

import json
import shutil
import subprocess
import sys
import textwrap

import pytest

from a1_robot.config_paths import config_dir
from a1_robot.param_schema import load_param_file

pytestmark = pytest.mark.integration

CHILD = textwrap.dedent(
    """
    import json, socket, sys
    interfaces = sorted(name for _, name in socket.if_nameindex())  # this namespace's
    if interfaces != ["lo"]:
        sys.exit(f"refusing to run: namespace has interfaces {interfaces}")
    from a1_robot.config_paths import config_dir
    from a1_robot.course import load_course, resolve_course_path
    from a1_robot.lowlevel import LowCmd
    from a1_robot.param_schema import load_param_file
    from a1_sim_bridge.mujoco_model import build_sim_model
    from a1_sim_bridge.sim_core import SimCore
    from a1_sim_bridge.udp_server import LockstepUdpServer
    from joint_pd_bridge.udp_client import A1UdpClient

    hw = load_param_file(config_dir() / "hardware.yaml", "pd_node")
    core = SimCore(build_sim_model(load_course(resolve_course_path("case1"))))
    server = LockstepUdpServer(core, hw["robot_host"], hw["robot_port"])
    server.start()
    server_address = server.address
    ticks = []
    try:
        with A1UdpClient(hw["robot_host"], hw["robot_port"], local_port=hw["local_port"]) as c:
            for _ in range(50):
                c.send(LowCmd())
                state = c.wait_for_state(2.0)
                ticks.append(None if state is None else state.tick)
            local = c.local_address
    finally:
        server.stop()
    print(json.dumps({"ticks": ticks, "server": list(server_address), "client": list(local),
                      "server_client": list(server.client)}))
    """
)


def test_the_hardware_addresses_work_end_to_end_in_an_isolated_namespace():
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.skip("needs unshare(1) and ip(8) to emulate the robot's address")
    probe = subprocess.run(["unshare", "--net", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"no privilege to create a network namespace: {probe.stderr.strip()}")
    hw = load_param_file(config_dir() / "hardware.yaml", "pd_node")
    setup = f"ip link set lo up && ip addr add {hw['robot_host']}/32 dev lo"
    run = subprocess.run(
        ["unshare", "--net", "sh", "-c", f'{setup} && exec "$0" -c "$1"', sys.executable, CHILD],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["ticks"] == [1000 * (i + 1) for i in range(50)]
    assert result["server"] == [hw["robot_host"], hw["robot_port"]]
    assert result["client"][1] == hw["local_port"]
    assert result["server_client"][1] == hw["local_port"]
