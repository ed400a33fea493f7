"""sim_node: the truth vehicle of ``taem_sim.truth`` as a ROS 2 node.

Publishes /clock every integration step, /taem/state (VehicleState, SI, stamped with sim time)
at ``state_rate_hz`` of sim time and, once, /taem/flight_summary (latched) at the end;
subscribes /taem/alpha_command; /diagnostics (``taem_sim.diagnostics.sim_diagnosis``: pacing,
lockstep waits, command timeouts, backup law) at 1 Hz of wall time and on change, stamped in sim time.

A thin translator: every decision (pacing in real time or lockstep, when the flight starts, which
command is held, the max-L/D backup after ``command_timeout_s``, which states are published, the
end and its counters) is made by ``taem_sim.sim_core.SimCore``; this node converts messages
(``taem_sim.ros.conversions``), passes the wall clock in on a steady timer, and publishes.

A managed node (``taem_sim.ros.lifecycle``): configure validates the parameters, builds the core and
compiles the flight model; only an active node steps, publishes and takes commands (deactivated,
sim time stands still). Parameters are declared from ``taem_sim.sim_settings.PARAMETERS`` (name, default, unit, allowed
values); those not read-only may be changed while flying. Invalid values are refused at start-up
(exit status 2 with one line naming the parameter) and at run time (the set_parameters result
carries the reason; the old value is kept).
"""

import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMessage
from taem_msgs.msg import AlphaCommand, FlightSummary, VehicleState

from taem_sim.diagnostics import sim_diagnosis
from taem_sim.kernels import CompileReport
from taem_sim.ros import qos
from taem_sim.ros.conversions import (
    clock_message, command_alpha_deg, command_bank_deg, flight_summary_message, sim_time_message, stamp_of,
    vehicle_state_message,
)
from taem_sim.ros.diagnostics import DiagnosticsPublisher
from taem_sim.ros.lifecycle import ManagedNode
from taem_sim.ros.parameters import change_validator, declare_parameters, parameter_values
from taem_sim.ros.runner import run
from taem_sim.sim_core import CommandOutcome, Event, EventKind, SimCore, StepResult
from taem_sim.sim_settings import PARAMETERS, settings_from

NODE_NAME = "sim_node"
# Wall-clock timer driving the simulation; in lockstep it only checks the answer timeout.
TICK_PERIOD_S = 0.01
# Work done in one callback at most, so that commands and parameter requests are still served.
TICK_WORK_LIMIT_S = 0.05
# Repeated warnings (ignored commands, missed lockstep answers) at most this often.
WARNING_THROTTLE_S = 5.0


