"""``taem simulate``: fly a control law offline from a flight case to the A&L-interface energy.

cvqeg and cdpqeg start at their own quasi-equilibrium flight-path angle at (V0, h0), as RangeSim.m
does, unless --gamma0-deg is given; the other controllers start at -7.56 deg (Table 3.1) unless
it is given. optimal first solves for the maximum-range profile over --nodes nodes from max L/D
(``taem_guidance.prediction.optimize``), then flies it; it refuses to fly a solve that did not converge.
trained flies the feedback law of --law (a file of ``taem law train``). --atmosphere-file flies
the glide in a profile file's air (docs/atmospheres.md) instead of the thesis atmosphere.
"""

import argparse
import json
import math
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_guidance.cli.case_args import add_case_arguments, case_from_args
from taem_guidance.laws.offline import CONTROLLERS, QEG_LAWS, fly
from taem_guidance.laws.qeg import DEFAULT_LAMBDA_CL_PER_S, QegMode, qeg_initial_case
from taem_guidance.laws.trained_law import TrainedLaw, load_law
from taem_guidance.prediction import model_air
from taem_guidance.prediction.optimize import OptimizerOptions
from taem_guidance.prediction.predict import NOMINAL_MODEL, PredictionModel, Trajectory
from taem_sim.air_profile import read_profile
from taem_sim.air_table import THESIS_SOURCE
from taem_sim.case import FlightCase
from taem_sim.constants import NOMINAL_FLIGHT_PATH_ANGLE_DEG, RAD_TO_DEG



def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("simulate", help="fly a control law offline (energy-height integration)",
                                   description=__doc__)
    add_case_arguments(parser)
    # No default: each controller picks its own initial flight-path angle (see the module docstring).
    parser.set_defaults(gamma0_deg=None)
    parser.add_argument("--controller", choices=CONTROLLERS, default="max-ld", help="control law to fly")
    qeg = parser.add_argument_group("quasi-equilibrium glide (cvqeg, cdpqeg; thesis Sec. 4.4)")
    qeg.add_argument("--lambda-cl", type=float, default=None, metavar="PER_S",
                     help=f"closed-loop eigenvalue the flight-path-angle gain is placed for, 1/s, negative "
                          f"(default {DEFAULT_LAMBDA_CL_PER_S:g})")
    qeg.add_argument("--open-loop", action="store_true",
                     help="fly the QEG reference angle of attack alone (K_gamma = 0, thesis Figs. 4.9-4.16)")
    optimal = parser.add_argument_group("optimal (thesis Sec. 3)")
    optimal.add_argument("--nodes", type=int, default=None,
                         help=f"control nodes of the optimized profile (default {OptimizerOptions().node_count})")
    trained = parser.add_argument_group("trained (taem law train)")
    trained.add_argument("--law", type=Path, default=None, metavar="LAW", help="JSON file of the trained law")
    parser.add_argument("--atmosphere-file", type=Path, metavar="FILE",
                        help="fly in this profile file's air (CSV altitude_m,density_kg_m3,temperature_k"
                             "[,tailwind_m_s]); default: the thesis atmosphere")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.set_defaults(func=run)


def check_flight(trajectory: Trajectory) -> None:
    """Refuse a trajectory that reaches the ground, or where the energy-height integration broke down
    (``Trajectory.breakdown``)."""
    breakdown = trajectory.breakdown()
    if breakdown is not None:
        raise UsageError(str(breakdown))


def case_for(args: argparse.Namespace) -> FlightCase:
    """The flight case of the flags, with the controller's own initial flight-path angle if none is given."""
    if args.gamma0_deg is not None:
        return case_from_args(args)
    case = case_from_args(argparse.Namespace(**{**vars(args), "gamma0_deg": NOMINAL_FLIGHT_PATH_ANGLE_DEG}))
    if args.controller not in QEG_LAWS:
        return case
    try:
        return qeg_initial_case(case, QegMode(int(QEG_LAWS[args.controller])))
    except ValueError as error:
        raise UsageError(f"{error}; give --gamma0-deg") from None


