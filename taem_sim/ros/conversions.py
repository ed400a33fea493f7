"""Messages <-> core values, both ways: SI and radians outside (REP 103), ft and deg inside.

The one place where a TAEM message is built from, or read into, the flight model's units and
where a ``builtin_interfaces/Time`` becomes a stamp (integer nanoseconds of sim time,
``taem_sim.stamps``) and back. Used by sim_node, guidance_node, the recorder and ``taem fly``'s
flight monitor. The guidance's own types (command, plan) are read by attribute, so this module
imports nothing of ``taem_guidance`` (the simulator must not load the guidance).
"""

from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point32, PolygonStamped
from rosgraph_msgs.msg import Clock
from taem_msgs.msg import AlphaCommand, FlightSummary, GuidancePlan, VehicleState

from taem_sim.constants import DEG_TO_RAD, FT_TO_M, M_TO_FT, PA_TO_PSF, PSF_TO_PA, RAD_TO_DEG
from taem_sim.sim_core import FlightEnd
from taem_sim.stamps import joined, split, stamp_ns
from taem_sim.truth import EndReason, TruthState

if TYPE_CHECKING:  # for the annotations only
    from taem_guidance.guidance import Command, Plan

FRAME_ID = "taem"

_END_REASONS = {
    EndReason.INTERFACE_ENERGY: FlightSummary.END_INTERFACE_ENERGY,
    EndReason.GROUND_CONTACT: FlightSummary.END_GROUND_CONTACT,
    EndReason.TIME_LIMIT: FlightSummary.END_ABORTED,
}


# -- stamps -------------------------------------------------------------------------------------

def time_message(stamp: int) -> Time:
    """builtin_interfaces/Time of a stamp in nanoseconds."""
    sec, nanosec = split(stamp)
    return Time(sec=sec, nanosec=nanosec)


def stamp_of(time: Time) -> int:
    """The stamp in nanoseconds of a builtin_interfaces/Time."""
    return joined(time.sec, time.nanosec)


def sim_time_message(time_s: float) -> Time:
    """builtin_interfaces/Time of a sim time in seconds (rounded to the nanosecond)."""
    return time_message(stamp_ns(time_s))


def clock_message(time_s: float) -> Clock:
    return Clock(clock=sim_time_message(time_s))


# -- vehicle state ------------------------------------------------------------------------------

def vehicle_state_message(state: TruthState) -> VehicleState:
    """The state in SI units and radians, stamped with its sim time."""
    message = VehicleState()
    message.header.stamp = sim_time_message(state.time_s)
    message.header.frame_id = FRAME_ID
    message.velocity = state.velocity_fps * FT_TO_M
    message.flight_path_angle = state.flight_path_angle_rad
    message.altitude = state.altitude_ft * FT_TO_M
    message.downrange = state.range_ft * FT_TO_M
    message.energy_height = state.energy_height_ft * FT_TO_M
    message.mach = state.mach
    message.dynamic_pressure = state.dynamic_pressure_psf * PSF_TO_PA
    message.alpha = state.alpha_deg * DEG_TO_RAD
    message.time_since_start = state.time_s
    message.heading = state.heading_rad
    message.crossrange = state.crossrange_ft * FT_TO_M
    message.bank = state.bank_deg * DEG_TO_RAD
    return message


def vehicle_state(message: VehicleState) -> TruthState:
    """A VehicleState in the flight model's units: what the state stream says, nothing more (the
    receiver, e.g. the guidance, knows the vehicle only through it)."""
    return TruthState(time_s=message.time_since_start, velocity_fps=message.velocity * M_TO_FT,
                      flight_path_angle_rad=message.flight_path_angle, altitude_ft=message.altitude * M_TO_FT,
                      range_ft=message.downrange * M_TO_FT, alpha_deg=message.alpha * RAD_TO_DEG,
                      energy_height_ft=message.energy_height * M_TO_FT, mach=message.mach,
                      dynamic_pressure_psf=message.dynamic_pressure * PA_TO_PSF, heading_rad=message.heading,
                      crossrange_ft=message.crossrange * M_TO_FT, bank_deg=message.bank * RAD_TO_DEG)


# -- command ------------------------------------------------------------------------------------

