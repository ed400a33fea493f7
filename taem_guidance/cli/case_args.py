"""Command-line flags of a flight case, shared by every subcommand that flies one."""

import argparse

from taem_guidance.cli import UsageError
from taem_sim.case import FlightCase

_DEFAULT = FlightCase()


def add_case_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("flight case (default: thesis Table 3.1)")
    group.add_argument("--v0-fps", type=float, default=_DEFAULT.velocity_fps, help="initial velocity, ft/s")
    group.add_argument("--h0-ft", type=float, default=_DEFAULT.altitude_ft, help="initial altitude, ft")
    group.add_argument("--gamma0-deg", type=float, default=_DEFAULT.flight_path_angle_deg,
                       help="initial flight-path angle, deg")
    group.add_argument("--vf-fps", type=float, default=_DEFAULT.final_velocity_fps,
                       help="A&L-interface velocity, ft/s")
    group.add_argument("--hf-ft", type=float, default=_DEFAULT.final_altitude_ft, help="A&L-interface altitude, ft")


def case_from_args(args: argparse.Namespace) -> FlightCase:
    try:
        return FlightCase(args.v0_fps, args.h0_ft, args.gamma0_deg, args.vf_fps, args.hf_ft)
    except ValueError as error:
        raise UsageError(str(error)) from None
