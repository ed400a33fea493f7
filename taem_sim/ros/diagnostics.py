"""Publishing a node's ``Diagnosis`` (``taem_sim.diagnostics``) on ``/diagnostics``.

``DiagnosticsPublisher`` evaluates the node's diagnosis every ``DIAGNOSTICS_PERIOD_S`` of wall time
(a steady clock: health keeps flowing when sim time stops) and whenever the node calls
``update()`` after something happened; it publishes on the timer always and on ``update()`` only
when the level or the message changed. The publisher is a plain one, not a lifecycle publisher:
an inactive managed node still says how it is.
"""

from collections.abc import Callable
from typing import Generic, TypeVar

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from taem_sim.diagnostics import Diagnosis
from taem_sim.ros.qos import DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC

DIAGNOSTICS_PERIOD_S = 1.0

Snapshot = TypeVar("Snapshot")


def status_message(diagnosis: Diagnosis) -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([int(diagnosis.level)]), name=diagnosis.name, message=diagnosis.message,
                            hardware_id=diagnosis.hardware_id,
                            values=[KeyValue(key=key, value=value) for key, value in diagnosis.values])


class DiagnosticsPublisher(Generic[Snapshot]):
    """``diagnose(snapshot(), previous published snapshot)`` on /diagnostics at 1 Hz and on change,
    stamped ``stamp()`` (default: the node's clock; the simulator, which makes sim time, passes its own)."""

    def __init__(self, node: Node, snapshot: Callable[[], Snapshot],
                 diagnose: Callable[[Snapshot, Snapshot | None], Diagnosis],
                 stamp: Callable[[], Time] | None = None) -> None:
        self._stamp = stamp or (lambda: node.get_clock().now().to_msg())
        self._snapshot = snapshot
        self._diagnose = diagnose
        self._previous: Snapshot | None = None
        self._signature = None
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self._timer = node.create_timer(DIAGNOSTICS_PERIOD_S, self.publish,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def destroy(self) -> None:
        """Stop publishing (a managed node's cleanup)."""
        self._node.destroy_timer(self._timer)
        self._node.destroy_publisher(self._publisher)

    def publish(self) -> Diagnosis:
        """Evaluate and publish now."""
        snapshot = self._snapshot()
        diagnosis = self._diagnose(snapshot, self._previous)
        self._previous, self._signature = snapshot, diagnosis.signature
        message = DiagnosticArray(status=[status_message(diagnosis)])
        message.header.stamp = self._stamp()
        self._publisher.publish(message)
        return diagnosis

    def update(self) -> None:
        """Publish if the level or the message has changed since the last publication."""
        if self._diagnose(self._snapshot(), self._previous).signature != self._signature:
            self.publish()
