"""``taem bounds``: how far the optima are from the best range the vehicle can fly (issue 14).

Reports the max-L/D glide, the intermediate-model optimum (level-flight drag, flight-path angle as
the control; ``taem_guidance.prediction.intermediate_model``) with its energy-state bound and the energy span
on which it flies the level-flight max-L/D locus, the point-mass optima as the node count grows
(17, 33, 65, ... up to --reference-nodes, inherited initials, one common energy grid) with the
Richardson limit of the last three, and the second-order check of the 17- and 65-node optima
(``taem_guidance.prediction.bounds``). With the default 257 reference nodes the node study takes minutes;
--reference-nodes 65 takes seconds. Exit status 0 when every solve converged, 1 otherwise, 2 for
bad input.
"""

import argparse
import json
import math
from pathlib import Path

import numpy as np

from taem_guidance.cli import UsageError
from taem_guidance.cli.case_args import add_case_arguments, case_from_args
from taem_guidance.prediction.bounds import BoundsReport, compute_bounds, plot_paths, study_node_counts
from taem_guidance.prediction.intermediate_model import DEFAULT_SEGMENTS, INTERIOR_ARC_TOLERANCE_FT, arc_on_locus
from taem_sim.constants import RAD_TO_DEG

_DEFAULT_REFERENCE_NODES = 257


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("bounds", help="max-L/D, intermediate model, node study and its limit",
                                   description=__doc__)
    add_case_arguments(parser)
    parser.add_argument("--reference-nodes", type=int, default=_DEFAULT_REFERENCE_NODES, metavar="N",
                        help="finest node count of the study: 2^k + 1 and at least 65 (65, 129, 257, 513)")
    parser.add_argument("--segments", type=int, default=DEFAULT_SEGMENTS,
                        help="segments of the intermediate model's transcription (even, >= 4)")
    parser.add_argument("--figure", type=Path, default=None, metavar="PNG",
                        help="also write the paths figure (altitude against velocity and energy) here")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.set_defaults(func=run)


def _number(value: float) -> float | None:
    """JSON has no NaN."""
    return value if math.isfinite(value) else None


def summary(report: BoundsReport) -> dict:
    """The JSON fields of ``taem bounds``."""
    intermediate = report.intermediate
    low_ft, high_ft, deviation_ft = intermediate.interior_arc()
    span_ft = report.case.initial_energy_ft - report.case.final_energy_ft
    nodes_17, nodes_65, reference = report.optimum(17), report.optimum(65), report.reference
    limit = report.extrapolation

    def off_locus(trajectory) -> dict:
        energy, altitude = trajectory.energy_height_ft, trajectory.altitude_ft[:, 0]
        arc_low, arc_high, arc_deviation = arc_on_locus(energy, altitude, intermediate.locus)
        largest = np.max(np.abs(altitude - np.interp(energy, intermediate.locus.energy_ft, intermediate.locus.altitude_ft)))
        return {"interior_arc_energy_ft": [_number(arc_low), _number(arc_high)],
                "interior_arc_max_deviation_ft": _number(arc_deviation), "largest_deviation_ft": float(largest)}

    fields = {
        "max_ld_range_ft": report.max_ld_range_ft,
        "max_ld_flight_time_s": float(report.max_ld.time_s[-1, 0]),
        "intermediate_model_range_ft": intermediate.range_ft,
        "intermediate_model_flight_time_s": intermediate.flight_time_s,
        "intermediate_model_solve_time_s": intermediate.solve_time_s,
        "intermediate_model_converged": intermediate.converged,
        "intermediate_model_segments": int(intermediate.energy_ft.size - 1),
        "intermediate_model_initial_gamma_deg": intermediate.initial_flight_path_angle_rad * RAD_TO_DEG,
        "intermediate_model_final_gamma_deg": intermediate.final_flight_path_angle_rad * RAD_TO_DEG,
        "intermediate_model_euler_lagrange_residual": intermediate.euler_lagrange_residual,
        "intermediate_model_kinked_nodes": intermediate.kinked_nodes,
        "energy_state_range_ft": intermediate.locus.range_ft,
        "interior_arc_tolerance_ft": INTERIOR_ARC_TOLERANCE_FT,
        "interior_arc_energy_ft": [_number(low_ft), _number(high_ft)],
        "interior_arc_fraction": _number((high_ft - low_ft) / span_ft),
        "interior_arc_max_deviation_ft": _number(deviation_ft),
        "nodes_17_range_ft": nodes_17.range_ft,
        "nodes_17_solve_time_s": nodes_17.solve_time_s,
        "nodes_65_range_ft": nodes_65.range_ft,
        "nodes_65_solve_time_s": nodes_65.solve_time_s,
        "reference_nodes": int(reference.node_energies_ft.size),
        "reference_range_ft": reference.range_ft,
        "reference_flight_time_s": reference.flight_time_s,
        "reference_solve_time_s": reference.solve_time_s,
        "reference_limit_ft": _number(limit.limit_ft),
        "observed_order": _number(limit.observed_order),
        "reference_on_locus": off_locus(report.reference_trajectory),
        "max_ld_on_locus": off_locus(report.max_ld),
        "study_max_step_ft": report.study_max_step_ft,
        "study": [{"nodes": int(r.node_energies_ft.size), "range_ft": r.range_ft, "flight_time_s": r.flight_time_s,
                   "solve_time_s": r.solve_time_s, "iterations": r.iterations, "status": r.status.name}
                  for r in report.study],
    }
    for count, check in report.checks.items():
        fields[f"hessian_{count}_min_eigenvalue"] = check.min_eigenvalue
        fields[f"hessian_{count}_max_eigenvalue"] = float(check.eigenvalues[-1])
        fields[f"hessian_{count}_active_constraints"] = check.active_constraints
        fields[f"hessian_{count}_sampled_max_change_ft"] = check.largest_sampled_change_ft
        fields[f"hessian_{count}_strict_local_maximum"] = check.strict_local_maximum
    fields["hessian_step_deg"] = next(iter(report.checks.values())).step_deg
    return {key: _number(value) if isinstance(value, float) else value for key, value in fields.items()}


