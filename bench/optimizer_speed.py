"""Wall time of the range optimizer on the nominal case (Table 3.1), against the thesis and a straight port.

Repeats each solve after a warm-up (the first call in a process loads the compiled predictor) and
prints the median and the minimum: the machine may be shared, and the minimum is the least
disturbed run. Rows: 17 and 65 nodes from zero deviations, and the thesis's "inherited initials"
chain 1, 2, 3, 5, 9, 17, 33, 65 nodes, whose cumulative time is what the thesis's 274.3 s for 65
nodes measures (Fig. 3.5). References: the thesis (MATLAB fmincon, ode45) and a straight scipy
port (SLSQP + solve_ivp, 51.6 s for 17 nodes, MODEL.md); targets 0.5 s (17 nodes) and 3 s (65).

A second table times today's solver against the baseline commit's (bench/_baseline.py, each in
its own process, same run): 17 and 65 nodes from zero and the warm receding-horizon re-solves of
the nominal flight (17 nodes, every 60 s of the 17-node optimum's flight, each from the plan
before it), medians of wall and CPU time; targets 20 ms, 80 ms and 10 ms (issue 10).

OpenBLAS, which scipy's SLSQP calls, starts one thread per core; on a loaded 2-core machine its
spinning threads slow the solve (and the numba predictor beside it) two- to three-fold. This
script runs with OPENBLAS_NUM_THREADS=1 unless the variable is already set:
``OPENBLAS_NUM_THREADS=2 bench/optimizer_speed.py`` measures the default behaviour.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS (see above)

import statistics  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from dataclasses import dataclass  # noqa: E402

from _baseline import BASELINE_COMMIT, load_average, measure_both  # noqa: E402
from _common import parse_repeats  # noqa: E402
from taem_guidance.prediction.optimize import OptimizationResult, OptimizerOptions, optimize_case  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402

INHERITED_CHAIN = (1, 2, 3, 5, 9, 17, 33, 65)
# Reference solve times (wall, s): the thesis (Sec. 3.2, Fig. 3.5; fmincon + ode45, MATLAB R2010a on
# an Athlon II X4 630) and a straight scipy port (SLSQP + solve_ivp on this kind of machine, MODEL.md).
THESIS_17_NODE_SOLVE_S = 62.5
SCIPY_PORT_17_NODE_SOLVE_S = 51.6
THESIS_65_NODE_INHERITED_CUMULATIVE_SOLVE_S = 274.3


@dataclass(frozen=True)
class Row:
    label: str
    run: Callable[[], list[OptimizationResult]]  # one timed unit: its solve times are summed
    thesis_s: float | None
    scipy_port_s: float | None
    target_s: float | None


def zero_initials(case: FlightCase, node_count: int) -> Callable[[], list[OptimizationResult]]:
    """One solve with ``node_count`` nodes from max L/D (zero deviations)."""
    return lambda: [optimize_case(case, OptimizerOptions(node_count=node_count))]


def inherited_chain(case: FlightCase) -> Callable[[], list[OptimizationResult]]:
    """The thesis's inherited-initials chain: each of INHERITED_CHAIN started from the previous optimum."""
    def run() -> list[OptimizationResult]:
        results: list[OptimizationResult] = []
        for node_count in INHERITED_CHAIN:
            previous = results[-1] if results else None
            results.append(optimize_case(case, OptimizerOptions(node_count=node_count), previous))
        return results
    return run


@dataclass(frozen=True)
class Timing:
    """Wall times (s) of repeated runs of one timed unit, each the sum of its solve times, and the last results."""

    times_s: list[float]
    results: list[OptimizationResult]

    @property
    def median_s(self) -> float:
        return statistics.median(self.times_s)

    @property
    def fastest_s(self) -> float:
        return min(self.times_s)


def time_runs(run: Callable[[], list[OptimizationResult]], repeats: int) -> Timing:
    """``repeats`` timed runs of ``run`` after one untimed warm-up (the first call loads the compiled predictor)."""
    run()
    times_s = []
    results: list[OptimizationResult] = []
    for _ in range(repeats):
        results = run()
        times_s.append(sum(result.solve_time_s for result in results))
    return Timing(times_s, results)


def _ratio(reference_s: float | None, measured_s: float) -> str:
    return "-" if reference_s is None else f"{reference_s / measured_s:,.0f}x"


def main() -> None:
    repeats = parse_repeats(__doc__.split("\n\n")[0], 7, "timed solves per row (after one warm-up)")
    case = FlightCase()
    rows = [Row("17, zero initials", zero_initials(case, 17), THESIS_17_NODE_SOLVE_S, SCIPY_PORT_17_NODE_SOLVE_S,
                0.5),
            Row("65, zero initials", zero_initials(case, 65), None, None, 3.0),
            Row("65, inherited 1..65 (cumulative)", inherited_chain(case), THESIS_65_NODE_INHERITED_CUMULATIVE_SOLVE_S,
                None, None)]
    print(f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}, {repeats} timed runs per row after one warm-up, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    print("| nodes | median s | min s | iterations | evaluations | range ft | converged | target s "
          "| thesis s | vs thesis (min) | vs scipy port (min) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        timing = time_runs(row.run, repeats)
        results = timing.results
        print(f"| {row.label} | {timing.median_s:.3f} | {timing.fastest_s:.3f} "
              f"| {sum(r.iterations for r in results)} | {sum(r.evaluations for r in results)} "
              f"| {results[-1].range_ft:,.1f} | {all(r.converged for r in results)} "
              f"| {row.target_s or '-'} | {row.thesis_s or '-'} | {_ratio(row.thesis_s, timing.fastest_s)} "
              f"| {_ratio(row.scipy_port_s, timing.fastest_s)} |")
    against_baseline(repeats)


AGAINST_BASELINE = {"zero_17": ("17 nodes from zero", 0.020), "zero_65": ("65 nodes from zero", 0.080),
                    "warm_resolve": ("warm receding-horizon re-solve, 17 nodes", 0.010)}


def against_baseline(repeats: int) -> None:
    """Today's solver and the baseline commit's, same run, each in its own process."""
    before = load_average()
    baseline, today = measure_both("solves", repeats)
    print()
    print(f"today against baseline {BASELINE_COMMIT} ({repeats} repeats; {before} before, {load_average()} after)")
    print("| solve | today ms (wall median) | today ms (CPU) | baseline ms (wall) | baseline ms (CPU) "
          "| speed-up (wall) | speed-up (CPU) | target ms | iterations today / baseline | range today - baseline ft |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for key, (label, target_s) in AGAINST_BASELINE.items():
        t, b = today[key], baseline[key]
        if key == "warm_resolve":
            ranges = ", ".join(f"{x - y:+.2f}" for x, y in zip(t["ranges_ft"], b["ranges_ft"]))
            worst = max(abs(x - y) for x, y in zip(t["ranges_ft"], b["ranges_ft"]))
            difference = f"max |d| {worst:.2f} over {t['resolves']} re-solves ({ranges})"
        else:
            difference = f"{t['range_ft'] - b['range_ft']:+.2f}"
        print(f"| {label} | {1e3 * t['wall_s']:.1f} | {1e3 * t['cpu_s']:.1f} | {1e3 * b['wall_s']:.1f} "
              f"| {1e3 * b['cpu_s']:.1f} | {b['wall_s'] / t['wall_s']:.1f}x | {b['cpu_s'] / t['cpu_s']:.1f}x "
              f"| {1e3 * target_s:g} | {t['iterations']:g} / {b['iterations']:g} | {difference} |")


if __name__ == "__main__":
    main()