def alpha_command_message(command: "Command", stamp: Time) -> AlphaCommand:
    """A guidance command (deg) as an AlphaCommand (rad) published at ``stamp``."""
    message = AlphaCommand(alpha=command.alpha_deg * DEG_TO_RAD, bank=command.bank_deg * DEG_TO_RAD,
                           source=int(command.source),
                           plan_id=command.plan_id, state_stamp=time_message(command.state_stamp_ns))
    message.header.stamp = stamp
    return message


def command_alpha_deg(message: AlphaCommand) -> float:
    """The commanded angle of attack in degrees."""
    return message.alpha * RAD_TO_DEG


def command_bank_deg(message: AlphaCommand) -> float:
    """The commanded bank angle in degrees."""
    return message.bank * RAD_TO_DEG


# -- plan ---------------------------------------------------------------------------------------

def plan_message(plan: "Plan", stamp: Time) -> GuidancePlan:
    """An accepted plan in SI; the predicted end state is that of flying it from its anchor (where it was accepted)."""
    result, prediction = plan.result, plan.prediction
    message = GuidancePlan(
        plan_id=plan.plan_id, status=int(result.status), message=result.message,
        state_stamp=time_message(plan.state.stamp_ns), anchor_stamp=time_message(plan.anchor.stamp_ns),
        energy_nodes=(result.node_energies_ft * FT_TO_M).tolist(),
        alpha_deviation_nodes=(result.deviations_deg * DEG_TO_RAD).tolist(),
        bank_nodes=[] if result.banks_deg is None else (result.banks_deg * DEG_TO_RAD).tolist(),
        predicted_energy_height=(prediction.energy_ft * FT_TO_M).tolist(),
        predicted_velocity=(prediction.velocity_fps * FT_TO_M).tolist(),
        predicted_flight_path_angle=prediction.flight_path_angle_rad.tolist(),
        predicted_range=prediction.range_ft * FT_TO_M,
        predicted_final_velocity=prediction.final_velocity_fps * FT_TO_M,
        predicted_final_altitude=prediction.final_altitude_ft * FT_TO_M,
        predicted_final_flight_path_angle=prediction.final_flight_path_angle_rad,
        predicted_flight_time=prediction.flight_time_s,
        solve_time=result.solve_time_s, iterations=result.iterations)
    message.header.stamp = stamp
    return message


# -- footprint ----------------------------------------------------------------------------------

def footprint_message(points_ft, stamp: Time) -> PolygonStamped:
    """A footprint's edge ring ((x, y) ft in the TAEM frame) as a PolygonStamped in metres on the runway plane
    (z = 0), frame_id "taem", stamped with the sim time of the state it was computed from."""
    message = PolygonStamped()
    message.header.stamp = stamp
    message.header.frame_id = FRAME_ID
    message.polygon.points = [Point32(x=x * FT_TO_M, y=y * FT_TO_M, z=0.0) for x, y in points_ft]
    return message


# -- flight summary -----------------------------------------------------------------------------

def flight_summary_message(end: FlightEnd) -> FlightSummary:
    """The flight's end in SI, stamped with the final sim time."""
    final, case = end.final, end.case
    summary = FlightSummary()
    summary.header.stamp = sim_time_message(final.time_s)
    summary.header.frame_id = FRAME_ID
    summary.end_reason = _END_REASONS[end.reason]
    summary.range = final.range_ft * FT_TO_M
    summary.flight_time = final.time_s
    summary.final_velocity = final.velocity_fps * FT_TO_M
    summary.final_altitude = final.altitude_ft * FT_TO_M
    summary.final_flight_path_angle = final.flight_path_angle_rad
    summary.final_energy_height = final.energy_height_ft * FT_TO_M
    summary.final_crossrange = final.crossrange_ft * FT_TO_M
    summary.final_heading = final.heading_rad
    summary.target_velocity = case.final_velocity_fps * FT_TO_M
    summary.target_altitude = case.final_altitude_ft * FT_TO_M
    summary.target_energy_height = case.final_energy_ft * FT_TO_M
    summary.steps = end.steps
    summary.command_timeouts = end.command_timeouts
    summary.atmosphere = end.atmosphere
    return summary