def _print_table(fields: dict, report: BoundsReport) -> None:
    def row(label: str, range_ft: float | None, extra: str = "") -> None:
        shown = "-" if range_ft is None else f"{range_ft:,.1f} ft"
        print(f"{label:<44}{shown:>16}  {extra}".rstrip())

    limit = fields["reference_limit_ft"]
    row("max-L/D glide (point mass)", fields["max_ld_range_ft"], f"{fields['max_ld_flight_time_s']:.1f} s")
    row(f"intermediate model ({fields['intermediate_model_segments']} segments)",
        fields["intermediate_model_range_ft"],
        f"{fields['intermediate_model_flight_time_s']:.1f} s, solve {fields['intermediate_model_solve_time_s']:.2f} s")
    row("energy-state bound of the intermediate model", fields["energy_state_range_ft"], "integral of max_h L/D de")
    low, high = fields["interior_arc_energy_ft"]
    if low is not None:
        print(f"  on the max-L/D locus (within {fields['interior_arc_tolerance_ft']:g} ft) from e = {low:,.0f} to "
              f"{high:,.0f} ft ({100.0 * fields['interior_arc_fraction']:.0f} % of the energy span), at most "
              f"{fields['interior_arc_max_deviation_ft']:.0f} ft off; gamma {fields['intermediate_model_initial_gamma_deg']:+.1f}"
              f" deg at the start, {fields['intermediate_model_final_gamma_deg']:+.1f} deg at the end")
    for key, label in (("reference_on_locus", f"point-mass optimum, {fields['reference_nodes']} nodes"),
                       ("max_ld_on_locus", "point-mass max-L/D glide")):
        entry = fields[key]
        arc_low, arc_high = entry["interior_arc_energy_ft"]
        where = "nowhere" if arc_low is None else f"from e = {arc_low:,.0f} to {arc_high:,.0f} ft"
        print(f"  {label}: on the locus {where}, {entry['largest_deviation_ft']:,.0f} ft off at most overall")
    print(f"point-mass optimum, inherited initials, RK4 step {fields['study_max_step_ft']:.1f} ft:")
    for entry in fields["study"]:
        status = "" if entry["status"] == "CONVERGED" else f" {entry['status']}"
        row(f"  {entry['nodes']} nodes", entry["range_ft"],
            f"{entry['flight_time_s']:.1f} s, solve {entry['solve_time_s']:.2f} s{status}")
    order = fields["observed_order"]
    row(f"Richardson limit of the last three (order {'-' if order is None else format(order, '.2f')})", limit)
    if limit is not None:
        for count in (17, 65):
            short_ft = limit - fields[f"nodes_{count}_range_ft"]
            print(f"  {count} nodes short of the limit by {short_ft:,.1f} ft ({100.0 * short_ft / limit:.3f} %)")
    for count, check in report.checks.items():
        print(f"second-order check, {count} nodes: reduced Hessian of -range, min eigenvalue "
              f"{check.min_eigenvalue:.1f} ft/deg^2 (max {check.eigenvalues[-1]:.0f}, step {check.step_deg:g} deg, "
              f"{check.active_constraints} active constraints); range lower in all {check.sampled_directions} "
              f"sampled directions: {'yes' if check.largest_sampled_change_ft < 0.0 else 'NO'} "
              f"(largest change {check.largest_sampled_change_ft:+.3f} ft)")


def run(args: argparse.Namespace) -> int:
    try:
        study_node_counts(args.reference_nodes)
    except ValueError as error:
        raise UsageError(f"--reference-nodes: {error}") from None
    if args.segments < 4 or args.segments % 2:
        raise UsageError(f"--segments must be an even whole number >= 4, got {args.segments}")
    if args.figure is not None and not args.figure.parent.is_dir():
        raise UsageError(f"--figure {args.figure}: directory {args.figure.parent} does not exist")
    case = case_from_args(args)
    try:
        report = compute_bounds(case, args.reference_nodes, args.segments)
    except ValueError as error:
        raise UsageError(str(error)) from None
    fields = summary(report)
    if args.figure is not None:
        plot_paths(args.figure, report)
    if args.json:
        print(json.dumps(fields))
    else:
        _print_table(fields, report)
    converged = report.intermediate.converged and all(result.converged for result in report.study)
    return 0 if converged else 1
