"""The timed units of bench/predictor_kernel.py and bench/optimizer_speed.py (a private module).

Written against the API both today's tree and the baseline (bench/_baseline.py) have, so that
the same code times both: ``python -c`` imports this file with either tree first on sys.path
and prints ``measure()`` as JSON. Wall time (perf_counter) and the thread's CPU time
(thread_time) of every repeat: on a shared machine the CPU time says what the code costs, the
wall time what a caller waits.
"""

import json
import statistics
import sys
import time

import numpy as np

try:
    from taem_guidance.prediction.optimize import OptimizerOptions, optimize_case, optimize_range
    from taem_guidance.prediction.predict import predict_profile
    from taem_guidance.prediction.profile import node_energies_ft
except ImportError:  # a baseline tree from before the prediction/ subpackage
    from taem_guidance.optimize import OptimizerOptions, optimize_case, optimize_range
    from taem_guidance.predict import predict_profile
    from taem_guidance.profile import node_energies_ft
from taem_sim.case import FlightCase

# The guidance node's replan period (s of flight): the receding-horizon re-solves start there.
REPLAN_PERIOD_S = 60.0
# A profile that exercises every node of the kernel's batch (the optimizer's perturbations are tiny).
BATCH_SEED = 3


def _timed(run, repeats: int) -> dict:
    run()  # warm-up: the first call in a process loads the compiled code
    wall, cpu = [], []
    for _ in range(repeats):
        started_wall, started_cpu = time.perf_counter(), time.thread_time()
        run()
        wall.append(time.perf_counter() - started_wall)
        cpu.append(time.thread_time() - started_cpu)
    return {"wall_s": statistics.median(wall), "cpu_s": statistics.median(cpu), "min_wall_s": min(wall)}


def kernel(repeats: int) -> dict:
    """One nominal trajectory (17-node grid, max L/D) and a batch of 18 profiles; their states."""
    case = FlightCase()
    state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
    nodes = node_energies_ft(case.initial_energy_ft, case.final_energy_ft, 17)
    batch = np.random.default_rng(BATCH_SEED).uniform(-2.0, 2.0, (18, 17))
    batch[0] = 0.0

    def fly(deviations):
        return predict_profile(case.initial_energy_ft, case.final_energy_ft, state, nodes, deviations)

    flown = fly(batch)
    return {"one": _timed(lambda: fly(batch[:1]), 20 * repeats), "eighteen": _timed(lambda: fly(batch), 4 * repeats),
            "steps": int(flown.energy_height_ft.size - 1),
            "states": np.stack([flown.velocity_fps, flown.flight_path_angle_rad, flown.range_ft,
                                flown.time_s]).tolist()}


def _replan_states(case: FlightCase, plan) -> list[tuple[float, np.ndarray]]:
    """(energy, state) where the nominal flight of ``plan`` re-plans: every REPLAN_PERIOD_S of its time."""
    flown = predict_profile(case.initial_energy_ft, case.final_energy_ft,
                            np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0]),
                            plan.node_energies_ft, plan.deviations_deg)
    time_s = flown.time_s[:, 0]
    states = []
    for replan_s in np.arange(REPLAN_PERIOD_S, time_s[-1] - REPLAN_PERIOD_S / 2, REPLAN_PERIOD_S):
        k = int(np.argmin(np.abs(time_s - replan_s)))
        states.append((float(flown.energy_height_ft[k]), np.array([
            flown.velocity_fps[k, 0], flown.flight_path_angle_rad[k, 0], flown.range_ft[k, 0], time_s[k]])))
    return states


def solves(repeats: int) -> dict:
    """17 and 65 nodes from zero, and the receding-horizon re-solves of the nominal flight (17 nodes,
    each warm-started from the plan before it): times, ranges, iterations."""
    case = FlightCase()
    out = {}
    for node_count in (17, 65):
        options = OptimizerOptions(node_count=node_count)
        results = []
        out[f"zero_{node_count}"] = _timed(lambda: results.append(optimize_case(case, options)), repeats)
        out[f"zero_{node_count}"].update(range_ft=results[-1].range_ft, iterations=results[-1].iterations,
                                         converged=bool(results[-1].converged))
    first = optimize_case(case, OptimizerOptions(node_count=17))
    states = _replan_states(case, first)
    wall, cpu, iterations, ranges = [], [], [], []
    for _ in range(repeats):
        previous = first
        for energy_ft, state in states:
            started_wall, started_cpu = time.perf_counter(), time.thread_time()
            result = optimize_range(energy_ft, state, case.final_energy_ft, OptimizerOptions(node_count=17),
                                    warm_start=(previous.node_energies_ft, previous.deviations_deg))
            wall.append(time.perf_counter() - started_wall)
            cpu.append(time.thread_time() - started_cpu)
            iterations.append(result.iterations)
            ranges.append(result.range_ft)
            previous = result
    out["warm_resolve"] = {"wall_s": statistics.median(wall), "cpu_s": statistics.median(cpu),
                           "min_wall_s": min(wall), "iterations": statistics.median(iterations),
                           "resolves": len(states), "ranges_ft": ranges[:len(states)]}
    return out


def measure(what: str, repeats: int) -> dict:
    return kernel(repeats) if what == "kernel" else solves(repeats)


if __name__ == "__main__":
    print(json.dumps(measure(sys.argv[1], int(sys.argv[2]))))
