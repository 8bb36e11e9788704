"""The hardware addresses, end to end, inside a private network namespace this test creates.

``config/hardware.yaml`` says the PD node binds port 8080 and talks to 192.168.123.10:8007. This
test runs the simulator's UDP server on exactly that address and the PD node's UDP client with
exactly those parameters, in a fresh network namespace whose only interface is its own loopback,
carrying 192.168.123.10 and a second address, 192.168.123.11, for a stranger on the robot's
network: no packet can leave the namespace, so no robot network is ever reached. The child
refuses to run if the namespace has any other interface.

The namespace comes from ``unshare --map-root-user --net`` (an unprivileged user namespace, so
no root is needed where the kernel allows those), else from ``unshare --net`` (root). The test
is skipped, with the reason, only where neither is permitted; a missing ``unshare`` or ``ip``
is reported as "not installed" (which the repository's CI policy turns into a failure).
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

STRANGER_HOST = "192.168.123.11"
"""Another host on the robot's network, inside the namespace only."""
NAMESPACE_COMMANDS = (
    ["unshare", "--map-root-user", "--net"],
    ["unshare", "--net"],
)
"""Ways to enter a fresh network namespace, the unprivileged one first."""

CHILD = textwrap.dedent(
    """
    import json, socket, sys, time
    interfaces = sorted(name for _, name in socket.if_nameindex())  # this namespace's
    if interfaces != ["lo"]:
        sys.exit(f"refusing to run: namespace has interfaces {interfaces}")
    from a1_robot.config_paths import config_dir
    from a1_robot.course import load_course, resolve_course_path
    from a1_robot.lowlevel import LowCmd, LowState, encode_lowcmd, encode_lowstate
    from a1_robot.param_schema import load_param_file
    from a1_sim_bridge.mujoco_model import build_sim_model
    from a1_sim_bridge.sim_core import SimCore
    from a1_sim_bridge.udp_server import LockstepUdpServer
    from joint_pd_bridge.udp_client import A1UdpClient

    stranger_host = sys.argv[1]
    hw = load_param_file(config_dir() / "hardware.yaml", "pd_node", other_nodes=True)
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
            # A stranger on the robot's network: its state must not reach the PD node, its
            # command must not be applied or answered while the PD node is the client.
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
                stranger.bind((stranger_host, 0))
                stranger.sendto(encode_lowstate(LowState(tick=123)),
                                (hw["robot_host"], hw["local_port"]))
                stranger.sendto(encode_lowcmd(LowCmd()), (hw["robot_host"], hw["robot_port"]))
                stranger.settimeout(0.3)
                try:
                    stranger.recvfrom(2048)
                    stranger_answered = True
                except TimeoutError:
                    stranger_answered = False
            time.sleep(0.05)
            foreign_state = c.receive()
            client_foreign = c.counters.recv_foreign
            c.send(LowCmd())
            after = c.wait_for_state(2.0)
    finally:
        server.stop()
    print(json.dumps({
        "ticks": ticks, "server": list(server_address), "client": list(local),
        "server_client": list(server.client), "stranger_answered": stranger_answered,
        "foreign_state": None if foreign_state is None else foreign_state.tick,
        "client_foreign": client_foreign, "server_foreign": server.counters().dropped_foreign,
        "tick_after": None if after is None else after.tick,
    }))
    """
)


def namespace_command(setup: str) -> list[str]:
    """Return the first way to enter a namespace in which ``setup`` succeeds, or skip."""
    failures = []
    for command in NAMESPACE_COMMANDS:
        probe = subprocess.run([*command, "sh", "-c", setup], capture_output=True, text=True)
        if probe.returncode == 0:
            return command
        failures.append(f"{' '.join(command)}: {probe.stderr.strip()}")
    pytest.skip(f"no privilege to create a network namespace: {'; '.join(failures)}")


def test_the_hardware_addresses_work_end_to_end_in_an_isolated_namespace():
    missing = [tool for tool in ("unshare", "ip") if shutil.which(tool) is None]
    if missing:
        pytest.skip(f"{' and '.join(missing)} not installed (needed to emulate the robot's "
                    "address)")
    hw = load_param_file(config_dir() / "hardware.yaml", "pd_node", other_nodes=True)
    setup = (
        f"ip link set lo up && ip addr add {hw['robot_host']}/32 dev lo"
        f" && ip addr add {STRANGER_HOST}/32 dev lo"
    )
    command = namespace_command(setup)
    run = subprocess.run(
        [*command, "sh", "-c", f'{setup} && exec "$0" -c "$1" "$2"', sys.executable, CHILD,
         STRANGER_HOST],
        capture_output=True, text=True, timeout=120,
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["ticks"] == [1000 * (i + 1) for i in range(50)]
    assert result["server"] == [hw["robot_host"], hw["robot_port"]]
    assert result["client"][1] == hw["local_port"]
    assert result["server_client"][1] == hw["local_port"]
    # the client's sender filter and the server's client lock, against a second real address
    assert result["foreign_state"] is None and result["client_foreign"] == 1
    assert not result["stranger_answered"] and result["server_foreign"] == 1
    assert result["tick_after"] == 51_000
