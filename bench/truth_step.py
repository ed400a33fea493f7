"""The truth's RK4 step and the thesis atmosphere it calls at every stage, timed in compiled loops.

    .venv/bin/python bench/truth_step.py [--out bench/results/truth_step.md]

1. the thesis atmosphere at one altitude (a float) from compiled code: the array form
   ``piecewise_thermal``, which evaluates both branches of every layer, against
   ``piecewise_thermal_scalar`` (its layer's branch alone, equal to the bit), over 200,000
   altitudes from -1,000 to 160,000 ft; both are checked equal there;
2. one truth step (``truth._step_with_air_data``: RK4 and the new state's air data, the dispersed
   nominal vehicle in the thesis atmosphere) in a compiled loop of 10,000 steps, and called from
   Python, which a flight does 16,000 times.

Median of 5 runs, ns or us a call.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

from _common import publish
from taem_sim.atmosphere import piecewise_thermal, piecewise_thermal_scalar
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import TruthVehicle, _step_with_air_data

RUNS = 5
STEPS = 10_000


@njit(cache=True)
def _atmosphere_loop(altitudes_ft, scalar_form):
    total = 0.0
    for altitude_ft in altitudes_ft:
        if scalar_form:
            density, sound_speed, _ = piecewise_thermal_scalar(altitude_ft)
        else:
            density, sound_speed, _ = piecewise_thermal(altitude_ft)
        total += density + sound_speed
    return total


@njit(cache=True)
def _steps_loop(steps, v, g, h, r, psi, y, alpha, command, bank, dt, vehicle):
    total = 0.0
    for _ in range(steps):
        total += _step_with_air_data(v, g, h, r, psi, y, alpha, command, bank, dt, *vehicle)[0]
    return total


def _median_s(call) -> float:
    call()
    times = []
    for _ in range(RUNS):
        started = time.perf_counter()
        call()
        times.append(time.perf_counter() - started)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args()
    altitudes = np.random.default_rng(0).uniform(-1000.0, 160000.0, 200_000)
    equal = all(np.array_equal(a, np.array([piecewise_thermal_scalar(float(h))[k] for h in altitudes[:2000]]))
                for k, a in enumerate(piecewise_thermal(altitudes[:2000])))
    array_ns = 1e9 * _median_s(lambda: _atmosphere_loop(altitudes, False)) / altitudes.size
    scalar_ns = 1e9 * _median_s(lambda: _atmosphere_loop(altitudes, True)) / altitudes.size
    vehicle = TruthVehicle(FlightCase(), Dispersions())
    s = vehicle.state
    state = (s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft, s.range_ft, s.heading_rad, s.crossrange_ft,
             s.alpha_deg, s.alpha_deg, 0.0, vehicle.step_s)
    loop_us = 1e6 * _median_s(lambda: _steps_loop(STEPS, *state, vehicle._vehicle)) / STEPS
    python_us = 1e6 * _median_s(lambda: [_step_with_air_data(*state, *vehicle._vehicle) for _ in range(STEPS)]) / STEPS
    lines = ["The truth's step and its atmosphere, compiled (`bench/truth_step.py`)", "",
             "| call | time |", "|---|---|",
             f"| thesis atmosphere at one altitude, array form (piecewise_thermal) | {array_ns:.0f} ns |",
             f"| the same, scalar form (piecewise_thermal_scalar) | {scalar_ns:.0f} ns |",
             f"| one truth step (RK4 and air data), in a compiled loop | {loop_us:.2f} us |",
             f"| one truth step, called from Python | {python_us:.2f} us |", "",
             f"array and scalar forms equal to the bit at 2,000 of the altitudes: {'yes' if equal else 'NO'}", ""]
    publish("\n".join(lines), args.out)
    return 0 if equal else 1


if __name__ == "__main__":
    sys.exit(main())
