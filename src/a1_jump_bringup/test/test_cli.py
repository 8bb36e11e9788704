"""The a1-jump entry point itself: plain-text help, and a reader that closes the pipe early."""

import os
import subprocess
import sys

import pytest

from a1_jump_bringup.cli import BROKEN_PIPE_EXIT_STATUS, SUBCOMMANDS, main


def test_help_is_plain_text(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "The a1-jump command: one entry point" in out
    assert "``" not in out and ":class:" not in out
    assert all(name in out for name in SUBCOMMANDS)


def run_into_closed_pipe(*args: str) -> subprocess.CompletedProcess:
    """Run ``a1-jump ARGS`` with its stdout the write end of a pipe whose reader is closed."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run(
            [sys.executable, "-m", "a1_jump_bringup.cli", *args],
            stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=120,
        )
    finally:
        os.close(write_end)


def test_a_closed_pipe_ends_quietly_with_the_sigpipe_status():
    done = run_into_closed_pipe("sim-course", "--course", "experiment_box", "--seconds", "0.01")
    assert done.stderr == ""  # no BrokenPipeError traceback, no "Exception ignored"
    assert done.returncode == BROKEN_PIPE_EXIT_STATUS == 141
