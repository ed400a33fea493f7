"""Does a receding-horizon re-solve gain from the previous solve's curvature? SQP with a carried-over
BFGS matrix against today's restarted SLSQP, on the re-solves of the nominal flight.

    .venv/bin/python bench/carried_curvature.py [--repeats 3]

scipy's SLSQP takes no initial Hessian: every solve starts from the identity. The carried variant
gives it one by a change of variables, x = x0 + T z with T^T B T = I (T from the Cholesky factor of
B), so that SLSQP's identity in z is the matrix B in the node deviations x. B is the previous
solve's BFGS approximation of the Hessian of the Lagrangian: the damped (Powell) BFGS updates of
that solve's iterates, with its final KKT multipliers, starting from the B it was given, and
carried node for node: every plan's nodes sit evenly over its own energy span, so node i of the
new plan is at the same fraction of the span to go as node i of the old one (reading the old
matrix at the new energies instead leaves it singular: fewer old nodes lie in the shorter span).
The first solve (17 nodes from zero) starts from the identity, as SLSQP does. In z the
deviation box becomes a general constraint; it is left out (the node alpha limits, which imply it at
any feasible point, stay). Both variants evaluate the optimizer's own problem (taem_guidance.prediction.optimize's
private ``_RangeProblem``: the same predictor, exact gradients and constraints), from the same
resampled warm start, alternately in the same run. What counts: iterations and trajectory
evaluations (machine-independent), the wall time, and the same optimum (range within 1 ft).
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS (bench/optimizer_speed.py)

import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from _baseline import load_average  # noqa: E402
from _common import parse_repeats  # noqa: E402
from _solver_timing import _replan_states  # noqa: E402
from taem_guidance.prediction.optimize import (  # noqa: E402
    SLSQP_TOLERANCE, OptimizerOptions, _initial_deviations, _RangeProblem, optimize_case, optimize_range,
)
from taem_guidance.prediction.predict import NOMINAL_MODEL  # noqa: E402
from taem_guidance.prediction.profile import node_energies_ft  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402

NODES = 17
# Powell's damping keeps B positive definite where the secant condition would not (s^T y small).
POWELL_DAMPING = 0.2


def _damped_bfgs(b: np.ndarray, s: np.ndarray, y: np.ndarray) -> np.ndarray:
    bs = b @ s
    sbs = float(s @ bs)
    sy = float(s @ y)
    if sbs <= 0.0:
        return b
    theta = 1.0 if sy >= POWELL_DAMPING * sbs else (1.0 - POWELL_DAMPING) * sbs / (sbs - sy)
    r = theta * y + (1.0 - theta) * bs
    return b - np.outer(bs, bs) / sbs + np.outer(r, r) / float(s @ r)


def carried_solve(energy_ft: float, state: np.ndarray, final_energy_ft: float, x0: np.ndarray,
                  hessian: np.ndarray) -> tuple[np.ndarray, float, int, int, list[tuple[np.ndarray, np.ndarray]]]:
    """SLSQP in z (x = x0 + T z, T^T hessian T = I); (x, range ft, iterations, trajectories, the
    secant pairs (s, y) of its iterates: steps in x and changes of the Lagrangian's gradient with
    the final KKT multipliers)."""
    options = OptimizerOptions(node_count=NODES)
    nodes_ft = node_energies_ft(energy_ft, final_energy_ft, NODES)
    problem = _RangeProblem(energy_ft, state, final_energy_ft, nodes_ft, options, NOMINAL_MODEL, None, np.inf)
    t = np.linalg.inv(np.linalg.cholesky(hessian)).T
    iterates: list[tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]] = []

    def x_of(z: np.ndarray) -> np.ndarray:
        return x0 + t @ z

    def gradient(z: np.ndarray) -> np.ndarray:
        x = x_of(z)
        sample = problem.accept(x)
        if not iterates or not np.array_equal(iterates[-1][0], x):
            iterates.append((x, sample.objective_gradient, sample.constraint_jacobians))
        return t.T @ sample.objective_gradient

    # The optimizer's own constraints, read at x(z), their Jacobians by the chain rule.
    constraints = [{"type": c["type"], "fun": lambda z, c=c: c["fun"](x_of(z)),
                    "jac": lambda z, c=c: c["jac"](x_of(z)) @ t} for c in problem.scipy_constraints()]
    solution = minimize(lambda z: problem.sample(x_of(z)).objective, np.zeros(NODES), jac=gradient, method="SLSQP",
                        constraints=constraints, options={"maxiter": options.max_iterations, "ftol": SLSQP_TOLERANCE})
    x = x_of(solution.x)

    def lagrangian_gradient(objective_gradient, jacobians) -> np.ndarray:
        return objective_gradient - np.vstack(jacobians).T @ solution.multipliers

    pairs = [(x_b - x_a, lagrangian_gradient(g_b, j_b) - lagrangian_gradient(g_a, j_a))
             for (x_a, g_a, j_a), (x_b, g_b, j_b) in zip(iterates, iterates[1:])]
    final = problem.accept(x, interruptible=False)
    return x, float(final.trajectory.range_ft[-1, 0]), int(solution.nit), problem.trajectories, pairs


def _bfgs(start: np.ndarray, pairs: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    b = start
    for s, y in pairs:
        b = _damped_bfgs(b, s, y)
    return b


# How each carried variant makes the next solve's matrix from the one it gave and the secant pairs of that solve.
CARRIED = {
    "carried, accumulated over the chain": _bfgs,
    "carried, the previous solve's updates alone": lambda _, pairs: _bfgs(np.eye(NODES), pairs),
}


def main() -> None:
    repeats = parse_repeats(__doc__.split("\n\n")[0], 3, "times each chain of re-solves is flown, every way")
    before = load_average()
    case = FlightCase()
    initial_state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
    first = optimize_case(case, OptimizerOptions(node_count=NODES))
    states = _replan_states(case, first)
    # The first solve (from zero, identity): its iterates start every carried chain.
    _, _, _, _, first_pairs = carried_solve(case.initial_energy_ft, initial_state, case.final_energy_ft,
                                            np.zeros(NODES), np.eye(NODES))
    rows: dict[str, list[list]] = {"restarted": [[] for _ in states], **{name: [[] for _ in states] for name in CARRIED}}
    for repeat in range(repeats):
        restarted_previous = (first.node_energies_ft, first.deviations_deg)
        chains = {name: ((first.node_energies_ft, first.deviations_deg), make(np.eye(NODES), first_pairs))
                  for name, make in CARRIED.items()}
        for index, (energy_ft, state) in enumerate(states):
            started = time.perf_counter()
            result = optimize_range(energy_ft, state, case.final_energy_ft, OptimizerOptions(node_count=NODES),
                                    warm_start=restarted_previous)
            elapsed_s = time.perf_counter() - started
            restarted_previous = (result.node_energies_ft, result.deviations_deg)
            if repeat == 0:
                rows["restarted"][index] += [result.iterations, result.evaluations, result.range_ft]
            rows["restarted"][index].append(elapsed_s)
            nodes_ft = node_energies_ft(energy_ft, case.final_energy_ft, NODES)
            for name, make in CARRIED.items():
                previous, hessian = chains[name]
                started = time.perf_counter()
                x, range_ft, iterations, evaluations, pairs = carried_solve(
                    energy_ft, state, case.final_energy_ft, _initial_deviations(nodes_ft, previous), hessian)
                elapsed_s = time.perf_counter() - started
                chains[name] = ((nodes_ft, x), make(hessian, pairs))
                if repeat == 0:
                    rows[name][index] += [iterations, evaluations, range_ft]
                rows[name][index].append(elapsed_s)
    print(f"# Carried-over curvature against restarted SLSQP ({len(states)} warm re-solves of the nominal flight, "
          f"{NODES} nodes, {repeats} repeats; {before} before, {load_average()} after)\n")
    names = list(rows)
    print("| re-solve | " + " | ".join(f"{name}: iterations / trajectories" for name in names)
          + " | " + " | ".join(f"range {name} - restarted ft" for name in names[1:]) + " |")
    print("|---" * (2 * len(names)) + "|")
    for index in range(len(states)):
        cells = [f"{rows[name][index][0]} / {rows[name][index][1]}" for name in names]
        cells += [f"{rows[name][index][2] - rows['restarted'][index][2]:+.2f}" for name in names[1:]]
        print(f"| {index + 1} | " + " | ".join(cells) + " |")
    print()
    print("| variant | iterations (median) | trajectories (median) | wall ms (median of every re-solve and repeat) "
          "| wall time / restarted |")
    print("|---|---|---|---|---|")
    restarted_ms = 1e3 * statistics.median(t for row in rows["restarted"] for t in row[3:])
    for name, table in rows.items():
        wall_ms = 1e3 * statistics.median(t for row in table for t in row[3:])
        print(f"| {name} | {statistics.median(r[0] for r in table):g} | {statistics.median(r[1] for r in table):g} "
              f"| {wall_ms:.1f} | {wall_ms / restarted_ms:.2f} |")


if __name__ == "__main__":
    main()
