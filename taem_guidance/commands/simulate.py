"""``taem simulate``: fly a control law offline from a flight case to the A&L-interface energy."""

import argparse
import json

import numpy as np

from taem_guidance.commands import UsageError
from taem_guidance.commands.case_args import add_case_arguments, case_from_args
from taem_guidance.predict import ControlLaw, integrate, Trajectory
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG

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
    result = summary(case, args.controller, fly(case, args.controller))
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
