"""The ``main()`` of every node of the stack: start rclpy, build the node, spin, shut down cleanly.

Ctrl-C and SIGTERM end the spin (or the node's construction) as exceptions in this thread
(``taem_sim.ros.signals``): the node's ``on_exit``, the executor's and the node's destruction and
rclpy's shutdown run in order, while the context is still valid, and the process exits 0. A node
that cannot start because of what it was given (bad parameters, a file it may not write) says so
in one line on stderr and the process exits with status 2, never with a traceback. A managed node
(``taem_sim.ros.lifecycle.ManagedNode``) with ``autostart`` is configured and activated here, a
failed configure counting as such a start-up error; without it, it waits unconfigured for a
lifecycle manager.
"""

import sys
from collections.abc import Callable, Sequence
from typing import TypeVar

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.node import Node

from taem_sim.ros.lifecycle import ManagedNode
from taem_sim.ros.signals import STOPPED, init_rclpy, stop_signals_raise

# A node that ends by itself is looked at this often (wall time, s); a stop signal is handled
# within this long too (it is raised once the wait returns to Python).
SPIN_TIMEOUT_S = 0.1
USAGE_EXIT_STATUS = 2

NodeType = TypeVar("NodeType", bound=Node)


def run(node_factory: Callable[[], NodeType], name: str, *, args: Sequence[str] | None = None,
        default_ros_arguments: Sequence[str] = (),
        startup_errors: tuple[type[Exception], ...] = (ValueError, ParameterException),
        error_label: str = "error", finished: Callable[[NodeType], bool] = lambda node: False,
        on_exit: Callable[[NodeType], None] = lambda node: None) -> int:
    """Run the node made by ``node_factory`` until Ctrl-C, SIGTERM or ``finished(node)``; the exit status.

    ``args`` is the command line (default ``sys.argv``); ``default_ros_arguments`` (e.g.
    ``("-p", "use_sim_time:=true")``) go before it, so the caller's own ``--ros-args`` override
    them. A ``startup_errors`` exception from the factory is printed as
    ``<name>: <error_label>: <message>`` and gives status 2. ``on_exit(node)`` runs before the node
    is destroyed, however the spin ended.
    """
    argv = list(sys.argv if args is None else args)
    if default_ros_arguments:
        argv = [argv[0], "--ros-args", *default_ros_arguments, *argv[1:]]
    with stop_signals_raise():
        init_rclpy(args=argv)
        try:
            node = node_factory()
            if isinstance(node, ManagedNode) and node.autostart and not _autostart(node, name, error_label):
                return USAGE_EXIT_STATUS
        except startup_errors as error:
            print(f"{name}: {error_label}: {error}", file=sys.stderr)
            rclpy.try_shutdown()
            return USAGE_EXIT_STATUS
        except STOPPED:
            rclpy.try_shutdown()
            return 0
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            while rclpy.ok() and not finished(node):
                executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
        except STOPPED:
            pass
        finally:
            on_exit(node)
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
    return 0


def _autostart(node: ManagedNode, name: str, error_label: str) -> bool:
    """Configure and activate ``node`` as it starts; a failed configure is said as one line (False)."""
    node.log_configure_errors = False  # said here, as one line
    if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
        print(f"{name}: {error_label}: {node.configure_error or 'configure failed'}", file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return False
    node.log_configure_errors = True
    node.trigger_activate()
    return True
