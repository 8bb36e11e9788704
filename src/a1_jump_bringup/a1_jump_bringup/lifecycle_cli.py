"""``a1-jump lifecycle NODE [TRANSITION]``: a managed node's state, and its transitions.

``ros2 lifecycle get/set`` where ros2cli is missing (the venv): ``a1-jump lifecycle pd_node``
prints the node's state, ``a1-jump lifecycle pd_node activate`` requests a transition
(``configure``, ``activate``, ``deactivate``, ``cleanup``, ``shutdown``) through the node's
``~/change_state`` service and prints the state it reached. Exit 0 when the transition
succeeded, 1 when the node refused it, 2 when the node does not answer or for bad arguments.
"""

from __future__ import annotations

import argparse
import sys

from a1_jump_bringup.lifecycle_client import TRANSITIONS, LifecycleClient, LifecycleError

SERVICE_TIMEOUT_S = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add this subcommand's arguments."""
    parser.add_argument("node", help="the managed node's name (pd_node)")
    parser.add_argument("transition", nargs="?", choices=sorted(TRANSITIONS),
                        help="the transition to request; none: print the current state")
    parser.add_argument("--timeout", type=float, default=SERVICE_TIMEOUT_S,
                        help="seconds to wait for the node's services (default: %(default)s)")


def run(args: argparse.Namespace) -> int:
    """Print the node's state, or request the transition; returns the exit status."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        client = LifecycleClient(context, args.node)
        try:
            if args.transition is None:
                print(f"{args.node}: {client.state(args.timeout)}")
                return 0
            ok = client.change(args.transition, args.timeout)
            print(f"{args.node}: {args.transition} {'succeeded' if ok else 'refused'}; now "
                  f"{client.state(args.timeout)}")
            return 0 if ok else 1
        finally:
            client.close()
    except LifecycleError as error:
        print(f"a1-jump lifecycle: {error}", file=sys.stderr)
        return 2
    finally:
        rclpy.try_shutdown(context=context)
