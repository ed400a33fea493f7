"""``taem lifecycle``: look at and drive managed (lifecycle) nodes, as ``ros2 lifecycle`` does.

``nodes`` lists the managed nodes of the graph, ``get NODE`` prints a node's state, ``list NODE``
the transitions possible from it, ``set NODE TRANSITION`` triggers one (configure, activate,
deactivate, cleanup, shutdown) and says whether it succeeded and, if not, why (the errors the
node logged meanwhile). Uses the ROS_DOMAIN_ID of the environment; ros2cli is not on PyPI.
"""

import argparse
import sys

from taem_guidance.cli import UsageError
from taem_guidance.cli.ros_session import RosSession

TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("lifecycle", help="state and transitions of managed (lifecycle) nodes",
                                   description=__doc__)
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    nodes = actions.add_parser("nodes", help="the managed nodes in the graph")
    nodes.add_argument("--wait", type=float, default=3.5, help="s to let discovery run first (default 3.5)")
    nodes.set_defaults(func=run_nodes)
    for name, help_text, func in (("get", "the state of a managed node", run_get),
                                  ("list", "the transitions available from a node's state", run_list)):
        action = actions.add_parser(name, help=help_text)
        action.add_argument("node", help="node name, e.g. guidance_node or /guidance_node")
        action.add_argument("--timeout", type=float, default=10.0, help="s to wait for its services (default 10)")
        action.set_defaults(func=func)
    change = actions.add_parser("set", help="trigger a transition of a managed node")
    change.add_argument("node", help="node name, e.g. guidance_node or /guidance_node")
    change.add_argument("transition", choices=TRANSITIONS)
    change.add_argument("--timeout", type=float, default=10.0, help="s to wait for its services (default 10)")
    change.set_defaults(func=run_set)


class _Session(RosSession):
    """A RosSession with lifecycle clients."""

    def __init__(self) -> None:
        super().__init__("taem_lifecycle")

    def client(self, name: str, timeout_s: float):
        from taem_guidance.ros.lifecycle_client import LifecycleClient

        if not timeout_s > 0:
            raise UsageError(f"--timeout must be positive, got {timeout_s:g}")
        client = LifecycleClient(self.node, name, self.spin)
        if not client.wait_for_services(timeout_s):
            raise UsageError(f"no managed node {client.name}: its lifecycle services did not appear within "
                             f"{timeout_s:g} s (ROS_DOMAIN_ID as in this shell?)")
        return client


def run_nodes(args: argparse.Namespace) -> int:
    from taem_guidance.ros.lifecycle_client import managed_node_names

    if not args.wait >= 0:
        raise UsageError(f"--wait must be zero or positive, got {args.wait:g}")
    with _Session() as session:
        session.spin(lambda: False, args.wait)
        for name in managed_node_names(session.node):
            print(name)
    return 0


def _query(args: argparse.Namespace, answer) -> int:
    """Print ``answer(client)`` for the node of ``args``."""
    with _Session() as session:
        text = answer(session.client(args.node, args.timeout))
    print(text)
    return 0


def run_get(args: argparse.Namespace) -> int:
    return _query(args, lambda client: "{} [{}]".format(*client.state()))


def run_list(args: argparse.Namespace) -> int:
    return _query(args, lambda client: f"{client.name} is {client.state()[0]}; available transitions: "
                                       f"{', '.join(client.available_transitions()) or 'none'}")


def run_set(args: argparse.Namespace) -> int:
    with _Session() as session:
        client = session.client(args.node, args.timeout)
        label, _ = client.state()
        available = client.available_transitions()
        if args.transition not in available:
            raise UsageError(f"{client.name} is {label}: {args.transition} is not possible from it; "
                             f"available: {', '.join(available) or 'none'}")
        result = client.change_state(args.transition)
    if result.success:
        print(f"Transitioning successful: {client.name} {label} -> {result.state} ({result.elapsed_s:.2f} s)")
        return 0
    print(f"Transitioning failed: {client.name} {args.transition} from {label}, now {result.state}"
          + (f": {result.reason}" if result.reason else ""), file=sys.stderr)
    return 1
