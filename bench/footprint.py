"""How long the footprint takes: `taem footprint`'s computation against a same-run baseline.

From the nominal case (thesis Table 3.1): the 17-node maximum-range solve (the baseline, what every
footprint starts from and what guidance_node runs at every replan), then the footprint's banked
glides flown with its profile (``prediction.footprint``, the default options: 370 glides, 36
directions), each timed warm over ``--repeats`` runs in this process. Printed as a markdown table
of the median wall times and the ratio of the glides to the solve.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from _common import parse_repeats, publish  # noqa: E402
from taem_guidance.prediction.footprint import footprint  # noqa: E402
from taem_guidance.prediction.optimize import optimize_case  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402


def main() -> int:
    repeats = parse_repeats(__doc__.split("\n\n")[0], 5, "timed runs of each (after one warm-up)")
    case = FlightCase()
    solve_s, glides_s = [], []
    for run in range(repeats + 1):
        started = time.perf_counter()
        plan = optimize_case(case)
        solved = time.perf_counter()
        result = footprint(case.initial_energy_ft, case.velocity_fps, case.flight_path_angle_rad,
                           case.final_energy_ft, plan=plan)
        ended = time.perf_counter()
        if run:   # the first run loads numba's cache
            solve_s.append(solved - started)
            glides_s.append(ended - solved)
    solve, glides = statistics.median(solve_s), statistics.median(glides_s)
    points = len(result.edge_points())
    lines = [f"The footprint from the nominal case, median of {repeats} warm runs (`bench/footprint.py`)", "",
             "| part | wall time | against the solve |", "|---|---|---|",
             f"| 17-node maximum-range solve (baseline) | {solve:.3f} s | 1.00 |",
             f"| the footprint's {result.glides} banked glides, {points} edge points | {glides:.3f} s | "
             f"{glides / solve:.2f} |",
             f"| `taem footprint` in all (solve and glides) | {solve + glides:.3f} s | "
             f"{(solve + glides) / solve:.2f} |",
             ""]
    publish("\n".join(lines), None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
