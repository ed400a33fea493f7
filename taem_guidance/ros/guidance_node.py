"""guidance_node: receding-horizon maximum-range guidance of the X-34 TAEM glide, as a ROS 2 node.

Subscribes  /taem/state            VehicleState (SI)
Publishes   /taem/alpha_command    AlphaCommand: at once for every state received (the simulator's
                                   lockstep waits for it) and at control_rate_hz on a steady (wall)
                                   clock, so commands keep flowing when sim time stops (not with
                                   plan_latency_s: lockstep simulation, where only states are answered)
            /taem/plan             GuidancePlan, each accepted plan (latched)
            /taem/footprint        geometry_msgs/PolygonStamped, the footprint of each accepted plan
                                   (latched; m, TAEM frame: taem_guidance.guidance.footprint_worker)
            /taem/guidance_status  GuidanceStatus, every STATUS_PERIOD_S of wall time and on events
            /diagnostics           DiagnosticArray (taem_guidance.guidance.diagnostics), 1 Hz and on change

A managed node (``taem_sim.ros.lifecycle``): configure validates the parameters and warms the
numerical code; only an active node answers states and publishes. A thin translator: every decision (which states to trust, when to solve, which plan or fallback
law commands) is made by ``taem_guidance.guidance.GuidanceCore``; this node converts messages and
parameters (SI) to the core's units and back. Parameters: ``taem_guidance.guidance.PARAMETERS``
(also config/guidance_node.yaml); ``use_sim_time`` is true unless set otherwise. With
``plan_latency_s`` (lockstep simulation, as `taem fly` sets it) each solve runs in this node while the
simulator waits, and its plan flies that long in sim time after its state: a flight reproducible to the bit.
"""

import math
import sys
import time

from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from geometry_msgs.msg import PolygonStamped
from taem_msgs.msg import AlphaCommand, GuidancePlan, GuidanceStatus, VehicleState

from taem_guidance.guidance import (
    PARAMETERS, GuidanceCore, GuidanceSettings, SolveWorkerKind, Update, VehicleSample, run_solver,
)
from taem_guidance.guidance.delayed_worker import DelayedSolveWorker
from taem_guidance.guidance.diagnostics import guidance_diagnosis
from taem_guidance.guidance.footprint_worker import FootprintWorker
from taem_guidance.guidance.solve_process import SolveProcess
from taem_sim.constants import DEG_TO_RAD, FT_TO_M
from taem_sim.kernels import CompileReport
from taem_sim.ros.conversions import (
    alpha_command_message, footprint_message, plan_message, stamp_of, time_message, vehicle_state,
)
from taem_sim.ros.diagnostics import DiagnosticsPublisher
from taem_sim.ros.lifecycle import ManagedNode
from taem_sim.ros.parameters import change_validator, declare_parameters, parameter_values
from taem_sim.ros.qos import (
    COMMAND_PUBLISHER_QOS, COMMAND_TOPIC, FOOTPRINT_QOS, FOOTPRINT_TOPIC, PLAN_QOS, PLAN_TOPIC, STATE_QOS,
    STATE_TOPIC, STATUS_PUBLISHER_QOS, STATUS_TOPIC,
)
from taem_sim.ros.runner import run
from taem_sim.stamps import NS_PER_S

STATUS_PERIOD_S = 1.0


