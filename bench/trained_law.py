"""Trained fallback laws: range on cases not in the training set, against max L/D and the optimum.

(bench/command_time.py times one command of each law.)

1. Held-out initial states (flights of config/dispersions.yaml after the training flights, the
   seed of the law's training record), flown by the onboard predictor: range gain over max L/D
   of each law file given (default: the polynomial law and the shipped neural law) and of the CDPQEG law,
   and the share of the 17-node optimum's gain over max L/D of the same case that each keeps.
2. The nominal case and the same flights in the dispersed truth (``taem_sim.truth``: winds,
   aerodynamic and density errors, the alpha lag and rate limit of the file), max L/D against each
   law (the law never sees the dispersions, only the states), and each law's share of the
   PERFECT-KNOWLEDGE gain of the same flight (``campaign.reference.perfect_knowledge``: the 17-node
   optimum of the interface-energy problem optimized on the dispersed truth, flown open loop on it).

``--figure PNG`` also plots the shipped law's alpha against the 17-node optimal profile on the
nominal case.
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.campaign.reference import perfect_knowledge  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402
from taem_guidance.guidance import PARAMETER_DEFAULTS, GuidanceSettings  # noqa: E402
from taem_guidance.laws.offline import fly, fly_law  # noqa: E402
from taem_guidance.laws.trained_law import TrainedLaw, load_law  # noqa: E402
from taem_guidance.prediction.optimize import optimize_case  # noqa: E402
from taem_sim.aero import max_ld_alpha_deg  # noqa: E402
from taem_sim.case import FlightCase  # noqa: E402
from taem_sim.dispersions import Dispersions  # noqa: E402
from taem_sim.dynamics import altitude_from_energy_ft, flight_condition  # noqa: E402
from taem_sim.truth import TruthVehicle, fly as fly_truth, max_ld_law  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "config" / "trained_law.json"
LAWS = (ROOT / "config" / "trained_law_polynomial.json", SHIPPED)
DISPERSIONS = ROOT / "config" / "dispersions.yaml"


def truth_range_ft(case: FlightCase, dispersions, law: TrainedLaw | None) -> float:
    vehicle = TruthVehicle(case, dispersions)
    if law is None:
        return fly_truth(vehicle, max_ld_law).range_ft
    return fly_truth(vehicle, lambda s: law.alpha_deg(s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft)).range_ft


def percentiles(values: list[float]) -> str:
    p = np.percentile(values, [5, 50, 95])
    return f"{np.mean(values):+.2f} | {p[0]:+.2f} | {p[1]:+.2f} | {p[2]:+.2f}"


def figure(law: TrainedLaw, label: str, out: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    case = FlightCase()
    plan = optimize_case(case)
    optimal = fly(case, "optimal")
    trained = fly_law(law, case)
    max_ld = fly(case, "max-ld")
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for trajectory, name in ((max_ld, "max L/D"), (optimal, "17-node optimum"), (trained, label)):
        energy = trajectory.energy_height_ft
        velocity = trajectory.velocity_fps[:, 0]
        altitude = altitude_from_energy_ft(energy, velocity)
        mach = flight_condition(velocity, altitude)[0]
        if trajectory is trained:
            alpha = np.array([law.alpha_deg(v, g, h) for v, g, h in
                              zip(velocity, trajectory.flight_path_angle_rad[:, 0], altitude)])
        elif trajectory is optimal:
            alpha = max_ld_alpha_deg(mach) + np.interp(energy, plan.node_energies_ft, plan.deviations_deg)
        else:
            alpha = max_ld_alpha_deg(mach)
        axes[0].plot(energy / 1000.0, alpha, label=f"{name} (range {trajectory.range_ft[-1, 0]:,.0f} ft)")
        axes[1].plot(energy / 1000.0, altitude / 1000.0, label=name)
    axes[0].set_ylabel("alpha, deg")
    axes[0].legend()
    axes[1].set_ylabel("altitude, kft")
    axes[1].set_xlabel("energy height, kft")
    axes[0].invert_xaxis()
    axes[0].set_title("Nominal case: trained feedback law against the 17-node optimal profile")
    for axis in axes:
        axis.grid(True, alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--laws", type=Path, nargs="+", default=list(LAWS), help="law files to compare")
    parser.add_argument("--held-out", type=int, default=20, help="held-out flights")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here (markdown)")
    parser.add_argument("--figure", type=Path, default=None, help="PNG of the shipped law's alpha vs the optimum")
    args = parser.parse_args()
    shipped = load_law(SHIPPED)
    laws = [(f"{law.form.label} {law.size} ({path.name})", law) for path, law in
            ((path, load_law(path)) for path in args.laws)]
    lines = []

    record = shipped.training
    seed = int(record.get("seed", 0))
    first = int(record.get("training_cases", 0))
    spec = DispersionSpec.load(DISPERSIONS)
    draws = [spec.draw(seed, first + i) for i in range(args.held_out)]
    cases = [FlightCase()] + [d.case for d in draws]
    gains = {name: [] for name in ["cdpqeg", "optimum"] + [n for n, _ in laws]}
    shares = {name: [] for name, _ in laws}
    for case in cases:
        max_ld = fly(case, "max-ld").range_ft[-1, 0]
        optimum = optimize_case(case)
        optimum_gain = 100.0 * (optimum.range_ft / max_ld - 1.0)
        gains["optimum"].append(optimum_gain)
        gains["cdpqeg"].append(100.0 * (fly(case, "cdpqeg").range_ft[-1, 0] / max_ld - 1.0))
        for name, law in laws:
            gain = 100.0 * (fly_law(law, case).range_ft[-1, 0] / max_ld - 1.0)
            gains[name].append(gain)
            shares[name].append(100.0 * gain / optimum_gain)
    lines += [f"Predictor (nominal model), nominal case and {args.held_out} held-out initial states "
              f"(flights {first}..{first + args.held_out - 1} of {DISPERSIONS.name}, seed {seed}); gain over max L/D "
              "of the same case, %:", "",
              "| law | nominal | held-out mean | p5 | p50 | p95 | share of the 17-node gain: nominal | held-out mean "
              "| held-out min |", "|---|---|---|---|---|---|---|---|---|"]
    for name in gains:
        row = f"| {name} | {gains[name][0]:+.2f} | {percentiles(gains[name][1:])} |"
        if name in shares:
            row += f" {shares[name][0]:.0f} % | {np.mean(shares[name][1:]):.0f} % | {np.min(shares[name][1:]):.0f} % |"
        else:
            row += " | | |"
        lines.append(row)
    lines.append("")

    # PERFECT KNOWLEDGE reference (campaign.reference): the 17-node optimum of the thesis's problem
    # (interface energy only) optimized on each dispersed truth and flown open loop on it.
    energy_mode = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, "interface_mode": "energy"})
    truth = {name: [] for name, _ in laws}
    perfect = []
    for case, dispersions in [(FlightCase(), Dispersions())] + [(d.case, d.dispersions) for d in draws]:
        max_ld = truth_range_ft(case, dispersions, None)
        perfect.append(perfect_knowledge(case, dispersions, energy_mode, max_ld_ft=max_ld).gain_pct)
        for name, law in laws:
            truth[name].append(100.0 * (truth_range_ft(case, dispersions, law) / max_ld - 1.0))
    perfect = np.array(perfect)
    known = np.isfinite(perfect[1:])
    lines += [f"Truth simulator, nominal and with all dispersions of {DISPERSIONS.name} (the same {args.held_out} "
              "held-out flights), gain over max L/D in the same truth, %, and its share of the PERFECT-KNOWLEDGE "
              "gain of the same flight (17 nodes optimized on the dispersed truth, interface energy only, flown "
              f"open loop on it; {int(known.sum())} of {known.size} flights reach the interface so):", "",
              "| law | nominal gain | nominal share | dispersed mean | p5 | p50 | p95 | share of the mean gain "
              "| per-flight share p50 | per-flight share min |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, values in list(truth.items()) + [("perfect knowledge", list(perfect))]:
        values = np.array(values)
        held_out = values[1:][known]
        per_flight = 100.0 * held_out / perfect[1:][known]
        lines.append(f"| {name} | {values[0]:+.2f} | {100.0 * values[0] / perfect[0]:.0f} % | {percentiles(held_out)} "
                     f"| {100.0 * held_out.mean() / perfect[1:][known].mean():.0f} % | {np.median(per_flight):.0f} % "
                     f"| {per_flight.min():.0f} % |")
    publish("\n".join(lines) + "\n", args.out)
    if args.figure is not None:
        figure(shipped, f"trained {shipped.form.label}", args.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
