"""``taem optimize``: the maximum-range alpha profile of a flight case (thesis Sec. 3, RangeOpt.m).

Solves from the initial state of the case with N nodes, from max L/D (zero deviations) or, with
--warm-start-from M, from the M-node optimum resampled onto the N nodes (the thesis's "inherited
initials"). The improvement is over flying max L/D with the same predictor. Exit status 0 when
the solve converged, 1 when it did not (the result is printed either way), 2 for bad input.
"""

import argparse
import json
import math

from taem_guidance.cli import UsageError
from taem_guidance.cli.case_args import add_case_arguments, case_from_args
from taem_guidance.laws.offline import fly
from taem_guidance.prediction.optimize import (
    OptimizationResult, OptimizerOptions, PathLimits, TerminalConstraints, optimize_case,
)
from taem_guidance.prediction.predict import DEFAULT_MAX_STEP_FT
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG

_DEFAULT = OptimizerOptions()


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("optimize", help="maximum-range angle-of-attack profile (SLSQP over N nodes)",
                                   description=__doc__)
    add_case_arguments(parser)
    parser.add_argument("--nodes", type=int, default=_DEFAULT.node_count, help="number of control nodes N (>= 1)")
    parser.add_argument("--warm-start-from", type=int, default=None, metavar="M",
                        help="first solve with M nodes from zero and start the N-node solve from that optimum")
    parser.add_argument("--max-iterations", type=int, default=_DEFAULT.max_iterations, help="SLSQP iteration limit")
    parser.add_argument("--time-limit-s", type=float, default=_DEFAULT.time_limit_s,
                        help="wall-time limit of each solve, s")
    parser.add_argument("--max-step-ft", type=float, default=DEFAULT_MAX_STEP_FT,
                        help="largest energy-height step of the predictor, ft")
    terminal = parser.add_argument_group("terminal constraints at the A&L-interface energy (default: free)")
    terminal.add_argument("--final-altitude-ft", type=float, default=None, help="final altitude, ft")
    terminal.add_argument("--final-velocity-fps", type=float, default=None, help="final velocity, ft/s")
    terminal.add_argument("--final-gamma-deg", type=float, default=None, help="final flight-path angle, deg")
    path = parser.add_argument_group("path limits along the predicted trajectory (default: none)")
    path.add_argument("--max-qbar-psf", type=float, default=None, help="largest dynamic pressure, psf")
    path.add_argument("--max-load-factor", type=float, default=None, help="largest load factor L/W")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.set_defaults(func=run)


def options_from_args(args: argparse.Namespace, node_count: int) -> OptimizerOptions:
    """Optimizer options of the flags for a solve with ``node_count`` nodes."""
    try:
        terminal = None
        if (args.final_altitude_ft, args.final_velocity_fps, args.final_gamma_deg) != (None, None, None):
            terminal = TerminalConstraints(args.final_altitude_ft, args.final_velocity_fps, args.final_gamma_deg)
        path = None
        if (args.max_qbar_psf, args.max_load_factor) != (None, None):
            path = PathLimits(args.max_qbar_psf, args.max_load_factor)
        return OptimizerOptions(node_count, args.max_iterations, args.time_limit_s, args.max_step_ft, terminal, path)
    except ValueError as error:
        raise UsageError(str(error)) from None


def solve(case: FlightCase, options: OptimizerOptions,
          warm_start: OptimizationResult | None = None) -> OptimizationResult:
    """``optimize_case``, with arguments the optimizer refuses reported as a usage error."""
    try:
        return optimize_case(case, options, warm_start)
    except ValueError as error:
        raise UsageError(str(error)) from None


def _number(value: float) -> float | None:
    """JSON has no NaN: a failed solve's missing predictions are null."""
    return value if math.isfinite(value) else None


def result_summary(result: OptimizationResult, max_ld_range_ft: float) -> dict:
    """The JSON fields of one solve (predictions null when the solve found none)."""
    summary = {
        "nodes": int(result.node_energies_ft.size),
        "status": result.status.name,
        "converged": result.converged,
        "message": result.message,
        "range_ft": result.range_ft,
        "max_ld_range_ft": max_ld_range_ft,
        "improvement_pct": 100.0 * (result.range_ft / max_ld_range_ft - 1.0),
        "flight_time_s": result.flight_time_s,
        "final_velocity_fps": result.final_velocity_fps,
        "final_altitude_ft": result.final_altitude_ft,
        "final_flight_path_angle_deg": result.final_flight_path_angle_rad * RAD_TO_DEG,
        "solve_time_s": result.solve_time_s,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "energy_nodes_ft": result.node_energies_ft.tolist(),
        "dalpha_deg": result.deviations_deg.tolist(),
    }
    return {key: _number(value) if isinstance(value, float) else value for key, value in summary.items()}


def _print_table(summary: dict) -> None:
    def line(label: str, key: str, spec: str, unit: str = "") -> None:
        value = summary[key]
        print(f"{label:<18}{'-' if value is None else format(value, spec):>12} {unit}".rstrip())

    line("nodes", "nodes", "d")
    print(f"{'status':<18}{summary['status']:>12}  ({summary['message']})")
    line("range", "range_ft", ".1f", "ft")
    line("max-L/D range", "max_ld_range_ft", ".1f", "ft")
    line("improvement", "improvement_pct", "+.3f", "%")
    line("flight time", "flight_time_s", ".1f", "s")
    line("final velocity", "final_velocity_fps", ".1f", "ft/s")
    line("final altitude", "final_altitude_ft", ".1f", "ft")
    line("final gamma", "final_flight_path_angle_deg", ".2f", "deg")
    line("iterations", "iterations", "d")
    line("evaluations", "evaluations", "d", "trajectories")
    line("solve time", "solve_time_s", ".3f", "s")
    print("  energy (ft)   dalpha (deg)")
    for energy_ft, deviation_deg in zip(summary["energy_nodes_ft"], summary["dalpha_deg"]):
        print(f"  {energy_ft:11.1f}   {deviation_deg:+12.4f}")


def run(args: argparse.Namespace) -> int:
    for flag, count in (("--nodes", args.nodes), ("--warm-start-from", args.warm_start_from)):
        if count is not None and count < 1:
            raise UsageError(f"{flag} must be a whole number of nodes >= 1, got {count}")
    case = case_from_args(args)
    options = options_from_args(args, args.nodes)
    # Flown first, this also loads the compiled predictor, which the solve times would otherwise include.
    max_ld_range_ft = fly(case, "max-ld").final()["range_ft"]
    warm_start = None
    if args.warm_start_from is not None:
        warm_start = solve(case, options_from_args(args, args.warm_start_from))
    result = solve(case, options, warm_start)
    summary = result_summary(result, max_ld_range_ft)
    if warm_start is not None:
        summary["warm_start"] = result_summary(warm_start, max_ld_range_ft)
    if args.json:
        print(json.dumps(summary))
    else:
        if warm_start is not None:
            print(f"warm start        {warm_start.node_energies_ft.size:12d} nodes, {warm_start.status.name}, "
                  f"{warm_start.range_ft:.1f} ft in {warm_start.solve_time_s:.3f} s")
        _print_table(summary)
    return 0 if result.converged else 1
