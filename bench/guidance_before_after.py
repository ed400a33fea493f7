"""The same campaign flown with the thesis's guidance decisions and with today's defaults.

    .venv/bin/python bench/guidance_before_after.py [--flights 16] [--seed 0] [--out DIR]

"before": interface_mode energy, plans flown open loop (tracking_frequency_rad_s 0), the 0.05 rad
flight-path-angle envelope; "after": the guidance node's defaults (state mode, gamma in -15 +- 5 deg at the
interface, tracking, 0.1 rad).
Both fly config/dispersions.yaml, flight i drawn from (seed, i), on a 2-worker LocalCluster.
Prints one markdown row per variant: success with its Clopper-Pearson interval, gain percentiles
over max-L/D on the same truth, time on a plan, and the interface errors.
"""

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from taem_guidance.campaign.report import clopper_pearson  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, read_results, run_campaign  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
VARIANTS = {
    "thesis decisions: energy mode, plans open loop, 0.05 rad envelope":
        {"interface_mode": "energy", "tracking_frequency_rad_s": 0.0, "plan_envelope_flight_path_angle_rad": 0.05},
    "today's defaults: state mode, gamma -15 +- 5 deg, tracking, 0.1 rad envelope": {},
}


def row(label: str, out: Path) -> str:
    table = read_results(out).to_pydict()
    gain, n = np.array(table["gain_pct"]), len(table["flight"])
    succeeded = int(sum(table["success"]))
    low, high = clopper_pearson(succeeded, n)
    dh, dv = np.abs(table["final_altitude_error_ft"]), np.abs(table["final_velocity_error_fps"])
    p5, p50, p95 = np.percentile(gain, [5, 50, 95])
    return (f"| {label} | {succeeded}/{n} [{100 * low:.1f}, {100 * high:.1f}] % | {p5:+.2f} / {p50:+.2f} / {p95:+.2f} % "
            f"| {100 * np.median(table['time_on_plan_fraction']):.1f} % | {int(np.sum((dh <= 500) & (dv <= 30)))}/{n} "
            f"| {np.median(dh):,.0f} / {dh.max():,.0f} ft | {np.median(dv):.1f} / {dv.max():.1f} ft/s |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="folder for the two campaigns (default: a temporary one)")
    args = parser.parse_args()
    spec = DispersionSpec.load(REPO / "config" / "dispersions.yaml")
    base = args.out or Path(tempfile.mkdtemp(prefix="taem-before-after-"))
    lines = [f"| {args.flights} flights, config/dispersions.yaml, seed {args.seed} | reached interface (95 % CI) "
             "| gain p5 / p50 / p95 | time on plan p50 | within 500 ft and 30 ft/s of the interface "
             "| abs dh p50 / max | abs dV p50 / max |", "|---|---|---|---|---|---|---|"]
    for index, (label, parameters) in enumerate(VARIANTS.items()):
        out = base / f"variant_{index}"
        run_campaign(spec, CampaignSettings(flights=args.flights, seed=args.seed, guidance_parameters=parameters),
                     out, workers=2)
        lines.append(row(label, out))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
