"""Repository-wide pytest policy.

Under CI (``CI=true``) a test skipped because something is missing (an import, a dependency, a
tool) fails the run: a green CI must mean every test ran. This covers skips while a test runs
(``pytest.skip``, a function-level ``pytest.importorskip``) and skips while a module is
collected (a module-level ``pytest.importorskip``). Tests that skip for a stated, legitimate
reason (e.g. no privilege for network namespaces) must say so in their reason and not use the
words of :data:`MISSING_DEPENDENCY`.

Also, any run fails if it leaves a new ``MUJOCO_LOG.TXT`` in the repository root: MuJoCo writes
that file into the working directory on a warning (an unstable step, NaN controls), so a test
that provokes warnings must ``monkeypatch.chdir(tmp_path)`` (or start its processes there).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

MISSING_DEPENDENCY = re.compile(
    r"could not import|no module named|not installed|missing dependency|not found", re.IGNORECASE
)
CI_TRUE_VALUES = ("1", "true", "yes")
MUJOCO_LOG = "MUJOCO_LOG.TXT"


class MissingDependencyPolicy:
    """Collects skips for a missing dependency and fails a CI session that has any."""

    def __init__(self) -> None:
        self.missing: list[str] = []

    def _remember(self, report: pytest.TestReport | pytest.CollectReport) -> None:
        if not report.skipped:
            return
        longrepr = report.longrepr
        reason = str(longrepr[2]) if isinstance(longrepr, tuple) else str(longrepr)
        if MISSING_DEPENDENCY.search(reason):
            self.missing.append(f"{report.nodeid}: {reason}")

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        """Remember tests skipped for a missing dependency while they ran."""
        self._remember(report)

    def pytest_collectreport(self, report: pytest.CollectReport) -> None:
        """Remember modules skipped for a missing dependency while they were collected."""
        self._remember(report)

    def pytest_sessionfinish(self, session: pytest.Session) -> None:
        """Fail the CI session if any test or module was skipped for a missing dependency."""
        if os.environ.get("CI", "").lower() not in CI_TRUE_VALUES or not self.missing:
            return
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line("CI: tests skipped for a missing dependency:", red=True)
            for line in self.missing:
                reporter.write_line("  " + line, red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


class StrayMujocoLogGuard:
    """Fails the session if it wrote ``MUJOCO_LOG.TXT`` into the repository root."""

    def __init__(self, root: Path) -> None:
        self.path = root / MUJOCO_LOG
        self.before = self._stamp()

    def _stamp(self) -> tuple[int, int] | None:
        try:
            stat = self.path.stat()
        except FileNotFoundError:
            return None
        return (stat.st_mtime_ns, stat.st_size)

    def pytest_sessionfinish(self, session: pytest.Session) -> None:
        """Fail if the log appeared or grew during the session."""
        after = self._stamp()
        if after is None or after == self.before:
            return
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line(
                f"{self.path} was written during this run: a test made MuJoCo warn in the "
                "repository root (run it in tmp_path)",
                red=True,
            )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_configure(config: pytest.Config) -> None:
    """Install the CI policy and the MuJoCo log guard for this session."""
    config.pluginmanager.register(MissingDependencyPolicy(), "a1-jump-missing-dependency-policy")
    config.pluginmanager.register(StrayMujocoLogGuard(config.rootpath), "a1-jump-mujoco-log-guard")
