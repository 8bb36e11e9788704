"""No core module imports rclpy, directly or through anything it imports.

Cores are every module of the six packages except the ROS adapters: ``*_node.py``, the ``ros/``
sub-packages, the launch-description builder, the process runner, the lifecycle client and the
CLI. Each module is
imported in a fresh interpreter (one interpreter serves a run of modules until one of them pulls
rclpy in; the next module then starts a fresh one, so no module is judged with rclpy preloaded).
"""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
PACKAGES = (
    "a1_robot", "jump_planner", "jump_mpc", "joint_pd_bridge", "a1_sim_bridge", "a1_jump_bringup",
)
ADAPTER_MODULES = {
    "a1_jump_bringup.cli", "a1_jump_bringup.runner", "a1_jump_bringup.launch_graph",
    "a1_jump_bringup.lifecycle_cli", "a1_jump_bringup.lifecycle_client",
}

PROBE = """
import importlib, json, sys
for name in sys.argv[1:]:
    try:
        importlib.import_module(name)
    except Exception as error:  # reported to the test, which fails on it
        print(json.dumps({"module": name, "error": f"{type(error).__name__}: {error}"}))
        continue
    loaded = sorted(m for m in sys.modules if m == "rclpy" or m.startswith("rclpy."))
    print(json.dumps({"module": name, "rclpy": loaded[:3]}), flush=True)
    if loaded:
        break
"""


def is_adapter(module: str) -> bool:
    parts = module.split(".")
    return parts[-1].endswith("_node") or "ros" in parts[1:] or module in ADAPTER_MODULES


def core_modules() -> list[str]:
    modules = []
    for package in PACKAGES:
        root = REPO / "src" / package
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            if not is_adapter(name):
                modules.append(name)
    return modules


def probe(modules: list[str]) -> dict[str, dict]:
    results: dict[str, dict] = {}
    pending = list(modules)
    while pending:
        run = subprocess.run(
            [sys.executable, "-c", PROBE, *pending], capture_output=True, text=True, timeout=300,
        )
        lines = [json.loads(line) for line in run.stdout.splitlines() if line.startswith("{")]
        assert lines, f"probe printed nothing:\n{run.stderr}"
        for line in lines:
            results[line["module"]] = line
        pending = pending[pending.index(lines[-1]["module"]) + 1:]
    return results


def test_the_adapter_filter_sees_the_known_layout():
    modules = core_modules()
    assert "a1_robot.param_schema" in modules and "a1_robot.interfaces" in modules
    assert "a1_robot.ros.params" not in modules and "a1_robot.ros" not in modules
    assert not any(m.endswith("_node") for m in modules)
    assert is_adapter("jump_mpc.mpc_node") and is_adapter("a1_jump_bringup.runner")


def test_no_core_module_imports_rclpy():
    modules = core_modules()
    results = probe(modules)
    assert sorted(results) == sorted(modules)
    broken = {m: r["error"] for m, r in results.items() if "error" in r}
    assert not broken, f"core modules that fail to import: {broken}"
    impure = {m: r["rclpy"] for m, r in results.items() if r.get("rclpy")}
    assert not impure, f"core modules importing rclpy (move that code to a node or ros/): {impure}"


def test_the_probe_detects_rclpy(tmp_path):
    # The check itself can fail: an adapter module is reported as importing rclpy.
    results = probe(["a1_robot.ros.qos"])
    assert results["a1_robot.ros.qos"]["rclpy"]
