"""The one ``main()`` lifecycle every node of this project uses (Jazzy shutdown idiom)."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from types import FrameType
from typing import NoReturn

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import (
    SignalHandlerOptions,
    get_current_signal_handlers_options,
    uninstall_signal_handlers,
)

from a1_robot.param_schema import ParameterConfigError, check_params_files


def run_node(
    make_node: Callable[[], Node],
    args: list[str] | None = None,
    make_executor: Callable[[], Executor] = SingleThreadedExecutor,
) -> None:
    """Init rclpy, build the node, spin it until Ctrl-C or external shutdown, clean up.

    Clean-up, whatever ended the spin: the executor is shut down, then the node destroyed, then
    rclpy shut down. A Ctrl-C ends the run without raising inside rclpy's own bookkeeping (the
    build, the spin or the clean-up in progress ends first: :class:`_InterruptGate`); a second
    Ctrl-C forces it.

    Args:
        make_node: builds the node (after ``rclpy.init``); its ``destroy_node`` must stop any
            thread it owns.
        args: command-line arguments (ROS ``--ros-args`` included); ``None`` uses ``sys.argv``.
        make_executor: executor factory; nodes with their own real-time thread still spin
            their ROS callbacks on this executor.

    Raises:
        SystemExit: status 2 after logging the message when the node's parameters are wrong
            (:class:`ParameterConfigError`), so a bad launch fails loudly but without a traceback;
            so does a ``--params-file`` that repeats a key (rcl would keep the last silently).
    """
    try:
        check_params_files(sys.argv if args is None else args)
    except ParameterConfigError as error:
        _exit_bad_parameters(error)
    gate = _InterruptGate()
    if threading.current_thread() is not threading.main_thread():
        # Python delivers signals to the main thread only, and only it may set a handler
        _init_build_spin(make_node, args, make_executor, gate)
        return
    # rclpy's own SIGINT handler (which shuts the context down) chains to the handler it finds
    # when it is installed, and setting a Python handler replaces it at the OS level: so the gate
    # goes in under it (rclpy's is taken out first if an earlier init left it in: init would not
    # install it again), and comes out after it.
    if get_current_signal_handlers_options() != SignalHandlerOptions.NO:
        uninstall_signal_handlers()
    previous_handler = signal.signal(signal.SIGINT, gate)
    try:
        _init_build_spin(make_node, args, make_executor, gate)
    finally:
        uninstall_signal_handlers()  # rclpy's, back to the gate (try_shutdown leaves it in)
        signal.signal(signal.SIGINT, previous_handler)


class _InterruptGate:
    """SIGINT handler that never raises on the first Ctrl-C, so it never lands inside rclpy.

    rclpy's own handler, above this one, shuts the context down (from its own thread: the
    shutdown may follow the signal by a moment). Raised inside rclpy, a KeyboardInterrupt
    leaves its objects half-built: inside ``Node.create_publisher`` (after the publisher is
    listed, before its event handlers are) the node's ``destroy_node`` then fails with
    ``ValueError: list.remove(x)`` (seen in CI: sim_node Ctrl-C'd while it started); inside
    the executor's spin it landed in a ``Task``'s constructor, whose ``__del__`` printed a
    traceback at sim_node's exit (CI). So the first Ctrl-C is only remembered: while the node is
    built, the constructor's next rcl call fails cleanly on the shut-down context and
    :meth:`start_spinning` raises it before the spin; while spinning, the shut-down context wakes
    the executor and ends its spin (``ExternalShutdownException``) between callbacks. A second
    Ctrl-C raises at once: a build, spin or clean-up that hangs can still be interrupted. (A
    Ctrl-C inside the executor's constructor, a window of microseconds, is not covered.)
    """

    def __init__(self) -> None:
        self.pending = False

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        first = not self.pending
        self.pending = True
        if first:
            return
        raise KeyboardInterrupt

    def start_spinning(self) -> None:
        """Raise now if a Ctrl-C came while the node was built (before the spin, not in it)."""
        if self.pending:
            raise KeyboardInterrupt


def _init_build_spin(
    make_node: Callable[[], Node],
    args: list[str] | None,
    make_executor: Callable[[], Executor],
    gate: _InterruptGate,
) -> None:
    rclpy.init(args=args)
    node = None
    executor = None
    try:
        # The executor before the node: a Ctrl-C once the node has logged that it started
        # must not land inside the executor's constructor (rclpy's Executor.__del__ then prints
        # a traceback for the half-built object; seen under load in test_colcon_build).
        executor = make_executor()
        node = make_node()
        executor.add_node(node)
        gate.start_spinning()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RCLError, RuntimeError):
        # Ctrl-C while the node was being built, or while the executor was taking a message:
        # rclpy's signal handler shut the context down under the rcl call (a publisher, a
        # timer; a take fails with pybind11's RuntimeError "Unable to convert call argument").
        # That is a shutdown, not a crash; the same errors with the context alive propagate.
        if rclpy.ok():
            raise
    except ParameterConfigError as error:
        _exit_bad_parameters(error)
    finally:
        # Executor first: it stops running callbacks (and a multi-threaded one its threads)
        # before the node they use is destroyed.
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def _exit_bad_parameters(error: ParameterConfigError) -> NoReturn:
    rclpy.logging.get_logger("parameters").fatal(str(error))
    raise SystemExit(2) from None
