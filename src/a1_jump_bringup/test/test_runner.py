"""The venv runner: command lines from the graph description, and process-group supervision."""

import io
import os
import signal
import subprocess
import sys
import textwrap
import time
import types
from pathlib import Path

import pytest

from a1_jump_bringup import runner
from a1_jump_bringup.graphs import GRAPHS, get_graph, ros_arguments
from a1_jump_bringup.runner import ChildSpec, graph_children, run_children
from a1_robot.testing import process_ended, wait_until

REPO = Path(__file__).resolve().parents[3]


def python_child(name: str, code: str) -> ChildSpec:
    return ChildSpec(name, (sys.executable, "-c", textwrap.dedent(code)))


WAIT_FOR_SIGINT = """
    import signal, sys, time
    def stop(*_):
        print("got SIGINT", flush=True)
        sys.exit(0)
    signal.signal(signal.SIGINT, stop)
    print("ready", flush=True)
    while True:
        time.sleep(0.05)
"""


@pytest.fixture
def config_directory(tmp_path):
    (tmp_path / "hardware.yaml").write_text(
        "pd_node:\n  ros__parameters:\n    robot_port: 8007\n"
        "gait_library_node:\n  ros__parameters:\n    course_file: experiment_box\n"
    )
    (tmp_path / "sim_time.yaml").write_text("/**:\n  ros__parameters:\n    use_sim_time: true\n")
    return tmp_path


def test_graph_command_lines_follow_the_description(config_directory):
    sim = graph_children(get_graph("sim"), config_directory)
    assert [c.name for c in sim] == ["sim_node", "pd_node", "mpc_node", "gait_library_node"]
    for child, node in zip(sim, GRAPHS["sim"].nodes, strict=True):
        assert child.argv[0].endswith(f"lib/{node.package}/{node.executable}")
        # the simulator publishes /clock; every other node runs on it
        expected = () if node.executable == "sim_node" else (
            "--ros-args", "--params-file", str(config_directory / "sim_time.yaml"))
        assert child.argv[1:] == expected
    hardware = {c.name: c.argv for c in graph_children(get_graph("hardware"), config_directory)}
    assert sorted(hardware) == ["gait_library_node", "mpc_node", "pd_node"]
    for name in ("pd_node", "gait_library_node"):  # the robot's address; the course file
        assert hardware[name][1:] == (
            "--ros-args", "--params-file", str(config_directory / "hardware.yaml"),
        )
    assert hardware["mpc_node"][1:] == ()


def test_extra_params_file_goes_last_to_every_node(config_directory):
    extra = config_directory / "mine.yaml"
    extra.write_text("mpc_node:\n  ros__parameters:\n    rate_hz: 20.0\n")
    for child in graph_children(get_graph("hardware"), config_directory, extra):
        assert child.argv[-2:] == ("--params-file", str(extra))


def test_missing_params_file_names_node_and_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"pd_node: parameter file .*hardware.yaml"):
        graph_children(get_graph("hardware"), tmp_path)
    assert ros_arguments([]) == []


def test_unknown_graph_lists_the_known_ones():
    with pytest.raises(KeyError, match=r"known graphs: \['hardware', 'sim'\]"):
        get_graph("moon")


def test_one_child_ending_stops_the_others_and_gives_its_status():
    out = io.StringIO()
    status = run_children([
        python_child("waiter", WAIT_FOR_SIGINT),
        python_child("quitter", "import time; time.sleep(0.5); print('bye'); raise SystemExit(3)"),
    ], out=out, stop_grace_s=5.0)
    text = out.getvalue()
    assert status == 3, text
    assert "[quitter] bye" in text and "[waiter] ready" in text
    assert "[waiter] got SIGINT" in text
    assert "[runner] quitter exited with 3" in text and "[runner] waiter exited with 0" in text


def test_stubborn_child_and_its_group_are_killed(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    stubborn = f"""
        import signal, subprocess, sys, time
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        grandchild = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        open({str(pid_file)!r}, "w").write(str(grandchild.pid))
        while True:
            time.sleep(0.05)
    """
    out = io.StringIO()
    started = time.monotonic()
    status = run_children([
        python_child("stubborn", stubborn),
        python_child("quitter", "import time; time.sleep(1.0)"),
    ], out=out, stop_grace_s=0.5)
    assert time.monotonic() - started < 10
    assert status == 128 + signal.SIGKILL, out.getvalue()
    grandchild = int(pid_file.read_text())
    # gone, or killed and waiting to be reaped by init
    wait_until(lambda: process_ended(grandchild), "the grandchild to end with its group's SIGKILL",
               timeout_s=5.0)


def test_ctrl_c_is_forwarded_and_the_runner_exits_zero():
    script = textwrap.dedent(f"""
        import sys
        from a1_jump_bringup.runner import ChildSpec, run_children
        code = {textwrap.dedent(WAIT_FOR_SIGINT)!r}
        sys.exit(run_children([ChildSpec(n, (sys.executable, "-c", code)) for n in ("a", "b")]))
    """)
    process = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, start_new_session=True,
    )
    try:
        seen = set()
        assert process.stdout is not None
        while seen != {"a", "b"}:
            line = process.stdout.readline()
            assert line, "runner ended before its children were ready"
            if line.endswith("] ready\n"):
                seen.add(line[1])
        process.send_signal(signal.SIGINT)
        rest, _ = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == 0, rest
    assert "[a] got SIGINT" in rest and "[b] got SIGINT" in rest


