"""``taem simulate``: fly a control law offline from a flight case to the A&L-interface energy."""

import argparse
import json

import numpy as np

from taem_guidance.commands import UsageError
from taem_guidance.commands.case_args import add_case_arguments, case_from_args
from taem_guidance.predict import ControlLaw, integrate, Trajectory
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG
from taem_sim.dynamics import flight_condition

CONTROLLERS = ("max-ld",)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="fly a control law offline (energy-height integration)",
                                   description=__doc__)
    add_case_arguments(parser)
    parser.add_argument("--controller", choices=CONTROLLERS, default="max-ld", help="control law to fly")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.set_defaults(func=run)


def fly(case: FlightCase, controller: str) -> Trajectory:
    """The trajectory of ``controller`` from ``case``."""
    if controller == "max-ld":
        nodes = np.array([case.final_energy_ft, case.initial_energy_ft])
        state = np.array([[case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0]])
        return integrate(ControlLaw.PROFILE, case.initial_energy_ft, case.final_energy_ft, state, np.zeros((1, 2)),
                         nodes, nodes)
    raise UsageError(f"unknown controller {controller!r}; choose from {', '.join(CONTROLLERS)}")


# A larger change of velocity (relative) or flight-path angle (rad) in one energy step is no flight.
_MAX_STEP_CHANGE_RELATIVE_VELOCITY = 0.5
_MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD = 1.0


def check_flight(case: FlightCase, trajectory: Trajectory) -> None:
    """Refuse a trajectory that reaches the ground, or where the energy-height integration broke down.

    Energy height serves as the independent variable only while drag dissipates energy at a
    usable rate: from a state of almost no dynamic pressure (a start high and slow, the top of a
    zoom climb) one fixed energy step jumps to non-physical states instead of failing.
    """
    altitude_ft = trajectory.altitude_ft[:, 0]
    velocity_fps = trajectory.velocity_fps[:, 0]
    gamma_rad = trajectory.flight_path_angle_rad[:, 0]
    time_s = trajectory.time_s[:, 0]
    step_ok = ((np.abs(np.diff(velocity_fps)) <= _MAX_STEP_CHANGE_RELATIVE_VELOCITY * velocity_fps[:-1])
               & (np.abs(np.diff(gamma_rad)) <= _MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD) & (np.diff(time_s) > 0.0))
    integrated = np.concatenate(([True], step_ok)) & np.isfinite(altitude_ft) & (velocity_fps > 0.0)
    above_ground = altitude_ft >= 0.0
    if integrated.all() and above_ground.all():
        return
    k = int(np.argmin(integrated & above_ground))
    if integrated[k]:
        raise UsageError(
            f"the vehicle reaches the ground (altitude {altitude_ft[k]:.0f} ft at energy height "
            f"{trajectory.energy_height_ft[k]:.1f} ft, after {time_s[k]:.3g} s) before the A&L-interface energy "
            f"height {case.final_energy_ft:.1f} ft")
    _, dynamic_pressure_psf, _, _ = flight_condition(velocity_fps[k - 1], altitude_ft[k - 1])
    raise UsageError(
        f"the energy-height integration breaks down below energy height {trajectory.energy_height_ft[k - 1]:.1f} ft, "
        f"where the dynamic pressure is {dynamic_pressure_psf:.3g} psf: drag too small to glide on energy steps "
        f"(a start high and slow, or a zoom climb)")


def summary(case: FlightCase, controller: str, trajectory: Trajectory) -> dict:
    final = trajectory.final()
    return {
        "controller": controller,
        "range_ft": final["range_ft"],
        "time_s": final["time_s"],
        "initial": {"velocity_fps": case.velocity_fps, "altitude_ft": case.altitude_ft,
                    "flight_path_angle_deg": case.flight_path_angle_deg, "energy_height_ft": case.initial_energy_ft},
        "final": {"velocity_fps": final["velocity_fps"], "altitude_ft": final["altitude_ft"],
                  "flight_path_angle_deg": final["flight_path_angle_rad"] * RAD_TO_DEG,
                  "energy_height_ft": case.final_energy_ft},
    }


def run(args: argparse.Namespace) -> int:
    case = case_from_args(args)
    trajectory = fly(case, args.controller)
    check_flight(case, trajectory)
    result = summary(case, args.controller, trajectory)
    if args.json:
        print(json.dumps(result))
        return 0
    final = result["final"]
    print(f"controller        {result['controller']}")
    print(f"range             {result['range_ft']:12.1f} ft")
    print(f"flight time       {result['time_s']:12.1f} s")
    print(f"final velocity    {final['velocity_fps']:12.1f} ft/s")
    print(f"final altitude    {final['altitude_ft']:12.1f} ft")
    print(f"final gamma       {final['flight_path_angle_deg']:12.2f} deg")
    return 0