def qeg_settings(args: argparse.Namespace) -> tuple[float, bool]:
    """(lambda_CL 1/s, feedback) of the QEG flags, checked against the controller."""
    if args.controller not in QEG_LAWS:
        if args.lambda_cl is not None or args.open_loop:
            raise UsageError(f"--lambda-cl and --open-loop apply to {' and '.join(QEG_LAWS)} only, "
                             f"not to {args.controller}")
        return DEFAULT_LAMBDA_CL_PER_S, True
    if args.lambda_cl is None:
        return DEFAULT_LAMBDA_CL_PER_S, not args.open_loop
    if args.open_loop:
        raise UsageError("--lambda-cl places the feedback gain and --open-loop removes it (K_gamma = 0): give one")
    if not (math.isfinite(args.lambda_cl) and args.lambda_cl < 0.0):
        raise UsageError(f"--lambda-cl must be a negative number of 1/s (a stable closed-loop pole), got "
                         f"{args.lambda_cl:g}; for K_gamma = 0 use --open-loop")
    return args.lambda_cl, True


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


def node_count_setting(args: argparse.Namespace) -> int:
    """The node count of the optimal controller, checked against the controller."""
    if args.controller != "optimal":
        if args.nodes is not None:
            raise UsageError(f"--nodes applies to optimal only, not to {args.controller}")
        return OptimizerOptions().node_count
    if args.nodes is None:
        return OptimizerOptions().node_count
    if args.nodes < 1:
        raise UsageError(f"--nodes must be a whole number of nodes >= 1, got {args.nodes}")
    return args.nodes


def trained_law_setting(args: argparse.Namespace) -> TrainedLaw | None:
    """The law of --law, checked against the controller."""
    if args.controller != "trained":
        if args.law is not None:
            raise UsageError(f"--law applies to trained only, not to {args.controller}")
        return None
    if args.law is None:
        raise UsageError("--controller trained needs --law FILE, a law of taem law train (e.g. config/trained_law.json)")
    try:
        return load_law(args.law)
    except ValueError as error:
        raise UsageError(str(error)) from None


def model_setting(args: argparse.Namespace) -> tuple[PredictionModel, str]:
    """The model of --atmosphere-file (the thesis atmosphere without it), and the atmosphere in words."""
    if args.atmosphere_file is None:
        return NOMINAL_MODEL, THESIS_SOURCE
    try:
        profile = read_profile(args.atmosphere_file)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return PredictionModel(air=model_air.from_profile(profile)), profile.source


def run(args: argparse.Namespace) -> int:
    lambda_cl_per_s, feedback = qeg_settings(args)
    node_count = node_count_setting(args)
    law = trained_law_setting(args)
    model, atmosphere = model_setting(args)
    case = case_for(args)
    try:
        trajectory = fly(case, args.controller, lambda_cl_per_s, feedback, node_count, law, model)
    except ValueError as error:
        raise UsageError(str(error)) from None
    check_flight(trajectory)
    result = summary(case, args.controller, trajectory)
    result["atmosphere"] = atmosphere
    if args.json:
        print(json.dumps(result))
        return 0
    final = result["final"]
    print(f"controller        {result['controller']}")
    print(f"atmosphere        {result['atmosphere']}")
    print(f"range             {result['range_ft']:12.1f} ft")
    print(f"flight time       {result['time_s']:12.1f} s")
    print(f"initial gamma     {result['initial']['flight_path_angle_deg']:12.2f} deg")
    print(f"final velocity    {final['velocity_fps']:12.1f} ft/s")
    print(f"final altitude    {final['altitude_ft']:12.1f} ft")
    print(f"final gamma       {final['flight_path_angle_deg']:12.2f} deg")
    return 0
