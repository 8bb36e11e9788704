"""``a1-jump launch <graph>``: start a node graph's processes where ``ros2 launch`` is missing.

The venv has rclpy but neither ``launch`` nor ``ros2cli``; this runner starts the same processes
with the same parameter files as ``launch/<graph>.launch.py`` (both read
:mod:`a1_jump_bringup.graphs`). Behaviour:

- each child runs in its own process group, so a terminal's Ctrl-C reaches the runner only; the
  runner forwards SIGINT to every child's group (nodes shut down through rclpy's idiom);
- when one child exits, for any reason, or the runner gets SIGINT/SIGTERM, every child still
  running gets SIGINT, then SIGTERM and SIGKILL (to its whole group) after a grace period;
- each output line of a child is printed as ``[<node name>] <line>``;
- exit status: the first non-zero status among the child that ended first and then the others
  (a child killed by signal N counts as 128 + N), else 0.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from a1_jump_bringup.graphs import (
    GRAPHS,
    Graph,
    get_graph,
    parameter_overrides,
    params_file_paths,
    ros_arguments,
)

STOP_GRACE_S = 5.0
"""Time each stop step (SIGINT, then SIGTERM) gets before the next, harsher one [s]."""
POLL_PERIOD_S = 0.05
"""How often the runner checks its children while they run [s]."""


@dataclass(frozen=True)
class ChildSpec:
    """One process to run: a name for its output prefix and its command line."""

    name: str
    argv: tuple[str, ...]


def executable_path(package: str, executable: str) -> Path:
    """Return the installed ``lib/<package>/<executable>``, colcon install first, else the venv.

    Raises:
        FileNotFoundError: neither exists; the message names both places looked in.
    """
    candidates = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        from ament_index_python.packages import PackageNotFoundError, get_package_prefix

        try:
            candidates.append(Path(get_package_prefix(package)) / "lib" / package / executable)
        except PackageNotFoundError:
            pass
    # setup.cfg's [develop] script_dir: the editable venv install keeps the same layout.
    candidates.append(Path(sys.prefix) / "lib" / package / executable)
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    raise FileNotFoundError(
        f"executable {executable!r} of package {package!r} not found in "
        f"{[str(c) for c in candidates]}; run scripts/setup.sh or colcon build"
    )


def graph_children(
    graph: Graph,
    config_directory: Path,
    extra_params_file: Path | None = None,
    arguments: dict[str, str] | None = None,
) -> list[ChildSpec]:
    """Return the command line of each node of ``graph`` (the launch files' equivalent).

    ``arguments`` are ``name:=value`` launch arguments: each goes as ``-p name:=value`` to every
    node declaring that parameter (:func:`a1_jump_bringup.graphs.parameter_overrides`).

    Raises:
        FileNotFoundError: an executable or a parameter file is missing.
        KeyError: an argument no node declares.
    """
    overrides = (parameter_overrides(graph, config_directory, arguments) if arguments
                 else {node.name: [] for node in graph.nodes})
    children = []
    for node in graph.nodes:
        files = params_file_paths(node, config_directory, extra_params_file)
        ros_args = ros_arguments(files)
        if overrides[node.name]:
            ros_args = (ros_args or ["--ros-args"]) + overrides[node.name]
        argv = [str(executable_path(node.package, node.executable)), *ros_args]
        children.append(ChildSpec(node.name, tuple(argv)))
    return children


class Child:
    """A running child process and the thread that prefixes its output."""

    def __init__(self, spec: ChildSpec, out: TextIO, out_lock: threading.Lock) -> None:
        self.spec = spec
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.process = subprocess.Popen(
            spec.argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, env=env, start_new_session=True, text=True, bufsize=1,
        )
        self._reader = threading.Thread(
            target=self._copy_output, args=(out, out_lock), name=f"output-{spec.name}",
            daemon=True,
        )
        self._reader.start()

    def _copy_output(self, out: TextIO, out_lock: threading.Lock) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            with out_lock:
                out.write(f"[{self.spec.name}] {line.rstrip(chr(10))}\n")
                out.flush()

    def signal_group(self, signum: int) -> None:
        """Send ``signum`` to the child's process group if the child still runs."""
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signum)
            except ProcessLookupError:
                pass  # it exited between the poll and the kill

    def finish_output(self) -> None:
        """Wait for the output thread to copy the child's last lines."""
        self._reader.join(timeout=1.0)


