"""The one ``main()`` lifecycle every node of this project uses (Jazzy shutdown idiom)."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import NoReturn

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from a1_robot.param_schema import ParameterConfigError, check_params_files


def run_node(
    make_node: Callable[[], Node],
    args: list[str] | None = None,
    make_executor: Callable[[], Executor] = SingleThreadedExecutor,
) -> None:
    """Init rclpy, build the node, spin it until Ctrl-C or external shutdown, clean up.

    Clean-up, whatever ended the spin: the executor is shut down, then the node destroyed, then
    rclpy shut down.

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
