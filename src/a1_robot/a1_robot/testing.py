"""Deadline loops for tests: wait for a condition, not for a guessed time.

A test that sleeps a fixed time to let something happen (a process start, a message arrive, a
file appear) is slow on a fast machine and flaky on a loaded one. These helpers poll the
condition instead and, at the deadline, fail with what was awaited. They live in the base
package so the unit tests of every package and the process-level tests share them, with pytest
or under ``colcon test``; they raise ``AssertionError`` and import no test framework.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Protocol, TypeVar

T = TypeVar("T")
POLL_PERIOD_S = 0.05
"""How often a condition is polled: short against every timeout the tests use."""


class WatchedProcess(Protocol):
    """A started process a wait gives up on when it exits (the tests' ``NodeProcess``)."""

    @property
    def process(self) -> subprocess.Popen:
        """The running process."""

    def output(self) -> str:
        """Everything it printed so far."""


class WaitTimeoutError(AssertionError):
    """A condition did not hold by its deadline, or a watched process exited first."""


def poll_until(
    condition: Callable[[], T], timeout_s: float, poll_period_s: float = POLL_PERIOD_S
) -> T | None:
    """Return ``condition()``'s first truthy value, or None once ``timeout_s`` has passed.

    For waits whose caller judges what it got (e.g. "as many samples as arrived in 10 s").
    """
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            return None
        time.sleep(poll_period_s)


def wait_until(
    condition: Callable[[], T],
    what: str,
    timeout_s: float,
    *,
    watch: Iterable[WatchedProcess] = (),
    poll_period_s: float = POLL_PERIOD_S,
    details: Callable[[], str] | None = None,
) -> T:
    """Return ``condition()``'s first truthy value, or fail naming ``what``.

    Raises :class:`WaitTimeoutError` at the deadline, or as soon as a process in ``watch``
    exits (with its output); ``details()``, if given, adds the state worth seeing.
    """
    watched = list(watch)

    def holds_while_watched_run() -> T:
        value = condition()
        if not value:
            for started in watched:
                if started.process.poll() is not None:
                    raise WaitTimeoutError(
                        f"exited with {started.process.returncode} while waiting for {what}:\n"
                        f"{started.output()}"
                    )
        return value

    value = poll_until(holds_while_watched_run, timeout_s, poll_period_s)
    if value is None:
        extra = "" if details is None else f"; {details()}"
        logs = "".join(f"\n{started.output()}" for started in watched)
        raise WaitTimeoutError(f"timed out after {timeout_s} s waiting for {what}{extra}{logs}")
    return value


def process_ended(pid: int) -> bool:
    """Whether process ``pid`` is gone or a zombie (killed, not yet reaped by its parent)."""
    stat = Path(f"/proc/{pid}/stat")
    try:
        # the state follows the parenthesised command name, which may hold spaces
        return stat.read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (FileNotFoundError, ProcessLookupError):
        return True