def exit_status(returncode: int) -> int:
    """Return a child's exit status as a shell reports it (killed by signal N: 128 + N)."""
    return 128 - returncode if returncode < 0 else returncode


def run_children(
    specs: Sequence[ChildSpec], out: TextIO | None = None, stop_grace_s: float = STOP_GRACE_S
) -> int:
    """Run ``specs`` together until one ends or the runner is interrupted; stop all; see module.

    Must be called from the main thread (it installs SIGINT/SIGTERM handlers, restored on return).

    Returns:
        The exit status described in the module docstring.
    """
    out = sys.stdout if out is None else out
    out_lock = threading.Lock()
    stop_requested = threading.Event()

    def request_stop(signum: int, _frame: object) -> None:
        stop_requested.set()

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    children: list[Child] = []
    first_ended: Child | None = None
    try:
        for spec in specs:
            children.append(Child(spec, out, out_lock))
        while not stop_requested.is_set() and first_ended is None:
            first_ended = next((c for c in children if c.process.poll() is not None), None)
            time.sleep(POLL_PERIOD_S)
    finally:
        stop_children(children, stop_grace_s)
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    ordered = ([first_ended] if first_ended else []) + [c for c in children if c is not first_ended]
    for child in ordered:
        child.finish_output()
    with out_lock:
        for child in ordered:
            out.write(f"[runner] {child.spec.name} exited with {child.process.returncode}\n")
        out.flush()
    statuses = [exit_status(c.process.returncode) for c in ordered]
    return next((s for s in statuses if s != 0), 0)


def stop_children(children: list[Child], grace_s: float) -> None:
    """Stop every child still running: SIGINT, then SIGTERM, then SIGKILL, ``grace_s`` apart."""
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        running = [c for c in children if c.process.poll() is None]
        if not running:
            return
        for child in running:
            child.signal_group(signum)
        deadline = time.monotonic() + grace_s
        for child in running:
            try:
                child.process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``a1-jump launch`` arguments to ``parser``."""
    parser.add_argument("graph", choices=sorted(GRAPHS), help="which graph to start")
    parser.add_argument(
        "--params-file", type=Path, default=None,
        help="ROS parameter file applied last to every node (each takes its own section)",
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="print the command lines instead of running them"
    )
    parser.add_argument(
        "arguments", nargs="*", metavar="name:=value",
        help="launch arguments, as ros2 launch takes them: params_file:=FILE, or a parameter "
             "given to every node that declares it (course_file:=case2)",
    )


def launch_arguments(items: list[str]) -> dict[str, str]:
    """Parse ``name:=value`` items (ros2 launch's syntax).

    Raises:
        ValueError: an item without ``:=`` or with an empty name.
    """
    parsed = {}
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            raise ValueError(f"launch argument {item!r} is not name:=value")
        parsed[name] = value
    return parsed


def run(args: argparse.Namespace) -> int:
    """Start the chosen graph and return its exit status (see the module docstring)."""
    from a1_robot.config_paths import config_dir

    try:
        arguments = launch_arguments(args.arguments)
        params_file = arguments.pop("params_file", None)
        extra = args.params_file or (Path(params_file) if params_file else None)
        children = graph_children(get_graph(args.graph), config_dir(),
                                  extra.resolve() if extra is not None else None, arguments)
    except (FileNotFoundError, KeyError, ValueError) as error:
        print(f"a1-jump launch: {error.args[0]}", file=sys.stderr)
        return 2
    if args.dry_run:
        for child in children:
            print(" ".join(child.argv))
        return 0
    return run_children(children)
