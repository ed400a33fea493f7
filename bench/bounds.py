"""How far from the best possible range (issue 14): the ``taem bounds`` study as a markdown table.

The max-L/D glide, the intermediate-model optimum and its energy-state bound, the point-mass optimum
at 17, 33, 65, 129 and 257 nodes (inherited initials, one common RK4 grid) with the Richardson
limit of the last three, and the second-order checks of the 17- and 65-node optima. Solve times
are also given as ratios to the 17-node solve of the same run. Writes the table to ``--out`` and
the paths figure to ``--figure`` if given. Runs with OPENBLAS_NUM_THREADS=1 unless it is set.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.cli.bounds import summary  # noqa: E402
from taem_guidance.prediction.bounds import (  # noqa: E402
    DEFAULT_NODE_COUNTS, BoundsReport, compute_bounds, plot_paths,
)
from taem_sim.case import FlightCase  # noqa: E402


def bounds_table(report: BoundsReport) -> str:
    fields = summary(report)
    limit_ft = fields["reference_limit_ft"]
    base_s = report.optimum(17).solve_time_s

    def short(range_ft: float) -> str:
        if limit_ft is None:
            return "-"
        return f"{limit_ft - range_ft:,.1f} ft ({100.0 * (limit_ft - range_ft) / limit_ft:.3f} %)"

    low, high = fields["interior_arc_energy_ft"]
    lines = [
        f"Nominal case (Table 3.1); OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}. Point-mass solves: inherited initials, RK4 step "
        f"{fields['study_max_step_ft']:.1f} ft for every node count.",
        "",
        "| result | range ft | flight time s | below the limit | solve s | solve / 17-node solve |",
        "|---|---|---|---|---|---|",
        f"| max-L/D glide (point mass) | {fields['max_ld_range_ft']:,.1f} | {fields['max_ld_flight_time_s']:.1f} "
        f"| {short(fields['max_ld_range_ft'])} | - | - |",
        f"| intermediate model, {fields['intermediate_model_segments']} segments (level-flight drag, gamma as control) "
        f"| {fields['intermediate_model_range_ft']:,.1f} | {fields['intermediate_model_flight_time_s']:.1f} "
        f"| {short(fields['intermediate_model_range_ft'])} | {fields['intermediate_model_solve_time_s']:.2f} "
        f"| {fields['intermediate_model_solve_time_s'] / base_s:.1f} |",
        f"| energy-state bound of the intermediate model (integral of max_h L/D de) "
        f"| {fields['energy_state_range_ft']:,.1f} | - | - | - | - |",
    ]
    for entry in fields["study"]:
        lines.append(f"| point-mass optimum, {entry['nodes']} nodes | {entry['range_ft']:,.1f} "
                     f"| {entry['flight_time_s']:.1f} | {short(entry['range_ft'])} | {entry['solve_time_s']:.2f} "
                     f"| {entry['solve_time_s'] / base_s:.1f} |")
    order = fields["observed_order"]
    lines += [
        f"| Richardson limit of {', '.join(str(e['nodes']) for e in fields['study'][-3:])} nodes "
        f"(observed order {'-' if order is None else format(order, '.2f')}) "
        f"| {'-' if limit_ft is None else format(limit_ft, ',.1f')} | - | - | - | - |",
        "",
        f"Intermediate model: within {fields['interior_arc_tolerance_ft']:g} ft of the level-flight max-L/D locus "
        f"from e = {low:,.0f} to {high:,.0f} ft ({100.0 * fields['interior_arc_fraction']:.0f} % of the energy span), "
        f"at most {fields['interior_arc_max_deviation_ft']:.0f} ft off; gamma "
        f"{fields['intermediate_model_initial_gamma_deg']:+.1f} deg at the start (a jump from the case's "
        f"{report.case.flight_path_angle_deg:g} deg: gamma is the control), "
        f"{fields['intermediate_model_final_gamma_deg']:+.1f} deg at the end; Euler-Lagrange (seed Eq. 19) residual "
        f"{fields['intermediate_model_euler_lagrange_residual']:.2e} at the smooth nodes, "
        f"{fields['intermediate_model_kinked_nodes']} nodes on kinks of the model.",
        "",
    ]
    for key, label in (("reference_on_locus", f"point-mass optimum, {fields['reference_nodes']} nodes"),
                       ("max_ld_on_locus", "point-mass max-L/D glide")):
        entry = fields[key]
        arc_low, arc_high = entry["interior_arc_energy_ft"]
        where = "nowhere" if arc_low is None else f"from e = {arc_low:,.0f} to {arc_high:,.0f} ft"
        lines.append(f"{label}: within {fields['interior_arc_tolerance_ft']:g} ft of the locus {where} (at most "
                     f"{entry['interior_arc_max_deviation_ft']:.0f} ft off there); "
                     f"{entry['largest_deviation_ft']:,.0f} ft off at most overall.")
    lines += [
        "",
        "| second-order check | min eigenvalue ft/deg^2 | max eigenvalue ft/deg^2 | active constraints "
        "| largest range change over 256 random directions at 0.05 deg | strict local maximum |",
        "|---|---|---|---|---|---|",
    ]
    for count, check in report.checks.items():
        lines.append(f"| {count} nodes (step {check.step_deg:g} deg) | {check.min_eigenvalue:.1f} "
                     f"| {check.eigenvalues[-1]:,.0f} | {check.active_constraints} "
                     f"| {check.largest_sampled_change_ft:+.3f} ft | {'yes' if check.strict_local_maximum else 'no'} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    parser.add_argument("--figure", type=Path, default=None, help="write the paths figure (PNG) here")
    parser.add_argument("--reference-nodes", type=int, default=DEFAULT_NODE_COUNTS[-1],
                        help="finest node count (2^k + 1, >= 65)")
    args = parser.parse_args()
    report = compute_bounds(FlightCase(), args.reference_nodes)
    publish(bounds_table(report), args.out)
    if args.figure is not None:
        plot_paths(args.figure, report)


if __name__ == "__main__":
    main()
