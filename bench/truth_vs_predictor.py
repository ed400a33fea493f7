"""Truth vehicle (time, RK4, alpha held per step) against the energy-height predictor, and what
each dispersion does to the max-L/D flight. Prints two tables; the numbers quoted for the
simulator come from here.

    .venv/bin/python bench/truth_vs_predictor.py
"""

import time

from taem_guidance.laws.offline import fly as predict
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import TruthVehicle, fly

STEPS_S = (0.2, 0.1, 0.05, 0.02, 0.01)
DISPERSIONS = {
    "none": Dispersions(),
    "headwind 50 ft/s": Dispersions(tailwind_fps=-50.0),
    "headwind shear -0.001 1/s": Dispersions(tailwind_shear_per_s=-0.001),
    "lift -5 %": Dispersions(lift_scale=0.95),
    "drag +5 %": Dispersions(drag_scale=1.05),
    "density -10 %": Dispersions(density_scale=0.9),
    "alpha lag 0.5 s": Dispersions(alpha_time_constant_s=0.5),
    "alpha rate 1 deg/s": Dispersions(alpha_rate_limit_deg_s=1.0),
    "wind noise 30 ft/s, seed 1": Dispersions(wind_noise_sigma_fps=30.0, seed=1),
}


def main() -> None:
    case = FlightCase()
    fly(TruthVehicle(case))  # compile
    predicted = predict(case, "max-ld").final()
    print(f"max L/D, nominal case; predictor (energy RK4, 500 ft steps): {predicted['range_ft']:.1f} ft, "
          f"{predicted['time_s']:.3f} s")
    print(f"{'step s':>7} {'range ft':>12} {'d range ft':>11} {'rel':>9} {'time s':>9} {'d time s':>9} "
          f"{'d V ft/s':>9} {'d h ft':>8} {'wall s':>7}")
    for step_s in STEPS_S:
        started = time.perf_counter()
        final = fly(TruthVehicle(case, step_s=step_s))
        wall_s = time.perf_counter() - started
        d_range = final.range_ft - predicted["range_ft"]
        print(f"{step_s:7.2f} {final.range_ft:12.1f} {d_range:11.2f} {d_range / predicted['range_ft']:9.1e} "
              f"{final.time_s:9.3f} {final.time_s - predicted['time_s']:9.4f} "
              f"{final.velocity_fps - predicted['velocity_fps']:9.4f} "
              f"{final.altitude_ft - predicted['altitude_ft']:8.3f} {wall_s:7.3f}")
    print()
    print("dispersed truth, max L/D commanded every 0.05 s step")
    print(f"{'dispersion':>28} {'range ft':>12} {'vs none %':>10} {'time s':>9}")
    nominal = None
    for name, dispersions in DISPERSIONS.items():
        final = fly(TruthVehicle(case, dispersions))
        nominal = nominal or final.range_ft
        print(f"{name:>28} {final.range_ft:12.1f} {100 * (final.range_ft / nominal - 1):10.2f} {final.time_s:9.2f}")


if __name__ == "__main__":
    main()
