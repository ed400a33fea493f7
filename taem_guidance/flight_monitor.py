"""The launcher's own node: watches a flight, releases the paused simulator, reports progress.

It subscribes to the state, the guidance status, the plans and the flight summary (nothing it
publishes flies the vehicle) and sets the simulator's ``paused`` parameter to false once the
guidance and the recorder are listening, so the recording holds the flight from its first state.
"""

from dataclasses import dataclass

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from taem_msgs.msg import FlightSummary, GuidancePlan, GuidanceStatus, VehicleState

from taem_sim import qos

SIM_NODE_NAME = "sim_node"


@dataclass
class FlightProgress:
    """What the monitor has seen so far."""

    state: VehicleState | None = None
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
        self._sim_parameters = AsyncParameterClient(self, SIM_NODE_NAME)
        self._release = None

    def _on_state(self, message: VehicleState) -> None:
        self.progress.state = message

    def _on_status(self, message: GuidanceStatus) -> None:
        self.progress.status = message

    def _on_plan(self, message: GuidancePlan) -> None:
        self.progress.plans += 1

    def _on_summary(self, message: FlightSummary) -> None:
        self.progress.summary = message

    def stack_ready(self, subscribers: dict[str, int]) -> bool:
        """True once the guidance reports, the simulator serves its parameters and every topic of
        ``subscribers`` has at least that many subscriptions matched on this machine."""
        return (self.progress.status is not None
                and self._sim_parameters.services_are_ready()
                and all(self.count_subscribers(topic) >= count for topic, count in subscribers.items()))

    def release_simulator(self) -> bool:
        """Ask the simulator to unpause (once); True when it has accepted."""
        if self._release is None:
            self._release = self._sim_parameters.set_parameters([Parameter("paused", value=False)])
        if not self._release.done():
            return False
        results = self._release.result().results
        if not all(result.successful for result in results):
            raise RuntimeError(f"the simulator refused to start: {[r.reason for r in results]}")
        return True
