"""run_node's clean-up: executor shut down, then node destroyed, then rclpy shut down."""

import signal
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from a1_robot.param_schema import ParameterConfigError
from a1_robot.ros.node_main import run_node
from a1_robot.testing import poll_until


@pytest.fixture
def events(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    log: list[str] = []
    yield log
    rclpy.try_shutdown()


def recording_executor(events):
    class RecordingExecutor(SingleThreadedExecutor):
        def shutdown(self, timeout_sec=None):
            events.append("executor.shutdown")
            return super().shutdown(timeout_sec)

    def make():
        events.append("executor")
        return RecordingExecutor()

    return make


def node_raising(events, exception):
    """A node whose first timer tick raises ``exception`` out of the executor's spin."""

    class ProbeNode(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            self.create_timer(0.001, self._tick)

        def _tick(self):
            raise exception

        def destroy_node(self):
            events.append(f"destroy_node (rclpy ok: {rclpy.ok()})")
            super().destroy_node()

    return ProbeNode


def test_ctrl_c_shuts_the_executor_down_before_destroying_the_node(events):
    run_node(node_raising(events, KeyboardInterrupt()), [], recording_executor(events))
    assert events == ["executor", "executor.shutdown", "destroy_node (rclpy ok: True)"]
    assert not rclpy.ok()


def test_a_crashing_callback_still_cleans_up_and_propagates(events):
    with pytest.raises(RuntimeError, match="boom"):
        run_node(node_raising(events, RuntimeError("boom")), [], recording_executor(events))
    assert events == ["executor", "executor.shutdown", "destroy_node (rclpy ok: True)"]
    assert not rclpy.ok()


def test_bad_parameters_exit_2_and_the_unused_executor_is_shut_down(events):
    def make_node():
        raise ParameterConfigError("probe: parameter 'rate_hz' (override): -5.0 is below")

    with pytest.raises(SystemExit) as exit_info:
        run_node(make_node, [], recording_executor(events))
    assert exit_info.value.code == 2
    assert events == ["executor", "executor.shutdown"]  # built first, never spun
    assert not rclpy.ok()


def test_ctrl_c_while_the_node_is_being_built_is_a_clean_exit(events):
    class InterruptedWhileBuilding(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            rclpy.shutdown()  # what rclpy's SIGINT handler does to the context
            self.create_timer(0.1, lambda: None)  # the next rcl call now fails

        def destroy_node(self):
            events.append("destroy_node")
            super().destroy_node()

    run_node(InterruptedWhileBuilding, [], recording_executor(events))  # no exception
    assert not rclpy.ok()


def test_a_real_ctrl_c_while_the_node_is_being_built_never_lands_inside_rclpy(events):
    # CI: a SIGINT inside create_publisher (publisher listed, its event handlers not yet) left
    # the node half-registered and destroy_node failed with "list.remove(x): x not in list"
    class SignalledWhileBuilding(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            try:
                # through rclpy's handler, as a Ctrl-C; the Python handler runs before it returns
                signal.raise_signal(signal.SIGINT)
                events.append("built on")
            except KeyboardInterrupt:
                events.append("interrupted inside the constructor")
                raise

        def destroy_node(self):
            events.append("destroy_node")  # rclpy shuts the context down on its own thread
            super().destroy_node()

    before = signal.getsignal(signal.SIGINT)
    run_node(SignalledWhileBuilding, [], recording_executor(events))  # no exception
    assert events == ["executor", "built on", "executor.shutdown", "destroy_node"]
    assert not rclpy.ok()
    assert signal.getsignal(signal.SIGINT) is before  # the caller's handler is back


def test_an_rcl_failure_with_the_context_alive_still_propagates(events):
    from rclpy._rclpy_pybind11 import RCLError

    class BrokenNode(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            raise RCLError("publisher failed for another reason")

    with pytest.raises(RCLError, match="another reason"):
        run_node(BrokenNode, [], recording_executor(events))


def test_a_failed_take_after_ctrl_c_is_a_clean_exit(events):
    # rclpy's SIGINT handler shuts the context down while the executor takes a message: the
    # take then fails with pybind11's RuntimeError, not an RCLError (seen with a 200 Hz topic)
    class InterruptedWhileTaking(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            self.create_timer(0.001, self.take)

        def take(self):
            rclpy.shutdown()
            raise RuntimeError("Unable to convert call argument '0' to Python object")

    run_node(InterruptedWhileTaking, [], recording_executor(events))  # no exception
    assert not rclpy.ok()


def test_a_params_file_repeating_a_key_exits_2_before_any_node(events, tmp_path, capfd):
    duplicate = tmp_path / "dup.yaml"
    duplicate.write_text("probe:\n  ros__parameters:\n    rate_hz: 20.0\n    rate_hz: 25.0\n")

    def make_node():
        events.append("node")
        return Node("node_main_probe")

    with pytest.raises(SystemExit) as exit_info:
        run_node(make_node, ["probe", "--ros-args", "--params-file", str(duplicate)],
                 recording_executor(events))
    assert exit_info.value.code == 2
    assert events == []  # neither the executor nor the node was built
    assert "line 4: key 'rate_hz' given twice (first at line 3)" in capfd.readouterr().err


def test_run_node_off_the_main_thread_still_runs_and_cleans_up(events):
    # only the main thread may set a signal handler: elsewhere run_node goes without the gate
    errors = []

    def target():
        try:
            run_node(node_raising(events, KeyboardInterrupt()), [], recording_executor(events))
        except BaseException as error:  # noqa: BLE001 - reported to the test below
            errors.append(error)

    thread = threading.Thread(target=target)
    thread.start()
    thread.join(timeout=30.0)
    assert not thread.is_alive() and errors == []
    assert events == ["executor", "executor.shutdown", "destroy_node (rclpy ok: True)"]


def wait_for_shutdown(timeout_s=5.0):
    """Return whether rclpy's handler shut the context down (it does so on its own thread)."""
    return bool(poll_until(lambda: not rclpy.ok(), timeout_s))


def test_a_held_ctrl_c_fails_the_next_rcl_call_cleanly_in_every_run(events):
    # rclpy's handler must still be on top of the gate in a later run of the same process: it is
    # what shuts the context down, so the constructor's next rcl call fails instead of hanging on
    class NextCallFails(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            signal.raise_signal(signal.SIGINT)
            events.append(f"context shut down: {wait_for_shutdown()}")
            self.create_publisher(String, "probe", 1)  # RCLError: the context is shut down
            events.append("built on")

        def destroy_node(self):
            events.append("destroy_node")
            super().destroy_node()

    for _ in range(2):
        events.clear()
        run_node(NextCallFails, [], recording_executor(events))  # no exception
        assert events == ["executor", "context shut down: True", "executor.shutdown"]


def test_a_second_ctrl_c_while_one_is_held_interrupts_at_once(events):
    class SignalledTwice(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            signal.raise_signal(signal.SIGINT)  # held
            events.append("held")
            signal.raise_signal(signal.SIGINT)  # forced
            events.append("built on")

    run_node(SignalledTwice, [], recording_executor(events))  # the forced stop is a stop
    assert events == ["executor", "held", "executor.shutdown"]  # never "built on"


def test_a_real_ctrl_c_while_spinning_ends_the_spin_between_callbacks(events):
    # CI: a SIGINT raised as KeyboardInterrupt inside the executor landed in rclpy's Task
    # constructor; its __del__ then printed a traceback. The first Ctrl-C now only shuts the
    # context down (rclpy's handler, from its own thread), and the spin ends after the
    # callback, not inside it (a spin that did not end would hang here).
    class InterruptedWhileSpinning(Node):
        def __init__(self):
            super().__init__("node_main_probe")
            self.create_timer(0.001, self._tick)

        def _tick(self):
            if "callback went on" not in events:
                signal.raise_signal(signal.SIGINT)  # once: a second one would force a stop
                events.append("callback went on")

        def destroy_node(self):
            events.append("destroy_node")
            super().destroy_node()

    def watchdog():  # a spin the Ctrl-C did not end: end it, and fail below instead of hanging
        if not done.wait(10.0):
            events.append("watchdog")
            rclpy.try_shutdown()

    done = threading.Event()
    guard = threading.Thread(target=watchdog)
    guard.start()
    try:
        run_node(InterruptedWhileSpinning, [], recording_executor(events))  # a clean stop
    finally:
        done.set()
        guard.join()
    assert events == ["executor", "callback went on", "executor.shutdown", "destroy_node"]
