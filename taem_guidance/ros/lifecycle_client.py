"""Driving managed (lifecycle) nodes from another node, as ``ros2 lifecycle`` and a launcher do.

``LifecycleClient`` calls a node's ``lifecycle_msgs`` services (``get_state``, ``change_state``,
``get_available_transitions``) and, because ``ChangeState`` answers only success or failure, also
listens to ``/rosout`` for the errors the node logs during a transition: that is the reason a
``configure`` failed (an invalid parameter, a file that cannot be created). The node's reports of
numba compiles (``taem_sim.kernels``) go to ``on_progress`` as they come, so that a caller waiting
for a long configure can show what it waits for.
"""

import time
from collections.abc import Callable
from dataclasses import dataclass

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from taem_sim.kernels import REPORT_PREFIX

ROSOUT_TOPIC = "/rosout"
# Errors logged up to this long after a failed transition's answer still count as its reason
# (/rosout and the service answer travel separately).
REASON_GRACE_S = 0.5


@dataclass(frozen=True)
class TransitionResult:
    """What one ``change_state`` did."""

    node: str
    transition: str
    success: bool
    state: str            # the node's state afterwards
    reason: str           # the errors the node logged meanwhile, "" if none
    elapsed_s: float      # wall time of the transition


def managed_node_names(node: Node) -> list[str]:
    """Fully qualified names of the nodes in the graph that offer ``<node>/change_state``."""
    names = []
    for service, types in node.get_service_names_and_types():
        if service.endswith("/change_state") and "lifecycle_msgs/srv/ChangeState" in types:
            names.append(service[: -len("/change_state")])
    return sorted(names)


def _qualified(name: str) -> str:
    return name if name.startswith("/") else f"/{name}"


class LifecycleClient:
    """The lifecycle services of one managed node; ``spin(predicate, timeout_s)`` spins the caller's
    executor until the predicate holds (returns whether it did)."""

    def __init__(self, node: Node, target: str, spin: Callable[[Callable[[], bool], float], bool],
                 on_progress: Callable[[str], None] | None = None) -> None:
        self.name = _qualified(target)
        self._spin = spin
        self._on_progress = on_progress
        self._get_state = node.create_client(GetState, f"{self.name}/get_state")
        self._change_state = node.create_client(ChangeState, f"{self.name}/change_state")
        self._transitions = node.create_client(GetAvailableTransitions, f"{self.name}/get_available_transitions")
        self._logger_name = self.name.lstrip("/").replace("/", ".")
        self._errors: list[tuple[float, str]] = []
        node.create_subscription(Log, ROSOUT_TOPIC, self._on_log,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def _on_log(self, log: Log) -> None:
        if log.name != self._logger_name:
            return
        if log.level >= Log.ERROR:
            self._errors.append((time.monotonic(), log.msg))
        elif self._on_progress is not None and log.msg.startswith(REPORT_PREFIX):
            self._on_progress(log.msg)

    def services_ready(self) -> bool:
        return all(client.service_is_ready() for client in (self._get_state, self._change_state, self._transitions))

    def wait_for_services(self, timeout_s: float) -> bool:
        return self._spin(self.services_ready, timeout_s)

    def _call(self, client, request, timeout_s: float):
        future = client.call_async(request)
        if not self._spin(future.done, timeout_s):
            client.remove_pending_request(future)
            raise TimeoutError(f"{self.name} did not answer {client.srv_name} within {timeout_s:g} s")
        return future.result()

    def state(self, timeout_s: float = 10.0) -> tuple[str, int]:
        """(label, id) of the node's current state."""
        state = self._call(self._get_state, GetState.Request(), timeout_s).current_state
        return state.label, state.id

    def available_transitions(self, timeout_s: float = 10.0) -> list[str]:
        """Labels of the transitions possible from the current state (``shutdown`` once)."""
        answer = self._call(self._transitions, GetAvailableTransitions.Request(), timeout_s)
        return list(dict.fromkeys(t.transition.label for t in answer.available_transitions))

    def change_state(self, transition: str, timeout_s: float = 300.0) -> TransitionResult:
        """Trigger ``transition`` (a label: configure, activate, deactivate, cleanup, shutdown)."""
        started = time.monotonic()
        answer = self._call(self._change_state, ChangeState.Request(transition=Transition(label=transition)),
                            timeout_s)
        if not answer.success:  # the reason may still be on its way
            self._spin(lambda: any(t >= started for t, _ in self._errors), REASON_GRACE_S)
        elapsed_s = time.monotonic() - started
        reason = "; ".join(text for t, text in self._errors if t >= started)
        return TransitionResult(self.name, transition, answer.success, self.state()[0], reason, elapsed_s)
