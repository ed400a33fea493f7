"""The same campaign flown with the thesis's guidance decisions and with today's defaults.

    .venv/bin/python bench/guidance_before_after.py [--flights 16] [--seed 0] [--out DIR]

"before": interface_mode energy, plans flown open loop (tracking_frequency_rad_s 0), the 0.05 rad
flight-path-angle envelope; "after": the guidance node's defaults (state mode, gamma in its window at the interface,
tracking, 0.1 rad, the terminal correction).
Both fly config/dispersions.yaml, flight i drawn from (seed, i), on a 2-worker LocalCluster.
Prints one markdown row per variant: success with its Clopper-Pearson interval, gain percentiles
over max-L/D on the same truth, time on a plan, and the interface errors.
"""

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _campaign_table import CAMPAIGN_ROW_HEADER, campaign_row  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, run_campaign  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402
from taem_guidance.guidance import STATE_FLIGHT_PATH_ANGLE_DEG, STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
VARIANTS = {
    "thesis decisions: energy mode, plans open loop, 0.05 rad envelope":
        {"interface_mode": "energy", "tracking_frequency_rad_s": 0.0, "plan_envelope_flight_path_angle_rad": 0.05},
    (f"today's defaults: state mode, gamma {STATE_FLIGHT_PATH_ANGLE_DEG:g} +- {STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG:g} "
     "deg, tracking, 0.1 rad envelope, terminal correction"): {},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="folder for the two campaigns (default: a temporary one)")
    args = parser.parse_args()
    spec = DispersionSpec.load(REPO / "config" / "dispersions.yaml")
    base = args.out or Path(tempfile.mkdtemp(prefix="taem-before-after-"))
    lines = [CAMPAIGN_ROW_HEADER.format(flights=args.flights, seed=args.seed)]
    for index, (label, parameters) in enumerate(VARIANTS.items()):
        out = base / f"variant_{index}"
        run_campaign(spec, CampaignSettings(flights=args.flights, seed=args.seed, guidance_parameters=parameters),
                     out, workers=2)
        lines.append(campaign_row(label, out))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
