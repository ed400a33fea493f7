#!/usr/bin/env python3
"""Which dispersions make a runway flight miss: flights of a campaign's dispersion file flown again in
process (``campaign.flight.fly_closed_loop``, the campaign's guidance defaults, the flight's own target)
with all their dispersions, and with parts removed: the wind-profile noise, the alpha lag and rate
limit, the whole wind (line and noise), and everything but the aerodynamic and density factors.

    .venv/bin/python bench/runway_dispersions.py FLIGHT [FLIGHT ...] [--dispersions FILE] [--seed S]

Prints per flight and variant the miss (ft), the heading error (deg), the interface errors and the
last plan's miss. docs/footprint.md reads the tail of the 500-flight campaign with it.
"""

import argparse
import math
from dataclasses import replace
from pathlib import Path

from taem_guidance.campaign.flight import fly_closed_loop
from taem_guidance.campaign.runner import CampaignSettings
from taem_guidance.campaign.spec import DispersionSpec
from taem_sim.constants import RAD_TO_DEG

WITHOUT_NOISE = {"wind_noise_sigma_fps": 0.0}
WITHOUT_LAG = {"alpha_time_constant_s": 0.0, "alpha_rate_limit_deg_s": math.inf}
WITHOUT_WIND = {**WITHOUT_NOISE, "tailwind_fps": 0.0, "tailwind_shear_per_s": 0.0}
VARIANTS = {"all": {}, "no wind noise": WITHOUT_NOISE, "no alpha lag": WITHOUT_LAG, "no wind": WITHOUT_WIND,
            "aero only": {**WITHOUT_WIND, **WITHOUT_LAG}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("flights", nargs="+", type=int)
    parser.add_argument("--dispersions", type=Path, default=Path("config/dispersions_runway.yaml"))
    parser.add_argument("--seed", type=int, default=2027)
    args = parser.parse_args()
    spec = DispersionSpec.load(args.dispersions)
    print("| flight | dispersions | miss ft | heading error deg | V - V_i ft/s | h - h_i ft | last plan's miss ft |")
    print("|---|---|---|---|---|---|---|")
    for flight in args.flights:
        draw = spec.draw(args.seed, flight)
        loop = CampaignSettings(flights=1).loop_settings(spec)
        loop = replace(loop, guidance=replace(loop.guidance, target=draw.target))
        for name, removed in VARIANTS.items():
            result = fly_closed_loop(draw.case, replace(draw.dispersions, **removed), loop)
            final, target = result.final, draw.target
            heading = math.remainder(final.heading_rad - target.heading_rad, 2.0 * math.pi) * RAD_TO_DEG
            print(f"| {flight} | {name} | {target.miss_ft(final.range_ft, final.crossrange_ft):,.0f} | {heading:+.1f} "
                  f"| {final.velocity_fps - draw.case.final_velocity_fps:+.1f} "
                  f"| {final.altitude_ft - draw.case.final_altitude_ft:+.0f} | {result.target_plan_miss_ft:,.0f} |")


if __name__ == "__main__":
    main()
