"""The a1-jump command: one entry point for the project's offline and batch tools.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and ``run(args) -> int``;
modules are imported only when their subcommand runs, so ``a1-jump --help`` stays fast.

Output piped into a reader that stops early (``a1-jump sim-course | head -1``) ends the command
quietly with status 141, as a Unix tool killed by SIGPIPE does, instead of a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    # name: (module, one-line help)
    "run": ("a1_jump_bringup.run_cli", "run a course: the node graph (default) or headless"),
    "launch": ("a1_jump_bringup.runner", "start a node graph (sim, hardware) like its launch file"),
    "lifecycle": ("a1_jump_bringup.lifecycle_cli", "get or change a managed node's state"),
    "sim-course": ("a1_jump_bringup.sim_course", "simulate a course, hold the stance"),
    "harness": ("a1_jump_bringup.harness_cli", "run a course closed loop in the lockstep harness"),
    "eval": ("a1_jump_bringup.eval_cli", "success rate over random courses, headless, parallel"),
    "eval-compare": ("a1_jump_bringup.eval_compare",
                     "two evaluations of the same courses, paired: gained, lost, McNemar p"),
    "trajopt": ("jump_planner.trajopt_cli", "optimize periodic/start/stop jumps, write gait files"),
    "plot-gait": ("jump_planner.plot_gait_cli", "PNG plots of a gait file"),
    "plot": ("a1_jump_bringup.bag_plot", "PNG plots of a run's bag"),
    "replay": ("a1_jump_bringup.replay_cli",
               "republish a run's bag over DDS, or re-run the MPC on it (--mpc)"),
}

DESCRIPTION = "The a1-jump command: one entry point for the project's offline and batch tools."
"""``--help``'s description: plain text (argparse prints it as it is, markup included)."""

BROKEN_PIPE_EXIT_STATUS = 128 + signal.SIGPIPE
"""What a shell reports for a tool killed by SIGPIPE (141 on Linux)."""


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen subcommand; returns the process exit code.

    A closed standard output (the reader of a pipe gone) ends it with
    :data:`BROKEN_PIPE_EXIT_STATUS` and no traceback, wherever the write failed.
    """
    try:
        try:
            return _parse_and_run(argv)
        finally:
            sys.stdout.flush()  # here, not at interpreter exit where the error cannot be caught
    except BrokenPipeError:
        # The idiom of the Python docs (signal module, "Note on SIGPIPE"): point stdout at
        # devnull so the interpreter's final flush of what is still buffered does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
        return BROKEN_PIPE_EXIT_STATUS


def _parse_and_run(argv: list[str] | None) -> int:
    parser = argparse.ArgumentParser(prog="a1-jump", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((a for a in argv if not a.startswith("-")), None)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        sub_parser = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            module = importlib.import_module(module_name)
            module.add_arguments(sub_parser)
            sub_parser.set_defaults(_run=module.run)
    args = parser.parse_args(argv)
    return int(args._run(args))


if __name__ == "__main__":
    sys.exit(main())
