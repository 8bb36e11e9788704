"""Repository-wide pytest policy.

Under CI (``CI=true``) a test skipped because something is missing (an import, a dependency, a
tool) fails the run: a green CI must mean every test ran. Tests that skip for a stated, legitimate
reason (e.g. no privilege for network namespaces) must say so in their reason and not use the
words below.
"""

from __future__ import annotations

import os
import re

import pytest

MISSING_DEPENDENCY = re.compile(
    r"could not import|no module named|not installed|missing dependency|not found", re.IGNORECASE
)
_missing: list[str] = []


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    """Remember tests skipped for a missing dependency."""
    if report.skipped and isinstance(report.longrepr, tuple):
        reason = str(report.longrepr[2])
        if MISSING_DEPENDENCY.search(reason):
            _missing.append(f"{report.nodeid}: {reason}")


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the CI session if any test was skipped for a missing dependency."""
    if os.environ.get("CI", "").lower() in ("1", "true", "yes") and _missing:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line("CI: tests skipped for a missing dependency:", red=True)
            for line in _missing:
                reporter.write_line("  " + line, red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
