"""Closed-loop flights of the ROS 2 nodes (``taem fly``, lockstep) against the offline references.

Each flight runs recorder, guidance and simulator as separate processes over the middleware
(loopback only), exactly as ``make fly`` does, in its own temporary folder. Printed as a markdown
table: range flown, the 17-node open-loop optimum from the same start (``optimize_case``), the
max-L/D-only flight of the same dispersed truth (as ``taem fly`` reports it), plans, final
flight-path angle and wall time. Uses $ROS_DOMAIN_ID, or domain 90 when it is not set.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.optimize import OptimizerOptions, optimize_case  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402

BENCH_DOMAIN_ID = "90"
FLY_TIMEOUT_S = 900


@dataclass(frozen=True)
class ClosedLoopCase:
    name: str
    fly_arguments: tuple[str, ...]
    undispersed: bool  # the offline optimum applies only when the truth is the guidance model


CASES = (
    ClosedLoopCase("nominal", (), True),
    ClosedLoopCase("nominal, interface gamma -7 deg", ("--interface-gamma-deg", "-7"), True),
    ClosedLoopCase("50 ft/s headwind, lift -5 %", ("--headwind-fps", "50", "--lift-scale", "0.95"), False),
)


def fly(arguments: tuple[str, ...]) -> dict:
    """One ``taem fly --json`` flight; its summary."""
    environment = dict(os.environ)
    environment.setdefault("ROS_DOMAIN_ID", BENCH_DOMAIN_ID)
    taem = Path(sys.executable).parent / "taem"
    with tempfile.TemporaryDirectory(prefix="taem-bench-") as folder:
        completed = subprocess.run([str(taem), "fly", "--json", "--out", str(Path(folder) / "flight"), *arguments],
                                   env=environment, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    if completed.returncode != 0:
        raise SystemExit(f"taem fly {' '.join(arguments)} failed ({completed.returncode}):\n{completed.stderr}")
    return json.loads(completed.stdout)


def nominal_optimum_ft() -> float:
    result = optimize_case(FlightCase(), OptimizerOptions(node_count=17))
    if not result.converged:
        raise SystemExit(f"the 17-node open-loop optimum did not converge: {result.message}")
    return result.range_ft


def table(flights: list[tuple[ClosedLoopCase, dict]], optimum_ft: float) -> str:
    lines = ["| closed-loop flight (ROS nodes, lockstep) | range | vs 17-node open-loop optimum | "
             "vs max-L/D, same truth | plans | final gamma | wall time |",
             "|---|---|---|---|---|---|---|"]
    for case, summary in flights:
        versus_optimum = (f"{100.0 * summary['range_ft'] / optimum_ft:.2f} % of {optimum_ft:,.0f} ft"
                          if case.undispersed else "n/a (dispersed truth)")
        lines.append(f"| {case.name} | {summary['range_ft']:,.0f} ft | {versus_optimum} | "
                     f"{summary['gain_over_max_ld_pct']:+.2f} % ({summary['max_ld_range_ft']:,.0f} ft) | "
                     f"{summary['plans']} | {summary['final']['flight_path_angle_deg']:.1f} deg | "
                     f"{summary['wall_time_s']:.0f} s |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    optimum_ft = nominal_optimum_ft()
    publish(table([(case, fly(case.fly_arguments)) for case in CASES], optimum_ft), args.out)


if __name__ == "__main__":
    main()
