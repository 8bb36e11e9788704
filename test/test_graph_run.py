"""The node graph runs a course: outcomes, compared with the headless harness on the same cores.

- The first three jumps of Case I in graph mode (four processes over Fast DDS and the A1 UDP
  protocol, ``a1-jump run``) land every jump the headless harness lands with the same state
  source: each on its stone (the judge: every foot over it, which allows a foot up to 7 cm past
  its foothold, the stone's 5 cm margin and the foot's radius: the harness tests' 5 cm is not
  asked, as the harness's rear feet land 2-5 cm ahead and the graph's timing adds up to 4.8 cm)
  touching nothing, the first within :data:`FIRST_LANDING_VS_HARNESS_M` of the harness's landing
  (the same cores), the MPC's corrections added on about as many ticks as in the harness; the
  run's summary has the contract's keys and pd_node's timing figures. The graph is not the
  harness tick for tick: the MPC's correction reaches pd_node 0-3 simulated ms after its tracker
  state on an idle machine (the harness: 1 ms), more on a loaded one, and the loop amplifies
  that. Measured: the first landing 0.1-0.7 mm from the harness's idle, 6.1 mm in the
  fresh-clone CI run of 1f9e492; the third 0.1-0.8 cm idle, 4.8 cm on one foot in the CI run of
  cf56eda. The full Case I comparison is ``benchmarks/bench_graph.py``'s: over ten jumps the two
  compositions, one in lockstep over DDS, the other in one process, part where the loop is
  marginal (lateral drift, the robust-loop issue), which a test must not depend on.
- Killing mpc_node in the middle of a run leaves pd_node on PD + feed-forward alone: it logs the
  dropped (stale) correction once and goes on commanding, untripped.
"""

from __future__ import annotations

import io
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from a1_jump_bringup.harness import HarnessSettings, LockstepHarness, summary_of
from a1_jump_bringup.run_cli import GraphRun
from a1_jump_bringup.run_report import SUMMARY_KEYS
from a1_robot.course import load_course
from jump_planner.gait_library import GaitLibrary

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parents[1]
FIRST_LANDING_VS_HARNESS_M = 0.015
"""The first landing, before the loop has amplified much: the MPC's latency alone moved it by
0.1-6.1 mm (module docstring); a reference in another frame or a missing feed-forward moves it
by centimetres. (Leaving the MPC out moves it by only 0.6 cm: CORRECTIONS_USED_VS_HARNESS
checks that the MPC acts.)"""
CORRECTIONS_USED_VS_HARNESS = 0.8
"""The graph's stance ticks with an MPC correction added, at least this fraction of the
harness's (the graph's first correction of a jump comes 0-3 ms later than the harness's)."""


def first_jumps_course(tmp_path: Path, jumps: int) -> Path:
    case1 = yaml.safe_load((REPO / "config" / "courses" / "case1.yaml").read_text())
    path = tmp_path / f"case1_first{jumps}.yaml"
    path.write_text(yaml.safe_dump({"distances_m": case1["distances_m"][:jumps]}))
    return path


def landed_x(jumps: list[dict]) -> np.ndarray:
    return np.array([[np.nan if x is None else x for x in j["landed_x_m"]] for j in jumps])


