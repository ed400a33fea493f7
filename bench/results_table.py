"""The thesis's headline results against this project's, as one markdown table (thesis vs this project).

Every value in the "this project" column is computed here by the project's code on the nominal
case (Table 3.1): max L/D and the QEG laws flown by ``taem simulate``'s ``fly``, the optima by
``optimize_case``, the solve times by bench/optimizer_speed.py's ``time_runs`` (median of
``--repeats`` wall-clock runs after a warm-up). The only literals are the thesis's reference values,
each with its section or figure, and the straight scipy port's solve time (MODEL.md).

Rows of other measurements (for example the range the ROS nodes fly in closed loop) are added by
passing more ``Comparison`` or ``SpeedComparison`` rows to ``results_table``; this script measures
only what it can compute offline. Printed, and written to ``--out`` if given. Runs with
OPENBLAS_NUM_THREADS=1 unless it is set (see bench/optimizer_speed.py).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Protocol  # noqa: E402

from optimizer_speed import (  # noqa: E402
    SCIPY_PORT_17_NODE_SOLVE_S, THESIS_17_NODE_SOLVE_S, THESIS_65_NODE_INHERITED_CUMULATIVE_SOLVE_S, Timing,
    inherited_chain, time_runs, zero_initials,
)
from _common import publish  # noqa: E402
from taem_guidance.laws.offline import fly  # noqa: E402
from taem_guidance.laws.qeg import QegMode, qeg_initial_case  # noqa: E402
from taem_guidance.prediction.predict import Trajectory  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402

# Thesis reference values (Bryan 2011).
THESIS_MAX_LD_RANGE_FT = 508_991.2          # Sec. 4.4, below Fig. 4.25
THESIS_MAX_LD_TIME_S = 782.9                # Sec. 4.4, open-loop eigenvalues (with Figs. 4.9-4.16)
THESIS_65_NODE_RANGE_FT = 525_093.4         # Sec. 3.2, Figs. 3.3-3.4 (65 nodes, inherited initials)
THESIS_17_NODE_SHORTFALL_FT = 317.9         # Sec. 3.2: the 17-node optimum is this far short of 65 nodes
THESIS_17_NODE_IMPROVEMENT_PCT = 3.10       # Sec. 3.2, Fig. 3.4 (17 nodes, zero initials)
THESIS_65_NODE_IMPROVEMENT_PCT = 3.16       # Sec. 3.2, Fig. 3.4
THESIS_17_NODE_TIME_S = 816.9               # Sec. 3.2: time to fly the 17-node optimum
THESIS_CDPQEG_LAMBDA_CL_PER_S = -0.02       # Sec. 4.4, Fig. 4.25: the best closed-loop QEG trial
THESIS_CDPQEG_CLOSED_LOOP_RANGE_FT = 471_793.2  # Sec. 4.4, below Fig. 4.25
THESIS_CDPQEG_CLOSED_LOOP_VS_MAX_LD_PCT = -7.31  # Sec. 4.4, below Fig. 4.25
THESIS_CDPQEG_OPEN_LOOP_TIME_S = 619.1      # Sec. 4.4 (K_gamma = 0, Figs. 4.9-4.16)
THESIS_CVQEG_OPEN_LOOP_TIME_S = 118.5       # Sec. 4.4 (K_gamma = 0, Figs. 4.9-4.16)

NODE_COUNT = 17
DEFAULT_REPEATS = 5


class TableRow(Protocol):
    def cells(self) -> tuple[str, str, str, str]:
        """result | thesis | this project | difference."""


def _unit(value: str, unit: str) -> str:
    return f"{value} {unit}" if unit else value


@dataclass(frozen=True)
class Comparison:
    """A quantity and the thesis's value of it; the difference is this project's minus the thesis's.

    ``decimals`` formats this project's value and the difference, ``thesis_decimals`` (default the
    same) the thesis's value as the thesis prints it. A quantity in % differs in percentage points
    (pp) and has no relative difference.
    """

    result: str
    thesis: float
    source: str
    measured: float
    unit: str
    decimals: int
    thesis_decimals: int | None = None

    def cells(self) -> tuple[str, str, str, str]:
        thesis_decimals = self.decimals if self.thesis_decimals is None else self.thesis_decimals
        thesis = _unit(f"{self.thesis:,.{thesis_decimals}f}", self.unit)
        # "+0.00" rather than "-0.00" for a difference that rounds to zero.
        difference = round(self.measured - self.thesis, self.decimals) + 0.0
        if self.unit == "%":
            difference_text = f"{difference:+,.{self.decimals}f} pp"
        else:
            difference_text = (f"{_unit(f'{difference:+,.{self.decimals}f}', self.unit)} "
                               f"({100.0 * (self.measured / self.thesis - 1.0):+.4f} %)")
        return self.result, f"{thesis} ({self.source})", _unit(f"{self.measured:,.{self.decimals}f}", self.unit), \
            difference_text


@dataclass(frozen=True)
class SpeedComparison:
    """A solve time against reference times; the difference is how many times faster this project is."""

    result: str
    timing: Timing
    references: tuple[tuple[str, float, str], ...]  # (name, seconds, source)

    def cells(self) -> tuple[str, str, str, str]:
        references = "; ".join(f"{name}: {seconds:g} s ({source})" for name, seconds, source in self.references)
        measured = (f"{self.timing.median_s:.3f} s (median of {len(self.timing.times_s)}, min "
                    f"{self.timing.fastest_s:.3f} s)")
        speed_ups = "; ".join(f"{seconds / self.timing.median_s:,.0f}x faster than {name}"
                              for name, seconds, _ in self.references)
        return self.result, references, measured, speed_ups


def _final(trajectory: Trajectory) -> dict:
    """The final state of a flight, refused where it is not a glide to the interface (Trajectory.breakdown)."""
    breakdown = trajectory.breakdown()
    if breakdown is not None:
        raise SystemExit(f"not a glide to the interface: {breakdown}")
    return trajectory.final()


def _improvement_pct(range_ft: float, max_ld_range_ft: float) -> float:
    return 100.0 * (range_ft / max_ld_range_ft - 1.0)


def measured_rows(case: FlightCase, repeats: int) -> list[TableRow]:
    """Every row this script can compute offline, measured on ``case``."""
    max_ld = _final(fly(case, "max-ld"))  # also loads the compiled predictor before any timing
    max_ld_range_ft = max_ld["range_ft"]
    optimum_17 = time_runs(zero_initials(case, NODE_COUNT), repeats)
    chain_65 = time_runs(inherited_chain(case), repeats)
    for timing in (optimum_17, chain_65):
        unconverged = [result for result in timing.results if not result.converged]
        if unconverged:
            raise SystemExit(f"a {unconverged[0].node_energies_ft.size}-node solve did not converge "
                             f"({unconverged[0].status.name}: {unconverged[0].message})")
    result_17, result_65 = optimum_17.results[-1], chain_65.results[-1]
    cdpqeg_case = qeg_initial_case(case, QegMode.CDPQEG)
    closed_loop = _final(fly(cdpqeg_case, "cdpqeg", THESIS_CDPQEG_LAMBDA_CL_PER_S))
    cdpqeg_open_loop = _final(fly(cdpqeg_case, "cdpqeg", feedback=False))
    cvqeg_open_loop = _final(fly(qeg_initial_case(case, QegMode.CVQEG), "cvqeg", feedback=False))
    lambda_label = f"lambda_CL {THESIS_CDPQEG_LAMBDA_CL_PER_S:g} 1/s"
    return [
        Comparison("max-L/D range", THESIS_MAX_LD_RANGE_FT, "Sec. 4.4", max_ld_range_ft, "ft", 1),
        Comparison("max-L/D flight time", THESIS_MAX_LD_TIME_S, "Sec. 4.4", max_ld["time_s"], "s", 2, 1),
        Comparison("17-node optimum range (zero initials)", THESIS_65_NODE_RANGE_FT - THESIS_17_NODE_SHORTFALL_FT,
                   "Sec. 3.2: 525,093.4 - 317.9", result_17.range_ft, "ft", 1),
        Comparison("17-node optimum over max L/D", THESIS_17_NODE_IMPROVEMENT_PCT, "Sec. 3.2, Fig. 3.4",
                   _improvement_pct(result_17.range_ft, max_ld_range_ft), "%", 3, 2),
        Comparison("17-node optimum flight time", THESIS_17_NODE_TIME_S, "Sec. 3.2", result_17.flight_time_s, "s", 2,
                   1),
        Comparison("65-node optimum range (inherited initials 1..65)", THESIS_65_NODE_RANGE_FT,
                   "Sec. 3.2, Fig. 3.3", result_65.range_ft, "ft", 1),
        Comparison("65-node optimum over max L/D", THESIS_65_NODE_IMPROVEMENT_PCT, "Sec. 3.2, Fig. 3.4",
                   _improvement_pct(result_65.range_ft, max_ld_range_ft), "%", 3, 2),
        Comparison(f"closed-loop CDPQEG range ({lambda_label})", THESIS_CDPQEG_CLOSED_LOOP_RANGE_FT,
                   "Sec. 4.4, Fig. 4.25", closed_loop["range_ft"], "ft", 1),
        Comparison(f"closed-loop CDPQEG vs max L/D ({lambda_label})", THESIS_CDPQEG_CLOSED_LOOP_VS_MAX_LD_PCT,
                   "Sec. 4.4", _improvement_pct(closed_loop["range_ft"], max_ld_range_ft), "%", 3, 2),
        Comparison("open-loop CDPQEG flight time (K_gamma = 0)", THESIS_CDPQEG_OPEN_LOOP_TIME_S, "Sec. 4.4",
                   cdpqeg_open_loop["time_s"], "s", 2, 1),
        Comparison("open-loop CVQEG flight time (K_gamma = 0)", THESIS_CVQEG_OPEN_LOOP_TIME_S, "Sec. 4.4",
                   cvqeg_open_loop["time_s"], "s", 2, 1),
        SpeedComparison("17-node solve time (zero initials, wall)", optimum_17,
                        (("thesis", THESIS_17_NODE_SOLVE_S, "Sec. 3.2, fmincon + ode45"),
                         ("straight scipy port", SCIPY_PORT_17_NODE_SOLVE_S, "MODEL.md, SLSQP + solve_ivp"))),
        SpeedComparison("65-node solve time (inherited initials, cumulative 1..65, wall)", chain_65,
                        (("thesis", THESIS_65_NODE_INHERITED_CUMULATIVE_SOLVE_S, "Sec. 3.2, Fig. 3.5"),)),
    ]


def results_table(case: FlightCase, rows: Sequence[TableRow]) -> str:
    """The markdown table of ``rows`` under a line naming the case and the conditions of the measurement."""
    lines = [
        f"Nominal case (V0 {case.velocity_fps:g} ft/s, h0 {case.altitude_ft:g} ft, gamma0 "
        f"{case.flight_path_angle_deg:g} deg, e_f {case.final_energy_ft:.1f} ft); "
        f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, {os.cpu_count()} CPUs, load average "
        f"{os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d %H:%M')}. Thesis solve times: MATLAB R2010a on an "
        f"AMD Athlon II X4 630.",
        "",
        "| result | thesis | this project | difference |",
        "|---|---|---|---|",
    ]
    lines += ["| " + " | ".join(row.cells()) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=DEFAULT_REPEATS,
                        help=f"timed solves per solve-time row, after one warm-up (default {DEFAULT_REPEATS})")
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    case = FlightCase()
    publish(results_table(case, measured_rows(case, args.repeats)), args.out)


if __name__ == "__main__":
    main()
