"""What the interface-state misses follow: correlations of the final velocity error with each
dispersion drawn and with each error of the guidance's final estimates, over one campaign.

    .venv/bin/python bench/interface_misses.py [--flights 100] [--seed 7] [--out DIR] [--md FILE]
    .venv/bin/python bench/interface_misses.py --campaign DIR [--md FILE]

Flies the documented dispersion set (config/dispersions.yaml, guidance defaults, no
perfect-knowledge reference) on a 2-worker LocalCluster, or reads the campaign already flown in
``--campaign DIR``, then prints which way the misses of the interface box went (high and slow, or
low and fast), the wind-profile noise of the missing flights against all, and, for each column,
Pearson's r of the signed final velocity error dV with the signed column and of |dV| with
|column|. At the interface energy the altitude error is -V/g times dV, so dV tells the whole miss.
"""

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, read_results, run_campaign  # noqa: E402
from taem_guidance.campaign.spec import QUANTITY_KEYS, DispersionSpec  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
ESTIMATE_ERRORS = ("lift_scale_estimate_error", "drag_scale_estimate_error", "density_scale_estimate_error",
                   "tailwind_estimate_error_fps")


def correlation(x: np.ndarray, y: np.ndarray) -> float:
    """Pearson's r; NaN when either does not vary (a fixed dispersion)."""
    if np.ptp(x) == 0.0 or np.ptp(y) == 0.0:
        return float("nan")
    return float(np.corrcoef(x, y)[0, 1])


def table(results: dict, source: str) -> str:
    ok = np.array(results["success"], dtype=bool)
    dv = np.array(results["final_velocity_error_fps"], dtype=float)[ok]
    dh = np.array(results["final_altitude_error_ft"], dtype=float)[ok]
    missed = (np.abs(dv) > 30.0) | (np.abs(dh) > 500.0)
    high_slow = int(np.sum(missed & ((dh > 500.0) | (dv < -30.0))))
    noise = np.array(results["wind_noise_sigma_fps"], dtype=float)[ok]
    lines = [f"Interface misses of {len(results['success'])} flights, {source}: {int(ok.sum())} reached the "
             f"interface, {int(ok.sum() - missed.sum())} within 500 ft and 30 ft/s; |dV| p50 "
             f"{np.median(np.abs(dv)):.1f}, p95 {np.percentile(np.abs(dv), 95):.1f} ft/s", "",
             f"The {int(missed.sum())} misses: {high_slow} high and slow, {int(missed.sum()) - high_slow} low and "
             "fast; their wind-profile noise sigma p50 "
             + (f"{np.median(noise[missed]):.1f} ft/s" if missed.any() else "-")
             + f" (all flights {np.median(noise):.1f} ft/s)", "",
             "| column | p50 / p95 of its absolute value | r(dV, column) | r(abs dV, abs column) |", "|---|---|---|---|"]
    for name in (*QUANTITY_KEYS, *ESTIMATE_ERRORS):
        x = np.array(results[name], dtype=float)[ok]
        lines.append(f"| {name} | {np.median(np.abs(x)):.4g} / {np.percentile(np.abs(x), 95):.4g} "
                     f"| {correlation(x, dv):+.2f} | {correlation(np.abs(x), np.abs(dv)):+.2f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=100)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=None, help="campaign folder (default: a temporary one)")
    parser.add_argument("--campaign", type=Path, default=None, help="read this campaign's folder instead of flying")
    parser.add_argument("--md", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    if args.flights < 3:
        parser.error(f"--flights must be >= 3 for a correlation, got {args.flights}")
    if args.campaign is not None:
        try:
            results = read_results(args.campaign).to_pydict()
        except (OSError, ValueError) as error:
            parser.error(f"--campaign {args.campaign}: {error}")
        publish(table(results, f"the campaign in {args.campaign}"), args.md)
        return
    out = args.out or Path(tempfile.mkdtemp(prefix="taem-misses-")) / "campaign"
    spec = DispersionSpec.load(REPO / "config" / "dispersions.yaml")
    run_campaign(spec, CampaignSettings(flights=args.flights, seed=args.seed, reference_sample=0), out, workers=2)
    publish(table(read_results(out).to_pydict(), f"config/dispersions.yaml, seed {args.seed}, guidance defaults"),
            args.md)


if __name__ == "__main__":
    main()
