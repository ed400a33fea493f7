"""The launcher's own node: watches a flight for ``taem fly``'s progress and end.

It subscribes to the state, the guidance status, the plans and the flight summary, and publishes
nothing: it never flies the vehicle. The state is kept in the flight model's units
(``taem_sim.ros.conversions``).
"""

from dataclasses import dataclass

from rclpy.node import Node
from taem_msgs.msg import FlightSummary, GuidancePlan, GuidanceStatus, VehicleState

from taem_sim.ros import qos
from taem_sim.ros.conversions import vehicle_state
from taem_sim.truth import TruthState


@dataclass
class FlightProgress:
    """What the monitor has seen so far."""

    state: TruthState | None = None    # the latest, in ft
    status: GuidanceStatus | None = None
    summary: FlightSummary | None = None
    plans: int = 0


class FlightMonitor(Node):
    def __init__(self, context) -> None:
        super().__init__("taem_fly_monitor", context=context)
        self.progress = FlightProgress()
        self.create_subscription(VehicleState, qos.STATE_TOPIC, self._on_state, qos.STATE_QOS)
        self.create_subscription(GuidanceStatus, qos.STATUS_TOPIC, self._on_status, qos.STATUS_QOS)
        self.create_subscription(GuidancePlan, qos.PLAN_TOPIC, self._on_plan, qos.PLAN_QOS)
        self.create_subscription(FlightSummary, qos.SUMMARY_TOPIC, self._on_summary, qos.SUMMARY_QOS)

    def _on_state(self, message: VehicleState) -> None:
        self.progress.state = vehicle_state(message)

    def _on_status(self, message: GuidanceStatus) -> None:
        self.progress.status = message

    def _on_plan(self, message: GuidancePlan) -> None:
        self.progress.plans += 1

    def _on_summary(self, message: FlightSummary) -> None:
        self.progress.summary = message