class SimNode(ManagedNode):
    """A managed node (``taem_sim.ros.lifecycle``): parameters at once; core, publishers, the command
    subscription and a steady timer when configured; stepping and publishing only when active."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(change_validator(self, PARAMETERS, settings_from))
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._core: SimCore | None = None

    # -- lifecycle -----------------------------------------------------------------------------

    def configure(self) -> None:
        settings = settings_from(parameter_values(self, PARAMETERS))
        with CompileReport(self.get_logger().info):
            SimCore(settings).step(time.monotonic())  # the flight model compiled (numba) before the first state
        self._core = SimCore(settings)
        self._clock_publisher = self.create_lifecycle_publisher(ClockMessage, qos.CLOCK_TOPIC,
                                                                qos.CLOCK_PUBLISHER_QOS)
        self._state_publisher = self.create_lifecycle_publisher(VehicleState, qos.STATE_TOPIC,
                                                                qos.STATE_PUBLISHER_QOS)
        self._summary_publisher = self.create_lifecycle_publisher(FlightSummary, qos.SUMMARY_TOPIC, qos.SUMMARY_QOS)
        self._command_subscription = self.create_subscription(AlphaCommand, qos.COMMAND_TOPIC, self._on_command,
                                                              qos.COMMAND_QOS)
        # Pacing is by the wall clock, whatever use_sim_time says: this node makes sim time.
        self._timer = self.create_timer(TICK_PERIOD_S, self._on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._last_tick_s = time.monotonic()
        self._diagnostics = DiagnosticsPublisher(self, lambda: self._core.health(time.monotonic()), sim_diagnosis,
                                                 stamp=lambda: sim_time_message(self._core.state.time_s))
        self.get_logger().info(self._core.describe())

    def activate(self) -> None:
        self._last_tick_s = time.monotonic()  # sim time does not catch up the inactive time

    def cleanup(self) -> None:
        if self._core is None:
            return
        for publisher in (self._clock_publisher, self._state_publisher, self._summary_publisher):
            self.destroy_lifecycle_publisher(publisher)
        self.destroy_subscription(self._command_subscription)
        self.destroy_timer(self._timer)
        self._diagnostics.destroy()
        self._core = None

    @property
    def exit_requested(self) -> bool:
        """True once the summary has been out for a while and exit_on_finish is set."""
        return self._core is not None and self._core.exit_due(time.monotonic())

    def _apply_parameters(self, changes: list[Parameter]) -> None:
        if self._core is not None:
            self._core.update_settings(settings_from(parameter_values(self, PARAMETERS)))
        self.get_logger().info("parameters set: " + ", ".join(f"{p.name}={p.value!r}" for p in changes))

    # -- in ----------------------------------------------------------------------------------

    def _on_command(self, message: AlphaCommand) -> None:
        if not self.active:
            return
        result = self._core.command(command_alpha_deg(message), stamp_of(message.state_stamp),
                                    command_bank_deg(message))
        self._log(result.events)
        if result.outcome is CommandOutcome.ANSWERED:
            self._run(time.monotonic() + TICK_WORK_LIMIT_S)

    def _on_tick(self) -> None:
        now = time.monotonic()
        elapsed_s, self._last_tick_s = now - self._last_tick_s, now
        core = self._core
        if core.idle or not self.active:
            return
        if not core.started:
            # Matched subscriptions, not the graph: a subscription shows in the graph before the
            # two processes have matched (seconds on a loaded machine).
            if not core.ready_to_start(self._state_publisher.get_subscription_count(), elapsed_s):
                return
            self._publish(core.start(now))
            self._diagnostics.update()
        self._log(core.tick(now, elapsed_s))
        self._run(now + TICK_WORK_LIMIT_S)

    def _run(self, deadline_s: float) -> None:
        """Step while the core says a step is due, until the wall-clock deadline."""
        while self._core.may_step() and time.monotonic() < deadline_s:
            self._publish(self._core.step(time.monotonic()))

    # -- out ---------------------------------------------------------------------------------

    def _publish(self, result: StepResult) -> None:
        self._clock_publisher.publish(clock_message(result.state.time_s))
        if result.publish_state:
            self._state_publisher.publish(vehicle_state_message(result.state))
        if result.flight_end is not None:
            self._summary_publisher.publish(flight_summary_message(result.flight_end))
            self._timer.cancel()
        self._log(result.events)

    def _log(self, events: tuple[Event, ...]) -> None:
        if events:
            self._diagnostics.update()
        logger = self.get_logger()
        for event in events:
            # One call site per throttled kind: rclpy throttles by call site.
            if event.kind is EventKind.INVALID_COMMAND:
                logger.warning(event.text, throttle_duration_sec=WARNING_THROTTLE_S)
            elif event.kind is EventKind.LOCKSTEP_TIMEOUT:
                logger.warning(event.text, throttle_duration_sec=WARNING_THROTTLE_S)
            elif event.kind.warning:
                logger.warning(event.text)
            else:
                logger.info(event.text)


def main(args: list[str] | None = None) -> int:
    return run(SimNode, NODE_NAME, args=args, error_label="invalid parameters",
               finished=lambda node: node.exit_requested)


if __name__ == "__main__":
    sys.exit(main())
