"""The thesis's Figs. 3.3-3.5 as a table: optimum range, improvement and solve time against node count.

N = 1, 2, 3, 5, 9, 17, 33, 65 on the nominal case (Table 3.1), with zero initials (every solve
from max L/D) and with inherited initials (each N started from the previous N's optimum,
resampled onto the new nodes), as in Sec. 3.2. Improvements are over max L/D flown by the same
predictor. Printed as markdown, and written to ``--out`` if given. Runs with
OPENBLAS_NUM_THREADS=1 unless it is set (see bench/optimizer_speed.py).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.laws.offline import fly  # noqa: E402
from taem_guidance.prediction.optimize import OptimizationResult, OptimizerOptions, optimize_case  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402

NODE_COUNTS = (1, 2, 3, 5, 9, 17, 33, 65)


def _cells(result: OptimizationResult, max_ld_range_ft: float, cumulative_s: float) -> str:
    improvement_pct = 100.0 * (result.range_ft / max_ld_range_ft - 1.0)
    status = "" if result.converged else f" ({result.status.name})"
    return (f"{result.range_ft:,.1f}{status} | {improvement_pct:+.3f} | {result.solve_time_s:.3f} | {cumulative_s:.3f} "
            f"| {result.iterations}")


def node_table(case: FlightCase) -> str:
    """The markdown table, solving every row (about 5 s on the nominal case)."""
    max_ld_range_ft = fly(case, "max-ld").final()["range_ft"]  # also loads the compiled predictor
    lines = [
        f"Nominal case (V0 {case.velocity_fps:g} ft/s, h0 {case.altitude_ft:g} ft, gamma0 "
        f"{case.flight_path_angle_deg:g} deg, e_f {case.final_energy_ft:.1f} ft); max-L/D range "
        f"{max_ld_range_ft:,.1f} ft; OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, "
        f"{time.strftime('%Y-%m-%d %H:%M')}.",
        "",
        "| N | zero: range ft | zero: % over max L/D | zero: solve s | zero: cumulative s | zero: iterations "
        "| inherited: range ft | inherited: % over max L/D | inherited: solve s | inherited: cumulative s "
        "| inherited: iterations |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    inherited: OptimizationResult | None = None
    zero_total_s = inherited_total_s = 0.0
    for node_count in NODE_COUNTS:
        options = OptimizerOptions(node_count=node_count)
        zero = optimize_case(case, options)
        inherited = optimize_case(case, options, inherited)
        zero_total_s += zero.solve_time_s
        inherited_total_s += inherited.solve_time_s
        lines.append(f"| {node_count} | {_cells(zero, max_ld_range_ft, zero_total_s)} "
                     f"| {_cells(inherited, max_ld_range_ft, inherited_total_s)} |")
    lines += ["", "Thesis (fmincon, ode45 with 1,000 ft steps, Athlon II X4): 17 nodes zero initials +3.10 % in "
              "62.5 s; 65 nodes inherited initials 525,093.4 ft (+3.16 %) in 274.3 s cumulative; the 33- and "
              "65-node zero-initials solves stopped short of the optimum."]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    publish(node_table(FlightCase()), args.out)


if __name__ == "__main__":
    main()