def test_dry_run_prints_the_command_lines(config_directory, monkeypatch, capsys):
    (config_directory / "robot.yaml").write_text("")
    monkeypatch.setenv("A1_JUMP_CONFIG_DIR", str(config_directory))
    args = types.SimpleNamespace(graph="hardware", params_file=None, dry_run=True, arguments=[])
    assert runner.run(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3
    assert lines[0].endswith(f"lib/joint_pd_bridge/pd_node --ros-args --params-file "
                             f"{config_directory / 'hardware.yaml'}")


class FakeContext(dict):
    """A launch context: the launch arguments, as ``launch_configurations`` too."""

    @property
    def launch_configurations(self):
        return self


def stub_launch_modules(monkeypatch):
    """Minimal stand-ins for ``launch``/``launch_ros`` (not installable in the venv)."""

    class Recorder:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class LaunchConfiguration(Recorder):
        def perform(self, context):
            return context[self.args[0]]

    class LaunchDescription(Recorder):
        pass

    modules = {
        "launch": types.ModuleType("launch"),
        "launch.action": types.ModuleType("launch.action"),
        "launch.actions": types.ModuleType("launch.actions"),
        "launch.substitutions": types.ModuleType("launch.substitutions"),
        "launch_ros": types.ModuleType("launch_ros"),
        "launch_ros.actions": types.ModuleType("launch_ros.actions"),
    }
    modules["launch"].LaunchDescription = LaunchDescription
    modules["launch"].LaunchContext = FakeContext
    modules["launch.action"].Action = Recorder
    modules["launch.actions"].DeclareLaunchArgument = Recorder
    modules["launch.actions"].OpaqueFunction = Recorder
    modules["launch.substitutions"].LaunchConfiguration = LaunchConfiguration
    modules["launch_ros.actions"].Node = Recorder
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, "a1_jump_bringup.launch_graph", raising=False)


@pytest.mark.parametrize("graph", sorted(GRAPHS))
def test_launch_files_start_what_the_runner_starts(graph, config_directory, monkeypatch):
    stub_launch_modules(monkeypatch)
    (config_directory / "robot.yaml").write_text("")
    monkeypatch.setenv("A1_JUMP_CONFIG_DIR", str(config_directory))
    launch_file = REPO / "src" / "a1_jump_bringup" / "launch" / f"{graph}.launch.py"
    namespace: dict = {}
    exec(compile(launch_file.read_text(), str(launch_file), "exec"), namespace)
    description = namespace["generate_launch_description"]()
    [argument, opaque] = description.args[0]
    assert argument.args[0] == "params_file"
    extra = config_directory / "mine.yaml"
    extra.write_text("")
    for params_file in ("", str(extra)):
        nodes = opaque.kwargs["function"](FakeContext({"params_file": params_file}))
        children = graph_children(
            get_graph(graph), config_directory, extra if params_file else None
        )
        assert len(nodes) == len(children)
        for node, child in zip(nodes, children, strict=True):
            package, executable = node.kwargs["package"], node.kwargs["executable"]
            assert child.argv[0].endswith(f"lib/{package}/{executable}")
            assert node.kwargs["name"] == child.name
            files = [a for a, flag in zip(child.argv[2:], child.argv[1:], strict=False)
                     if flag == "--params-file"]
            assert node.kwargs["parameters"] == files


def test_launch_arguments_go_to_the_nodes_that_declare_them(capsys):
    # as ros2 launch: name:=value, the repository's own config (its nodes' defaults files)
    args = types.SimpleNamespace(graph="sim", params_file=None, dry_run=True,
                                 arguments=["course_file:=case2", "arm_on_start:=true"])
    assert runner.run(args) == 0
    lines = {line.split()[0].rsplit("/", 1)[1]: line
             for line in capsys.readouterr().out.splitlines()}
    assert "-p course_file:=case2" in lines["sim_node"]
    assert "-p course_file:=case2" in lines["gait_library_node"]
    assert "-p arm_on_start:=true" in lines["pd_node"]
    assert "course_file" not in lines["pd_node"] and " -p " not in lines["mpc_node"]


@pytest.mark.parametrize(("argument", "message"), [
    ("no_such_parameter:=1", "no node of graph 'sim' declares ['no_such_parameter']"),
    ("course_file=case2", "is not name:=value"),
])
def test_a_wrong_launch_argument_exits_2_naming_it(capsys, argument, message):
    args = types.SimpleNamespace(graph="sim", params_file=None, dry_run=True,
                                 arguments=[argument])
    assert runner.run(args) == 2
    assert message in capsys.readouterr().err