class GuidanceNode(ManagedNode):
    """A managed node (``taem_sim.ros.lifecycle``): parameters at once; the core (numba warmed),
    publishers, subscription and timers when configured; the core decides, only when active."""

    def __init__(self) -> None:
        super().__init__("guidance_node")
        declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(change_validator(self, PARAMETERS, GuidanceSettings.from_parameters))
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._core: GuidanceCore | None = None

    # -- lifecycle -----------------------------------------------------------------------------

    def configure(self) -> None:
        settings = GuidanceSettings.from_parameters(parameter_values(self, PARAMETERS))
        # Lockstep simulation with a plan latency: each solve runs here while sim time stands still, and the
        # core's clock is sim time (each state's stamp), as in a campaign's flight.
        self._sim_clock = math.isfinite(settings.plan_latency_s)
        if self._sim_clock:
            worker = DelayedSolveWorker(run_solver, settings.plan_latency_s)
        elif settings.solve_worker is SolveWorkerKind.PROCESS:
            # In a process of its own a solve cannot hold this process's GIL while a command waits.
            worker = SolveProcess(settings.solve_cpu, settings.solve_priority)
        else:
            worker = None
        self._core = GuidanceCore(settings, worker=worker)
        started = time.monotonic()
        self._footprints = FootprintWorker()
        with CompileReport(self.get_logger().info):
            self._core.warm_up()  # before subscribing: no state waits for numba (nor a solve, in its process)
            self._footprints.warm_up()
        self.get_logger().info(f"numerical code ready in {time.monotonic() - started:.2f} s")
        self._command_pub = self.create_lifecycle_publisher(AlphaCommand, COMMAND_TOPIC, COMMAND_PUBLISHER_QOS)
        self._plan_pub = self.create_lifecycle_publisher(GuidancePlan, PLAN_TOPIC, PLAN_QOS)
        self._footprint_pub = self.create_lifecycle_publisher(PolygonStamped, FOOTPRINT_TOPIC, FOOTPRINT_QOS)
        self._status_pub = self.create_lifecycle_publisher(GuidanceStatus, STATUS_TOPIC, STATUS_PUBLISHER_QOS)
        self._state_subscription = self.create_subscription(VehicleState, STATE_TOPIC, self._on_state, STATE_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timers = [self.create_timer(1.0 / self._core.settings.control_rate_hz, self._on_control_timer,
                                          clock=steady),
                        self.create_timer(STATUS_PERIOD_S, self._publish_status, clock=steady)]
        self._diagnostics = DiagnosticsPublisher(self, self._core.status, guidance_diagnosis)
        self.get_logger().info(f"guidance configured: {self._core.settings}")
        if self._sim_clock:
            self.get_logger().info(f"lockstep simulation: every plan flies {settings.plan_latency_s:g} s of sim time "
                                   "after its state, its solve run in this node while the simulator waits")

    def activate(self) -> None:
        self._publish_status()

    def cleanup(self) -> None:
        if self._core is None:
            return
        self._core.shutdown()
        self._footprints.shutdown()
        for publisher in (self._command_pub, self._plan_pub, self._footprint_pub, self._status_pub):
            self.destroy_lifecycle_publisher(publisher)
        self.destroy_subscription(self._state_subscription)
        for timer in self._timers:
            self.destroy_timer(timer)
        self._diagnostics.destroy()
        self._core = None

    # -- parameters ---------------------------------------------------------------------------

    def _apply_parameters(self, changes: list[Parameter]) -> None:
        if self._core is not None:
            settings = GuidanceSettings.from_parameters(parameter_values(self, PARAMETERS))
            self._core.update_settings(settings)
            self._timers[0].timer_period_ns = round(NS_PER_S / settings.control_rate_hz)
        names = ", ".join(f"{p.name}={p.value}" for p in changes)
        self.get_logger().info(f"parameters set: {names}")

    # -- callbacks ----------------------------------------------------------------------------

    def _on_state(self, msg: VehicleState) -> None:
        if not self.active:
            return  # inactive: states are not even looked at; the simulator flies its backup
        state = vehicle_state(msg)
        sample = VehicleSample(stamp_of(msg.header.stamp), state.velocity_fps, state.flight_path_angle_rad,
                               state.altitude_ft, state.range_ft, state.time_s, state.dynamic_pressure_psf,
                               state.alpha_deg, state.mach, state.heading_rad, state.crossrange_ft, state.bank_deg)
        self._publish(self._core.on_state(sample, sample.stamp_s if self._sim_clock else time.monotonic()))

    def _on_control_timer(self) -> None:
        if not self.active:
            return
        if not self._sim_clock:
            # With the sim clock every state is answered at once and sim time stands still until the next: a
            # timer's command (the last state's answer again, its terminal correction stepped once more) would
            # be flown in place of the answer whenever the wall clock let it in first.
            self._publish(self._core.on_timer(time.monotonic()))
        errors = self._footprints.errors
        for footprint in self._footprints.poll():
            self._footprint_pub.publish(footprint_message(footprint.points_ft, time_message(footprint.state_stamp_ns)))
        if self._footprints.errors > errors:   # guidance flies on; the footprint is for the operator
            self.get_logger().warning(f"footprint failed ({self._footprints.errors} so far): "
                                      f"{self._footprints.last_error}")

    # -- publishing ---------------------------------------------------------------------------

    def _publish(self, update: Update) -> None:
        now = self.get_clock().now().to_msg()
        command = update.command
        if command is not None:
            self._command_pub.publish(alpha_command_message(command, now))
        if update.new_plan is not None:
            self._plan_pub.publish(plan_message(update.new_plan, now))
            self._footprints.submit(update.new_plan, self._core.settings.final_energy_ft)
        logger = self.get_logger()
        for event in update.events:
            # Two call sites: an rclpy logging call site keeps the severity of its first call.
            if event.warning:
                logger.warning(event.text)
            else:
                logger.info(event.text)
        if update.events:
            self._publish_status()
            self._diagnostics.update()

    def _publish_status(self) -> None:
        status = self._core.status()
        counters, estimate = status.counters, status.estimate
        msg = GuidanceStatus(
            active_source=int(status.active_source), active_plan_id=status.active_plan_id,
            plan_age=status.plan_age_s, last_solve_time=status.last_solve_time_s,
            plans_accepted=counters.plans_accepted, plans_rejected=counters.plans_rejected,
            solve_failures=counters.solve_failures, solve_timeouts=counters.solve_timeouts,
            solve_exceptions=counters.solve_exceptions, invalid_states=counters.invalid_states,
            stale_states=counters.stale_states, state_stale=status.state_stale, last_event=status.last_event,
            lift_scale=estimate.lift_scale, lift_scale_sigma=estimate.lift_scale_sigma,
            drag_scale=estimate.drag_scale, drag_scale_sigma=estimate.drag_scale_sigma,
            density_scale=estimate.density_scale, density_scale_sigma=estimate.density_scale_sigma,
            sound_speed_scale=estimate.sound_speed_scale, sound_speed_scale_sigma=estimate.sound_speed_scale_sigma,
            tailwind=estimate.tailwind_fps * FT_TO_M, tailwind_sigma=estimate.tailwind_sigma_fps * FT_TO_M,
            tailwind_shear=estimate.tailwind_shear_per_s, estimate_samples=estimate.samples,
            wind_scatter=estimate.wind_scatter_fps * FT_TO_M,
            interface_reserve=status.interface_reserve_fps * FT_TO_M,
            plan_velocity_error=status.plan_velocity_error_fps * FT_TO_M,
            plan_flight_path_angle_error=status.plan_flight_path_angle_error_rad,
            terminal_offset=status.terminal_offset_deg * DEG_TO_RAD,
            terminal_predicted_velocity=status.terminal_predicted_velocity_fps * FT_TO_M,
            target_plan_miss=status.target_plan_miss_ft * FT_TO_M, target_reachable=status.target_reachable)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._status_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    # use_sim_time defaults to true; the caller's --ros-args still override it.
    return run(GuidanceNode, "guidance_node", args=args, default_ros_arguments=("-p", "use_sim_time:=true"),
               on_exit=GuidanceNode.cleanup)


if __name__ == "__main__":
    sys.exit(main())
