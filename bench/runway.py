#!/usr/bin/env python3
"""Runway guidance against its baseline on the nominal truth: in-process closed-loop flights (the guidance
core and the simulator core in lockstep, ``campaign.flight.fly_closed_loop``) to a few targets inside the
nominal footprint, with bank_law runway and with heading_to_target (today's maximum-range alpha).

Prints, per target and law: the miss of the final point (ft), the heading error at the interface (deg,
wrapped), the interface errors (V ft/s, h ft) and the flight-path angle's rate over the last second
(deg/s). Not a campaign: a probe of the first version (docs/footprint.md); campaigns judge guidance.

    .venv/bin/python bench/runway.py [--replan-period-s S]   (the guidance's default: 60 s)
"""

import argparse
from dataclasses import replace

from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
from taem_guidance.guidance.bank import BankLaw
from taem_guidance.guidance.settings import default_settings
from taem_guidance.prediction.banked import Target, wrapped_rad
from taem_sim.case import FlightCase
from taem_sim.constants import DEG_TO_RAD, RAD_TO_DEG

# (downrange ft, crossrange ft, runway heading deg): inside the nominal footprint (taem footprint).
TARGETS = ((450000.0, 0.0, 0.0), (400000.0, 100000.0, 30.0), (300000.0, -150000.0, -60.0), (250000.0, 0.0, 0.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--replan-period-s", type=float, default=default_settings().replan_period_s)
    args = parser.parse_args()
    case = FlightCase()
    print(f"# Runway guidance against its baseline, nominal truth (bench/runway.py, replan period "
          f"{args.replan_period_s:g} s)\n")
    print("| target (x ft, y ft, heading deg) | bank law | miss ft | heading error deg | V - V_i ft/s | h - h_i ft "
          "| gamma rate deg/s |")
    print("|---|---|---|---|---|---|---|")
    for x_ft, y_ft, heading_deg in TARGETS:
        target = Target(x_ft, y_ft, heading_deg * DEG_TO_RAD)
        for law in (BankLaw.RUNWAY, BankLaw.HEADING_TO_TARGET):
            guidance = replace(default_settings(), target=target, bank_law=law,
                               replan_period_s=args.replan_period_s)
            states = []
            final = fly_closed_loop(case, settings=LoopSettings(guidance=guidance), on_state=states.append).final
            last = [s for s in states if s.time_s >= final.time_s - 1.0]
            rate = (last[-1].flight_path_angle_rad - last[0].flight_path_angle_rad) / (last[-1].time_s - last[0].time_s)
            print(f"| {x_ft:,.0f}, {y_ft:,.0f}, {heading_deg:g} | {law.value} | "
                  f"{target.miss_ft(final.range_ft, final.crossrange_ft):,.0f} | "
                  f"{wrapped_rad(final.heading_rad - target.heading_rad) * RAD_TO_DEG:+.1f} | "
                  f"{final.velocity_fps - case.final_velocity_fps:+.1f} | "
                  f"{final.altitude_ft - case.final_altitude_ft:+.0f} | "
                  f"{rate * RAD_TO_DEG:+.2f} |")


if __name__ == "__main__":
    main()
