"""The workspace builds with colcon from the venv, and every node runs from that install.

One ``colcon build`` per session into a temporary directory (no symlink install, so nothing of
the source tree is needed at run time); then each node executable is started from
``install/<pkg>/lib/<pkg>/<exe>`` in a bash that sourced ``install/setup.bash``, must join the
ROS graph, and must exit 0 on Ctrl-C. A second build with ``--symlink-install`` (what researchers
editing the code use) must link every installed data file to the repository's own file.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from a1_jump_bringup.graphs import GRAPHS

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in (REPO / "src").glob("*/package.xml"))
NODES = [node for node in GRAPHS["sim"].nodes]
"""The sim graph holds every node executable of the project."""


COLCON_TIMEOUT_S = 300


def colcon_build(base: Path, *options: str) -> Path:
    """Build the workspace under ``base`` (build, install and log there); return the install."""
    command = [
        str(Path(sys.prefix) / "bin" / "colcon"), "--log-base", str(base / "log"),
        "build", "--base-paths", str(REPO / "src"),
        "--build-base", str(base / "build"), "--install-base", str(base / "install"), *options,
    ]
    env = dict(os.environ, PATH=f"{Path(sys.prefix) / 'bin'}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run(
        command, cwd=base, env=env, capture_output=True, text=True, timeout=COLCON_TIMEOUT_S,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"Summary: {len(PACKAGES)} packages finished" in result.stdout, result.stdout
    return base / "install"


@pytest.fixture(scope="session")
def colcon_install(tmp_path_factory) -> Path:
    return colcon_build(tmp_path_factory.mktemp("colcon"))


def installed_data_files(install: Path) -> dict[Path, Path]:
    """The repository's config and gait files, each mapped to where the install puts it."""
    shares = {
        REPO / "config": install / "a1_robot" / "share" / "a1_robot" / "config",
        REPO / "gaits": install / "jump_planner" / "share" / "jump_planner" / "gaits",
    }
    return {
        source: share / source.relative_to(top)
        for top, share in shares.items()
        for source in top.rglob("*")
        if source.is_file() and source.suffix in (".yaml", ".npz", ".md")
    }


def in_sourced_install(install: Path, command: str) -> list[str]:
    return ["bash", "-c", f'source "{install}/setup.bash" && exec {command}']


def without_config_override(env: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in env.items() if k != "A1_JUMP_CONFIG_DIR"}


def test_every_package_and_executable_is_installed(colcon_install):
    for package in PACKAGES:
        assert (colcon_install / package / "share" / package / "package.xml").is_file(), package
    for node in NODES:
        exe = colcon_install / node.package / "lib" / node.package / node.executable
        assert exe.is_file() and os.access(exe, os.X_OK), exe


def test_config_gaits_and_launch_files_are_installed(colcon_install):
    share = colcon_install / "a1_robot" / "share" / "a1_robot" / "config"
    shipped = sorted(p.relative_to(REPO / "config") for p in (REPO / "config").rglob("*.yaml"))
    assert shipped, "config/ holds no yaml"
    assert sorted(p.relative_to(share) for p in share.rglob("*.yaml")) == shipped
    gaits = colcon_install / "jump_planner" / "share" / "jump_planner" / "gaits"
    expected = [p.name for p in (REPO / "gaits").glob("*.npz")]
    expected += [p.name for p in (REPO / "gaits").glob("*.yaml")]
    expected += ["README.md"] if (REPO / "gaits" / "README.md").is_file() else []
    installed = sorted(p.name for p in gaits.iterdir()) if gaits.is_dir() else []
    assert installed == sorted(expected)
    launch = colcon_install / "a1_jump_bringup" / "share" / "a1_jump_bringup" / "launch"
    assert sorted(p.name for p in launch.glob("*.launch.py")) == [
        "hardware.launch.py", "sim.launch.py",
    ]


def test_sourced_install_imports_the_installed_code(colcon_install, tmp_path):
    script = (
        "import a1_robot, a1_robot.config_paths as c; "
        "print(a1_robot.__file__); print(c.config_dir())"
    )
    result = subprocess.run(
        in_sourced_install(colcon_install, f"{sys.executable} -c '{script}'"),
        cwd=tmp_path, env=without_config_override(dict(os.environ)),
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0, result.stderr
    module_file, config = result.stdout.split()
    assert Path(module_file).is_relative_to(colcon_install), module_file
    assert Path(config) == colcon_install / "a1_robot" / "share" / "a1_robot" / "config"


@pytest.mark.parametrize("node", NODES, ids=lambda n: n.executable)
def test_installed_node_starts_and_stops_cleanly(
    colcon_install, node_runner, tmp_path, isolating_args, node
):
    exe = colcon_install / node.package / "lib" / node.package / node.executable
    command = " ".join([f'"{exe}"', *isolating_args(node.executable)])
    started = node_runner.start(
        in_sourced_install(colcon_install, command), tmp_path, node.executable,
        env=without_config_override(node_runner.env),
    )
    node_runner.wait_for_nodes([node.name], [started])
    node_runner.wait_for_output(started, ["parameters: "])
    output = node_runner.stop_cleanly(started)
    if node.executable in ("mpc_node", "pd_node"):
        share = colcon_install / "a1_robot" / "share" / "a1_robot" / "config"
        assert f"defaults from {share / (node.executable + '.yaml')}" in output, output


def test_symlink_install_links_every_data_file_to_the_repository(tmp_path_factory):
    base = tmp_path_factory.mktemp("colcon_symlink")
    install = colcon_build(base, "--symlink-install")
    files = installed_data_files(install)
    assert len(files) > 20, files  # the parameter files, courses and the whole gait library
    for source, installed in files.items():
        assert installed.is_symlink(), installed
        assert installed.resolve() == source.resolve(), installed
    # Nothing was written outside the build, install and log directories.
    assert sorted(p.name for p in base.iterdir()) == ["build", "install", "log"]
