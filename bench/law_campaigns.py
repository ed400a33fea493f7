"""Each law alone and the receding horizon, on the nominal case and in the same small campaign.

    .venv/bin/python bench/law_campaigns.py [--flights 32] [--seed 1] [--out DIR] [--table FILE]

Controllers (``taem campaign run --controller``): max L/D, CDPQEG, the polynomial and the neural
trained law (config/trained_law_polynomial.json, config/trained_law.json) each flying alone, and the
guidance (receding horizon) with the max-L/D and with the trained fallback. Each flies the nominal
case (no dispersion) and a campaign of config/dispersions.yaml (seed 1 by default: the laws were
trained on initial states of seed 0's flights 0-11, so none of these is in the training set), on a
2-worker LocalCluster, with the in-process closed loop of ``taem campaign`` (the truth simulator in
lockstep). Gains over max L/D flown on the same truth. Prints one markdown row per controller.
"""

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.campaign.flight import fly_closed_loop, max_ld_range_ft  # noqa: E402
from taem_guidance.campaign.report import clopper_pearson  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, read_results, run_campaign  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402
from taem_sim.dispersions import Dispersions  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
NEURAL = str(REPO / "config" / "trained_law.json")
POLYNOMIAL = str(REPO / "config" / "trained_law_polynomial.json")
# label: (controller, guidance parameters)
CONTROLLERS = {
    "max L/D alone": ("max_ld", {}),
    "CDPQEG alone (lambda_CL -0.05 1/s)": ("cdpqeg", {}),
    "trained polynomial (degree 2) alone": ("trained", {"trained_law_file": POLYNOMIAL}),
    "trained neural (4 tanh) alone": ("trained", {"trained_law_file": NEURAL}),
    "receding horizon, max-L/D fallback": ("guidance", {"fallback_law": "max_ld"}),
    "receding horizon, trained neural fallback": ("guidance", {"fallback_law": "trained", "trained_law_file": NEURAL}),
}


def nominal_gain_pct(spec: DispersionSpec, settings: CampaignSettings) -> float:
    loop = settings.loop_settings(spec)
    flown = fly_closed_loop(spec.case, Dispersions(), loop).range_ft
    return 100.0 * (flown / max_ld_range_ft(spec.case, Dispersions(), loop.step_s) - 1.0)


def row(label: str, nominal_pct: float, out: Path) -> str:
    table = read_results(out).to_pydict()
    n, succeeded = len(table["flight"]), int(sum(table["success"]))
    gain = np.array([g for g, ok in zip(table["gain_pct"], table["success"]) if ok], dtype=float)
    low, high = clopper_pearson(succeeded, n)
    p5, p50, p95 = np.percentile(gain, [5, 50, 95]) if gain.size else (np.nan,) * 3
    on_plan = 100.0 * np.median(table["time_on_plan_fraction"])
    return (f"| {label} | {nominal_pct:+.2f} % | {succeeded}/{n} [{100 * low:.0f}, {100 * high:.0f}] % "
            f"| {np.mean(gain):+.2f} % | {p5:+.2f} / {p50:+.2f} / {p95:+.2f} % | {gain.min():+.2f} % "
            f"| {on_plan:.1f} % |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=32)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="folder for the campaigns (default: a temporary one)")
    parser.add_argument("--table", type=Path, default=None, help="also write the table here (markdown)")
    args = parser.parse_args()
    spec = DispersionSpec.load(REPO / "config" / "dispersions.yaml")
    base = args.out or Path(tempfile.mkdtemp(prefix="taem-law-campaigns-"))
    lines = [f"| controller | nominal gain | {args.flights} flights of config/dispersions.yaml, seed {args.seed}: "
             "reached interface (95 % CI) | gain mean | gain p5 / p50 / p95 | gain min | time on plan p50 |",
             "|---|---|---|---|---|---|---|"]
    for index, (label, (controller, parameters)) in enumerate(CONTROLLERS.items()):
        settings = CampaignSettings(flights=args.flights, seed=args.seed, guidance_parameters=parameters,
                                    controller=controller)
        out = base / f"controller_{index}"
        run_campaign(spec, settings, out, workers=2)
        lines.append(row(label, nominal_gain_pct(spec, settings), out))
        print(lines[-1], flush=True)
    publish("\n".join(lines) + "\n", args.table)


if __name__ == "__main__":
    main()
