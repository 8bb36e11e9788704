"""The root conftest's CI policy: a skip for a missing dependency fails a CI run, others do not.

Each case runs pytest in a temporary directory whose only conftest is a copy of the repository's
root ``conftest.py``, with ``CI=true`` and without ``CI``, next to a module whose test passes.
"""

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

ROOT_CONFTEST = Path(__file__).resolve().parents[1] / "conftest.py"
ABSENT_MODULE = "a1_jump_module_that_does_not_exist"

FUNCTION_LEVEL = f"""
import pytest

def test_needs_the_module():
    pytest.importorskip("{ABSENT_MODULE}")
"""

MODULE_LEVEL = f"""
import pytest

pytest.importorskip("{ABSENT_MODULE}")

def test_needs_the_module():
    assert True
"""

TOOL_MISSING = """
import pytest

def test_needs_a_tool():
    pytest.skip("unshare(1) or ip(8) not installed")
"""

NO_PRIVILEGE = """
import pytest

def test_needs_a_privilege():
    pytest.skip("no privilege to create a network namespace: unshare: Operation not permitted")
"""


@pytest.fixture
def policy_dir(pytester):
    pytester.makeconftest(ROOT_CONFTEST.read_text())
    return pytester


def run(pytester, monkeypatch, ci, in_subprocess=False, **files):
    if ci:
        monkeypatch.setenv("CI", "true")
    else:
        monkeypatch.delenv("CI", raising=False)
    pytester.makepyfile(test_other="def test_runs():\n    assert True\n", **files)
    runner = pytester.runpytest_subprocess if in_subprocess else pytester.runpytest
    return runner("-p", "no:cacheprovider")


@pytest.mark.parametrize(
    "source", [FUNCTION_LEVEL, MODULE_LEVEL, TOOL_MISSING], ids=["function", "module", "tool"]
)
def test_a_skip_for_a_missing_dependency_fails_under_ci(policy_dir, monkeypatch, source):
    result = run(policy_dir, monkeypatch, ci=True, test_case=source)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    result.stdout.fnmatch_lines(["*CI: tests skipped for a missing dependency:*", "*test_case*"])
    assert result.parseoutcomes() == {"passed": 1, "skipped": 1}  # the session fails, no test


@pytest.mark.parametrize(
    "source", [FUNCTION_LEVEL, MODULE_LEVEL, TOOL_MISSING], ids=["function", "module", "tool"]
)
def test_the_same_skip_passes_without_ci(policy_dir, monkeypatch, source):
    result = run(policy_dir, monkeypatch, ci=False, test_case=source)
    assert result.ret == pytest.ExitCode.OK
    assert result.parseoutcomes() == {"passed": 1, "skipped": 1}
    assert "CI: tests skipped" not in result.stdout.str()


def test_a_skip_for_a_stated_reason_passes_under_ci(policy_dir, monkeypatch):
    result = run(policy_dir, monkeypatch, ci=True, test_case=NO_PRIVILEGE)
    assert result.ret == pytest.ExitCode.OK
    assert result.parseoutcomes() == {"passed": 1, "skipped": 1}
    assert "CI: tests skipped" not in result.stdout.str()


NAN_CONTROLS = """
import mujoco
import numpy as np

MODEL = (
    '<mujoco><worldbody><body><joint name="j" type="hinge"/><geom size="0.1"/></body>'
    '</worldbody><actuator><motor joint="j"/></actuator></mujoco>'
)

def test_nan_controls(tmp_path, monkeypatch):
    if {in_tmp}:
        monkeypatch.chdir(tmp_path)
    model = mujoco.MjModel.from_xml_string(MODEL)
    data = mujoco.MjData(model)
    data.ctrl[:] = np.nan
    mujoco.mj_step(model, data)
    assert data.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number == 1
"""


@pytest.mark.parametrize("in_tmp", [False, True], ids=["in_root", "in_tmp_path"])
def test_a_mujoco_warning_log_left_in_the_root_fails_the_run(policy_dir, monkeypatch, in_tmp):
    # MuJoCo writes MUJOCO_LOG.TXT into the working directory on a warning (here NaN controls);
    # a subprocess, as MuJoCo's extension cannot be imported twice into one process
    source = NAN_CONTROLS.format(in_tmp=in_tmp)
    result = run(policy_dir, monkeypatch, ci=False, in_subprocess=True, test_case=source)
    written = (policy_dir.path / "MUJOCO_LOG.TXT").exists()
    assert written != in_tmp
    assert result.parseoutcomes() == {"passed": 2}
    if in_tmp:
        assert result.ret == pytest.ExitCode.OK
    else:
        assert result.ret == pytest.ExitCode.TESTS_FAILED
        result.stdout.fnmatch_lines(["*MUJOCO_LOG.TXT was written during this run*"])
