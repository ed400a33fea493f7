"""The timed units of bench/command_time.py (a private module): one guidance command per law.

Written against the API both today's tree and the baseline (bench/_baseline.py) have, so that the
same code times both: run with either tree first on sys.path, it prints one JSON line. For each
law, ``GuidanceCore.command_for`` (the guidance node's per-command path: plan checks, the law, the
limits) at one state, the median over RUNS of the mean of CALLS calls, wall and thread CPU time;
and the commands at CHECK_STATES states, so that the two trees' commands can be compared.

    python _command_timing.py POLYNOMIAL_LAW NEURAL_LAW
"""

import json
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

from taem_guidance.guidance.delayed_worker import DelayedSolveWorker
from taem_guidance.guidance import PARAMETER_DEFAULTS, GuidanceCore, GuidanceSettings, VehicleSample, run_solver
from taem_sim.case import FlightCase
from taem_sim.constants import GRAVITY_FPS2
from taem_sim.stamps import stamp_ns

CALLS = 2000
RUNS = 7
CHECK_STATES = 64
# The check states scatter about the plan's prediction by up to these (inside its envelope).
VELOCITY_SCATTER_FPS = 40.0
GAMMA_SCATTER_RAD = 0.04
SEED = 5


def _core(fallback_law: str, law_file: str = "") -> GuidanceCore:
    settings = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, "fallback_law": fallback_law,
                                                 "trained_law_file": law_file})
    core = GuidanceCore(settings, worker=DelayedSolveWorker(run_solver, latency_s=0.0))
    core.warm_up()
    return core


def _timed(call) -> dict:
    call()
    wall, cpu = [], []
    for _ in range(RUNS):
        started_wall, started_cpu = time.perf_counter(), time.thread_time()
        for _ in range(CALLS):
            call()
        wall.append((time.perf_counter() - started_wall) / CALLS)
        cpu.append((time.thread_time() - started_cpu) / CALLS)
    return {"wall_s": statistics.median(wall), "cpu_s": statistics.median(cpu)}


def _states(plan_core: GuidanceCore) -> list[VehicleSample]:
    """States about the plan's prediction (the plan commands at all of them), the first on it."""
    prediction = plan_core.plan.prediction
    rng = np.random.default_rng(SEED)
    indices = rng.integers(1, prediction.energy_ft.size - 1, CHECK_STATES)
    states = []
    for k, i in enumerate(indices):
        energy, velocity, gamma = prediction.energy_ft[i], prediction.velocity_fps[i], prediction.flight_path_angle_rad[i]
        if k:
            velocity += rng.uniform(-VELOCITY_SCATTER_FPS, VELOCITY_SCATTER_FPS)
            gamma += rng.uniform(-GAMMA_SCATTER_RAD, GAMMA_SCATTER_RAD)
        altitude = energy - velocity**2 / (2.0 * GRAVITY_FPS2)
        states.append(VehicleSample(stamp_ns(10.0), float(velocity), float(gamma), float(altitude), 0.0, 10.0))
    return states


def measure(polynomial_law: str, neural_law: str) -> dict:
    case = FlightCase()
    start = VehicleSample(0, case.velocity_fps, case.flight_path_angle_rad, case.altitude_ft, 0.0, 0.0)
    plan_core = _core("max_ld")
    plan_core.on_state(start, 0.0)                                  # requests the solve (0 s latency)
    plan_core.on_state(replace(start, stamp_ns=stamp_ns(0.1)), 0.1)  # accepts its plan
    if plan_core.plan is None:
        raise RuntimeError("no plan was accepted from the nominal start")
    states = _states(plan_core)
    cores = {"max_ld": _core("max_ld"), "cdpqeg": _core("cdpqeg"),
             "polynomial": _core("trained", polynomial_law), "neural": _core("trained", neural_law)}
    out = {}
    for name, core in cores.items():
        out[name] = {**_timed(lambda: core.command_for(states[0], states[0].stamp_ns, True)),
                     "commands_deg": [core.command_for(s, s.stamp_ns, True).alpha_deg for s in states]}
    commands = [plan_core.command_for(s, s.stamp_ns, True) for s in states]
    if any(command.plan_id == 0 for command in commands):
        raise RuntimeError("a check state is outside the plan's envelope")
    out["plan"] = {**_timed(lambda: plan_core.command_for(states[0], states[0].stamp_ns, True)),
                   "commands_deg": [command.alpha_deg for command in commands]}
    return out


if __name__ == "__main__":
    print(json.dumps(measure(*sys.argv[1:3])))