def compare_graph_with_harness(tmp_path: Path, course_path: Path, ros_env) -> None:
    course = load_course(course_path)
    library = GaitLibrary.load(REPO / "gaits")
    harness = LockstepHarness(course, HarnessSettings.from_config(
        use_mpc=True, state_source="estimator"), library).run()
    headless = summary_of(harness)
    out = io.StringIO()
    run = GraphRun(course, use_mpc=True, state="estimator", log_dir=tmp_path / "graph", out=out)
    graph = run.run()
    log = (tmp_path / "graph" / "graph.log").read_text()
    assert graph is not None, out.getvalue()
    assert tuple(graph) == SUMMARY_KEYS
    assert "exit statuses: {'sim_node': 0, 'pd_node': 0, 'mpc_node': 0, " in out.getvalue(), log
    landed_by_harness = [j.landed and not j.body_contacts for j in harness.jumps]
    assert landed_by_harness[0], "the harness must land the course's first jump (the reference)"
    jumps = run.jumps
    for index, landed in enumerate(landed_by_harness):
        if not landed:
            break
        assert index < len(jumps), (out.getvalue(), log[-3000:])
        assert jumps[index]["landed"] and not jumps[index]["body_contacts"], out.getvalue()
        if index == 0:
            difference = landed_x([jumps[0]]) - np.array([harness.jumps[0].landed_x_m])
            assert np.max(np.abs(difference)) < FIRST_LANDING_VS_HARNESS_M, (difference,
                                                                             out.getvalue())
    assert graph["pd_period_us"] is not None and graph["pd_compute_us"] is not None
    assert graph["mpc_solve_ms"] is not None
    # the MPC acts in the graph as in the harness: its corrections reach pd_node, which adds
    # them on about as many stance ticks (the landings alone cannot tell: without the MPC the
    # first one moves by 0.6 cm, less than the graph's timing moves it)
    used = int(run.diagnostics["pd_node"]["ticks_correction_used"])
    assert used >= CORRECTIONS_USED_VS_HARNESS * harness.corrections_used > 0, (
        used, harness.corrections_used)
    assert graph["real_time_factor"] > 0.0
    assert graph["jumps_completed"] >= headless["jumps_completed"]
    # pd_node's weighing of the standing robot reached mpc_node over DDS before the run's start
    mpc = run.diagnostics["mpc_node"]
    assert (int(mpc["runs"]), int(mpc["unweighed_runs"])) == (1, 0), mpc
    assert float(mpc["run_payload_kg"]) == pytest.approx(harness.mpc_run_payload_kg, abs=0.01)
    assert int(mpc["payload_weight_runs"]) == int(harness.mpc_payload_weights)


def test_three_case1_jumps_in_the_graph_land_as_in_the_harness(tmp_path, ros_env):
    compare_graph_with_harness(tmp_path, first_jumps_course(tmp_path, 3), ros_env)


def venv_executable(name: str) -> str:
    return str(Path(sys.prefix) / "bin" / name)


def test_killing_mpc_node_leaves_pd_and_feed_forward_alone(node_runner, tmp_path, udp_port):
    sim_time = ["--params-file", str(REPO / "config" / "sim_time.yaml")]
    course = first_jumps_course(tmp_path, 4)
    sim = node_runner.start([venv_executable("sim_node"), "--ros-args", "-p",
                             f"udp_port:={udp_port}", "-p", f"course_file:={course}"],
                            tmp_path, "sim_node")
    node_runner.wait_for_output(sim, ["waiting for the first command"])
    mpc = node_runner.start([venv_executable("mpc_node"), "--ros-args", *sim_time],
                            tmp_path, "mpc_node")
    planner = node_runner.start([venv_executable("gait_library_node"), "--ros-args", *sim_time],
                                tmp_path, "gait_library_node")
    node_runner.wait_for_nodes(["sim_node", "mpc_node", "gait_library_node"],
                               [sim, mpc, planner])
    pd = node_runner.start([venv_executable("pd_node"), "--ros-args", "-p",
                            f"robot_port:={udp_port}", "-p", "arm_on_start:=true", *sim_time],
                           tmp_path, "pd_node")
    # the first periodic reference has started: corrections are flowing
    node_runner.wait_for_output(pd, ["touchdown", "periodic D=0.780"], timeout_s=180.0)
    assert "MPC correction dropped" not in pd.output()
    mpc.process.send_signal(signal.SIGKILL)
    mpc.process.wait(timeout=10)
    node_runner.wait_for_output(pd, ["MPC correction dropped: stale"], timeout_s=60.0)
    # the loop goes on without the MPC (PD + feed-forward alone: whether this jump then lands
    # is the paper's point, not this test's): still commanding, no trip, the drop logged once
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:
        assert pd.process.poll() is None, pd.output()
        time.sleep(0.1)
    output = pd.output()
    assert output.count("MPC correction dropped") == 1, output  # once, not every tick
    assert "tripped" not in output and "watchdog" not in output, output
    for process in (pd, planner, sim):
        node_runner.stop_cleanly(process)
