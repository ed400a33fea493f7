"""Closed-loop flights of the ROS 2 nodes (``taem fly``, lockstep) against the offline references.

Each flight runs recorder, guidance and simulator as separate processes over the middleware
(loopback only), exactly as ``make fly`` does, in its own temporary folder. Printed as a markdown
table: range flown, the 17-node open-loop optimum from the same start with the same interface
conditions as the flight's guidance (``optimize_case`` with its ``optimizer_options``), the
max-L/D-only flight of the same dispersed truth (as ``taem fly`` reports it), plans, final
flight-path angle and wall time. Uses $ROS_DOMAIN_ID, or domain 90 when it is not set.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.guidance import PARAMETER_DEFAULTS, GuidanceSettings  # noqa: E402
from taem_guidance.prediction.optimize import optimize_case  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402

BENCH_DOMAIN_ID = "90"
FLY_TIMEOUT_S = 900


@dataclass(frozen=True)
class ClosedLoopCase:
    name: str
    fly_arguments: tuple[str, ...]
    # The guidance parameters those arguments set, for the offline optimum with the same interface
    # conditions; None for a dispersed truth, where the optimum on the guidance model does not apply.
    guidance_parameters: dict | None


CASES = (
    ClosedLoopCase("nominal", (), {}),
    ClosedLoopCase("nominal, interface gamma -7 deg", ("--interface-gamma-deg", "-7"),
                   {"interface_flight_path_angle_rad": math.radians(-7.0)}),
    ClosedLoopCase("50 ft/s headwind, lift -5 %", ("--headwind-fps", "50", "--lift-scale", "0.95"), None),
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


def versus_open_loop_optimum(range_ft: float, guidance_parameters: dict) -> str:
    """The flight's range against the 17-node open-loop optimum of the nominal case (from zero
    deviations) under the guidance's interface conditions, or why there is none."""
    settings = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, **guidance_parameters, "node_count": 17})
    result = optimize_case(FlightCase(), settings.optimizer_options)
    if not result.converged:
        return f"n/a: the open-loop solve from zero ends {result.status.name}"
    return f"{100.0 * range_ft / result.range_ft:.2f} % of {result.range_ft:,.0f} ft"


def table(flights: list[tuple[ClosedLoopCase, dict]]) -> str:
    lines = ["| closed-loop flight (ROS nodes, lockstep) | range | vs 17-node open-loop optimum, same interface "
             "conditions | vs max-L/D, same truth | plans | final gamma | wall time |",
             "|---|---|---|---|---|---|---|"]
    for case, summary in flights:
        versus_optimum = ("n/a (dispersed truth)" if case.guidance_parameters is None
                          else versus_open_loop_optimum(summary["range_ft"], case.guidance_parameters))
        lines.append(f"| {case.name} | {summary['range_ft']:,.0f} ft | {versus_optimum} | "
                     f"{summary['gain_over_max_ld_pct']:+.2f} % ({summary['max_ld_range_ft']:,.0f} ft) | "
                     f"{summary['plans']} | {summary['final']['flight_path_angle_deg']:.1f} deg | "
                     f"{summary['wall_time_s']:.0f} s |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    publish(table([(case, fly(case.fly_arguments)) for case in CASES]), args.out)


if __name__ == "__main__":
    main()
